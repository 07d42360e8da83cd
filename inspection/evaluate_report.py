"""Files of an inspection evaluation: JSON figures, markdown tables beside the paper's, the sweep plot.

Every number written here is computed from an :class:`~inspection.evaluate.EvaluationReport`; the
paper's figures come from ``inspection/data/paper_tables.json`` (a copy of the paper's tables) and are
always labelled as the paper's, on different data (real gearbox images and human grades, where ours
are simulated setups graded from rendered segmentation).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

from inspection.evaluate import ABLATIONS, POLICIES, EvaluationReport

__all__ = ["gap_closed", "paper_tables", "write_report"]

_LABELS = {
    "current_view": "Current View",
    "uniform_noncurrent": "Uniform Non-current View",
    "minimum_cost": "Minimum-Cost View",
    "claim_prior": "Claim-conditioned view prior",
    "inspect": "INSPECT",
    "oracle": "Oracle View (upper bound)",
    "no_transfer_filtering": "Without geometric transfer filtering",
    "no_object_centred_calibration": "Without object-centered calibration",
    "no_clause_screening": "Without clause-level screening",
    "no_requirement_weighting": "Without evidence-requirement weighting",
    "no_claim_and_claim_role_counts": "Without claim and claim-role counts",
    "no_line_of_sight_reveal": "Without line-of-sight reveal (the paper's F_kq only)",
    "no_current_geometry": "Without current geometry (F_kq = 1)",
    "no_geometric_policy": "Without the geometry-conditioned action policy",
    "no_normalised_reach": "Without the normalised reach (the paper's reach in G)",
    "line_of_sight_only": "Line of sight alone (most visible view, no learned preference)",
}


def paper_tables() -> dict[str, Any]:
    path = Path(__file__).resolve().parent / "data" / "paper_tables.json"
    return json.loads(path.read_text(encoding="utf-8"))


def gap_closed(policies: Mapping[str, Mapping[str, float]], metric: str = "utility") -> float:
    """Fraction of the Current-View-to-Oracle gap the full method closes."""
    cur, ora, ins = (policies[p][metric] for p in ("current_view", "oracle", "inspect"))
    return (ins - cur) / (ora - cur) if ora > cur else 0.0


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def markdown(report: EvaluationReport, title: str, data_note: str) -> str:
    paper = paper_tables()
    pi, pc = paper["inspection"], paper["components"]
    lines = [f"## {title}", "", data_note, ""]
    lines += [
        f"{report.n_setups} setups x start views = {report.n_trials} trials; triggered (the start view's "
        f"claim stayed insufficient and raised a deficit): {report.triggered}.",
        "",
        "| Policy | Utility | Verifiable@1 | paper Utility | paper Verifiable@1 |",
        "|---|---|---|---|---|",
    ]
    for p in POLICIES:
        ours = report.policies[p]
        ref = pi.get(p, {})
        lines.append(
            f"| {_LABELS[p]} | {_fmt(ours['utility'])} | {_fmt(ours['verifiable_at_1'])} | "
            f"{_fmt(ref.get('utility'))} | {_fmt(ref.get('verifiable_at_1'))} |"
        )
    pol = report.policies
    lines += [
        "",
        f"Current-View-to-Oracle utility gap closed by INSPECT: {100 * gap_closed(pol):.1f}% "
        f"(paper: {100 * gap_closed(pi):.1f}%); Verifiable@1 gain over Current View: "
        f"{100 * (pol['inspect']['verifiable_at_1'] - pol['current_view']['verifiable_at_1']):+.1f} points "
        f"(paper: {100 * (pi['inspect']['verifiable_at_1'] - pi['current_view']['verifiable_at_1']):+.1f}).",
        "",
        "### Ablations",
        "",
        "| Variant | Utility | Verifiable@1 | paper Utility | paper Verifiable@1 |",
        "|---|---|---|---|---|",
    ]
    for p in [*ABLATIONS, "inspect"]:
        ours = report.components[p]
        ref = pc.get(p, {})
        lines.append(
            f"| {_LABELS[p]} | {_fmt(ours['utility'])} | {_fmt(ours['verifiable_at_1'])} | "
            f"{_fmt(ref.get('utility'))} | {_fmt(ref.get('verifiable_at_1'))} |"
        )
    pp = pi.get("paired_setups", {})
    lines += [
        "",
        "### Paired gains per setup (INSPECT vs Current View, mean utility over start views)",
        "",
        "| | improved | tied | worse |",
        "|---|---|---|---|",
        f"| ours | {report.paired['improved']} | {report.paired['tied']} | {report.paired['worse']} |",
        f"| paper | {pp.get('improved', '-')} | {pp.get('tied', '-')} | {pp.get('worse', '-')} |",
        "",
        "### Re-verification after INSPECT's move (shared verifier on the acquired image)",
        "",
        "| moved | correct commitment | incorrect commitment | continued abstention | stayed or deferred |",
        "|---|---|---|---|---|",
        "| {moved} | {correct_commitment} | {incorrect_commitment} | {continued_abstention} | "
        "{stayed_or_deferred} |".format(**report.reverification),
        "",
    ]
    return "\n".join(lines)


def sweep_plot(report: EvaluationReport, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = report.budget_sweep
    fig, ax = plt.subplots(figsize=(5, 3.2), dpi=120)
    xs = sorted({p["records"] for p in pts})
    jitter = 0.012 * max(1.0, max(xs))  # slight horizontal offsets between record subsets
    for p in pts:
        ax.plot(p["records"] + jitter * (p["order"] - 2), p["utility"], "o", color="tab:blue", alpha=0.6)
    means = [
        sum(p["utility"] for p in pts if p["records"] == x) / sum(1 for p in pts if p["records"] == x)
        for x in xs
    ]
    ax.plot(xs, means, "-", color="tab:blue", label="INSPECT (mean)")
    cur = report.policies["current_view"]["utility"]
    ax.axhline(cur, color="grey", linestyle="--", label="Current View")
    ax.set_xlabel("motion-role records in the policy (-1: the policy exposes none)")
    ax.set_ylabel("mean utility")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_report(
    report: EvaluationReport, out: Path, title: str, data_note: str, meta: Mapping[str, Any]
) -> None:
    """``inspection.json``, ``components.json``, ``paired.json``, ``reverification.json``,
    ``budget_sweep.json`` + ``budget_sweep.png``, ``trials.json`` and ``tables.md`` under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "inspection.json").write_text(json.dumps(report.policies, indent=1))
    (out / "components.json").write_text(json.dumps(report.components, indent=1))
    (out / "paired.json").write_text(json.dumps(report.paired, indent=1))
    (out / "reverification.json").write_text(json.dumps(report.reverification, indent=1))
    (out / "budget_sweep.json").write_text(json.dumps(report.budget_sweep, indent=1))
    summary = {k: v for k, v in asdict(report).items() if k != "trials"}
    (out / "trials.json").write_text(
        json.dumps({"meta": dict(meta), "summary": summary, "trials": report.trials}, indent=1)
    )
    sweep_plot(report, out / "budget_sweep.png", title)
    (out / "tables.md").write_text(markdown(report, title, data_note))
