"""The suite's markdown report and PNG plots, computed from ``results.json`` (never typed in).

Growth is summarised by the log-log slope between the smallest and the largest size of a curve
(cost ~ size^slope): about 0 means flat, 1 linear. Plots use matplotlib's Agg backend (no display).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

__all__ = ["growth_exponent", "write_report"]


def growth_exponent(sizes: list[float], costs: list[float]) -> float | None:
    """Log-log slope from the first to the last point with positive size and cost."""
    pts = [(s, c) for s, c in zip(sizes, costs, strict=True) if s and c and s > 0 and c > 0]
    if len(pts) < 2 or pts[0][0] == pts[-1][0]:
        return None
    (s0, c0), (s1, c1) = pts[0], pts[-1]
    return math.log(c1 / c0) / math.log(s1 / s0)


def _fmt(v: object) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.1f}" if abs(v) >= 10 else f"{v:.3g}"
    return str(v)


def _plot(
    path: Path, title: str, xlabel: str, ylabel: str, series: dict[str, tuple[list, list]], log: bool
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for label, (xs, ys) in series.items():
        pts = [(x, y) for x, y in zip(xs, ys, strict=True) if y is not None]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=label)
    if log:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_report(results: dict[str, Any], out: Path) -> list[Path]:
    """Write ``report.md`` and the plots into ``out``; returns the plot paths."""
    plots: list[Path] = []
    lines = [
        "# Benchmark report",
        "",
        f"Data: {results['data']}." + (" Quick run (smoke sizes)." if results["quick"] else ""),
    ]
    m = results["machine"]
    lines += [f"Machine: {m['cpus']} CPUs, load average {m['load_average_start']} at start, "
              f"{m.get('load_average_end')} at end (shared machine).", ""]  # fmt: skip
    s = results["speech_to_response_ms"]
    f = results["frame_to_claim_ms"]
    lines += ["## Latency (ms)", "", "| measure | n | p50 | p95 |", "|---|---|---|---|"]
    for name, v in (("speech end -> response, 10 fps frames", s["with_10fps_frames"]),
                    ("speech end -> response, no frames", s["without_frames"]),
                    ("frame -> claim.state", f),
                    ("deficit -> ViewDecision", results["deficits"]["deficit_to_view_decision_ms"]),
                    ("deficit -> InspectionResult", results["deficits"]["deficit_to_inspection_result_ms"])):  # fmt: skip
        lines.append(f"| {name} | {v['n']} | {_fmt(v['p50'])} | {_fmt(v['p95'])} |")
    sf = results["sustained_fps"]
    lines += ["", "## Frames per second, one session", "", "| offered | sent | analysed |", "|---|---|---|"]
    lines += [
        f"| {r['offered_fps']:g} | {_fmt(r['sent_fps'])} | {_fmt(r['analysed_fps'])} |" for r in sf["by_rate"]
    ]
    lines += ["", f"Highest sustained rate ({sf['rule']}): {_fmt(sf['max_sustained_fps'])} fps.", ""]
    xs = [r["offered_fps"] for r in sf["by_rate"]]
    p = out / "fps_sustained.png"
    _plot(p, "analysed vs offered frame rate (one session)", "offered fps", "fps",
          {"analysed": (xs, [r["analysed_fps"] for r in sf["by_rate"]]), "offered": (xs, xs)}, log=False)  # fmt: skip
    plots.append(p)
    conc = results["concurrent_sessions"]
    lines += ["## Concurrent sessions", "",
              "| sessions | speech->response p50 | p95 | worst session p95 | frame->claim p50 | analysed fps per session (min) | RSS max MB |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for c in conc:
        worst = [
            ps["speech_to_response_ms"]["p95"]
            for ps in c["per_session"]
            if ps["speech_to_response_ms"]["p95"] is not None
        ]
        fps = c["analysed_fps_per_session"]
        lines.append(f"| {c['sessions']} | {_fmt(c['speech_to_response_ms_all']['p50'])} | "
                     f"{_fmt(c['speech_to_response_ms_all']['p95'])} | {_fmt(max(worst) if worst else None)} | "
                     f"{_fmt(c['frame_to_claim_ms_all']['p50'])} | {_fmt(min(fps) if fps else None)} | {_fmt(c['rss_mb_max'])} |")  # fmt: skip
    ns = [c["sessions"] for c in conc]
    p = out / "concurrent_sessions.png"
    _plot(p, "latency against concurrent sessions", "sessions", "ms",
          {"speech->response p95": (ns, [c["speech_to_response_ms_all"]["p95"] for c in conc]),
           "frame->claim p50": (ns, [c["frame_to_claim_ms_all"]["p50"] for c in conc])}, log=False)  # fmt: skip
    plots.append(p)
    batch = results["detector_batch_ms_per_image"]
    int8_batch = results.get("detector_batch_ms_per_image_int8") or {}
    torch_batch = results.get("detector_batch_ms_per_image_torch") or {}
    lines += ["", "## Detector cost per image by batch size (frames of several sessions in one call)", "",
              "ONNX Runtime's float32 graph, its int8 graph (the service's default, vision.precision auto) "
              "and torch (frozen TorchScript trace), measured in the same run, all on one thread as "
              "the service runs the detector.", "",
              "| batch | float32 p50 ms/image | p95 | int8 p50 | torch p50 | int8 / float32 | torch / float32 |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip

    def _ratio(a: dict, b: dict) -> float | None:
        return a["p50"] / b["p50"] if a.get("p50") and b.get("p50") else None

    for k, v in batch.items():
        q, t = int8_batch.get(k) or {}, torch_batch.get(k) or {}
        lines.append(f"| {k} | {_fmt(v['p50'])} | {_fmt(v['p95'])} | {_fmt(q.get('p50'))} | {_fmt(t.get('p50'))} | "
                     f"{_fmt(_ratio(q, v))} | {_fmt(_ratio(t, v))} |")  # fmt: skip
    bs = [int(k) for k in batch]
    series = {"ONNX Runtime float32 p50": (bs, [batch[k]["p50"] for k in batch])}
    for name, other in (("ONNX Runtime int8 p50", int8_batch), ("torch p50", torch_batch)):
        if other:
            series[name] = ([int(k) for k in other], [v["p50"] for v in other.values()])
    p = out / "detector_batching.png"
    _plot(p, "detector cost per image", "batch size", "ms per image", series, log=False)
    plots.append(p)
    sel = results["selection_ms_by_candidates"]
    sizes = [int(k) for k in sel]
    p50 = [sel[k]["p50"] for k in sel]
    slope = growth_exponent([float(x) for x in sizes], [v or 0.0 for v in p50])
    lines += [
        "",
        "## Selection cost by candidate count",
        "",
        "| candidates | p50 ms | p95 ms |",
        "|---|---|---|",
    ]
    with_sight = results.get("selection_ms_by_candidates_with_sight") or {}
    if with_sight:
        lines[-2:] = [
            "| candidates | p50 ms | p95 ms | with line of sight p50 ms | p95 ms |",
            "|---|---|---|---|---|",
        ]
    lines += [
        f"| {k} | {_fmt(v['p50'])} | {_fmt(v['p95'])} |"
        + (f" {_fmt(with_sight[k]['p50'])} | {_fmt(with_sight[k]['p95'])} |" if k in with_sight else "")
        for k, v in sel.items()
    ]
    lines += ["", f"Growth: p50 ~ candidates^{_fmt(slope)} from {sizes[0]} to {sizes[-1]}.", ""]
    los = results.get("line_of_sight_ms")
    if los:
        lines += [
            f"Line-of-sight prediction before a selection (robot depth -> every lattice view): "
            f"p50 {_fmt(los['p50'])} ms, p95 {_fmt(los['p95'])} ms (n = {los['n']}).",
            "",
        ]
    p = out / "selection_by_candidates.png"
    _plot(
        p,
        "view selection cost",
        "candidate views",
        "ms",
        {"p50": (sizes, p50), "p95": (sizes, [sel[k]["p95"] for k in sel])},
        log=True,
    )
    plots.append(p)
    learning = results["learning"]
    lines += ["## Learning time", ""]
    th = learning["by_trace_hours"]
    if th.get("available"):
        rows = th["rows"]
        lines += ["| trace hours | traces | seconds |", "|---|---|---|"]
        lines += [f"| {r['trace_hours']} | {r['traces']} | {_fmt(r['seconds'])} |" for r in rows]
        lslope = growth_exponent([r["trace_hours"] for r in rows], [r["seconds"] for r in rows])
        lines += ["", f"Growth: time ~ hours^{_fmt(lslope)} ({th['scheduler']} scheduler).", ""]
        p = out / "learning_by_trace_hours.png"
        _plot(
            p,
            "learning time",
            "trace hours",
            "s",
            {"wall": ([r["trace_hours"] for r in rows], [r["seconds"] for r in rows])},
            log=True,
        )
        plots.append(p)
    else:
        lines += [f"By trace hours: not available ({th['reason']}).", ""]
    rc = learning.get("by_record_count", {"available": False, "reason": "not measured"})
    if rc.get("available"):
        rows = rc["rows"]
        lines += [f"Fit (reduce step) against role records ({rc['extracted_records']} extracted records, "
                  "replicated into new sessions):", "",
                  "| records | sessions | calibrate R s | calibrate kernel s | fit s | total s |", "|---|---|---|---|---|---|"]  # fmt: skip
        lines += [f"| {r['records']} | {r['sessions']} | {_fmt(r['calibrate_requirements_s'])} | "
                  f"{_fmt(r['calibrate_kernel_s'])} | {_fmt(r['fit_s'])} | {_fmt(r['total_s'])} |" for r in rows]  # fmt: skip
        rslope = growth_exponent([r["records"] for r in rows], [max(r["total_s"], 1e-6) for r in rows])
        lines += ["", f"Growth: time ~ records^{_fmt(rslope)}.", ""]
        p = out / "learning_by_record_count.png"
        _plot(
            p,
            "fit time",
            "role records",
            "s",
            {
                k: ([r["records"] for r in rows], [max(r[k], 1e-6) for r in rows])
                for k in ("calibrate_requirements_s", "calibrate_kernel_s", "fit_s", "total_s")
            },
            log=True,
        )
        plots.append(p)
    else:
        lines += [f"By record count: not available ({rc['reason']}).", ""]
    prof = results["profile"]
    lines += ["## Where the time goes", "", f"cProfile of {prof['path']}, {prof['frames']} frames, "
              "top entries by cumulative time:", "", "| function | calls | cumulative ms/frame | own ms/frame |",
              "|---|---|---|---|"]  # fmt: skip
    lines += [
        f"| `{r['function']}` | {r['calls']} | {_fmt(r['cumulative_ms_per_frame'])} | {_fmt(r['own_ms_per_frame'])} |"
        for r in prof["top"]
    ]
    lines += ["", "Plots: " + ", ".join(p.name for p in plots), ""]
    (out / "report.md").write_text("\n".join(lines))
    return plots
