"""``inspect-assist learn``, ``inspect-assist policy show`` and ``inspect-assist bench learn``.

* ``learn TRACE_OR_GLOB_OR_URL... --task KB -o policy.json``: learn a view-preference policy from
  session traces (``inspection.learn``) with a progress bar and a table of records kept and rejected
  by reason. Arguments are paths, globs or fsspec URLs (``s3://bucket/traces/*.mcap``). A bad trace
  prints one line naming the file on stderr; the other traces are still used and the command exits 1
  (``--strict``: stop at the first bad trace, write nothing). ``--scheduler tcp://HOST:8786`` maps on
  that Dask cluster, ``--scheduler serial`` in this process; the default is a local 2-worker cluster.
* ``policy show FILE``: the artifact's provenance, settings, record counts, R(c,q) and P(a|c,q).
* ``bench learn --corpus DIR``: learning time against trace hours (p50/p95).

``evaluate supervision`` lives in ``clients.commands.evaluate_supervision``.
"""

from __future__ import annotations

import glob as globlib
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console
from rich.table import Table

from clients.commands._output import EXIT_USAGE, command_group, err_console, fail, one_line, out_console

if TYPE_CHECKING:
    from inspection.learn import KBSource

__all__ = ["counts_table", "register", "report_problem"]

policy_app = command_group("Learned view-preference policies.")


def report_problem(message: str) -> None:
    """One ``error:`` line on stderr without exiting (the other traces are still used)."""
    err_console().print(f"error: {one_line(message)}", markup=False)


def _expand(args: list[str]) -> list[str]:
    """Paths, local globs and fsspec URLs (with globs) -> a sorted, de-duplicated list of traces."""
    import fsspec

    out: list[str] = []
    for arg in args:
        if "://" in arg:
            if any(ch in arg for ch in "*?["):
                _fs, _, paths = fsspec.get_fs_token_paths(arg)
                proto = arg.split("://", 1)[0]
                out.extend(f"{proto}://{p}" for p in sorted(paths))
            else:
                out.append(arg)
        elif any(ch in arg for ch in "*?["):
            matches = sorted(globlib.glob(arg))
            if not matches:
                fail(f"{arg}: no files match")
            out.extend(matches)
        elif Path(arg).is_dir():
            out.extend(sorted(str(p) for p in Path(arg).glob("*.mcap")))
        else:
            out.append(arg)
    return list(dict.fromkeys(out))


def counts_table(counts: dict[str, int], title: str) -> Table:
    table = Table(title=title)
    table.add_column("records")
    table.add_column("reason")
    table.add_column("count", justify="right")
    kept = {k: v for k, v in counts.items() if not k.startswith("rejected:")}
    for k, v in sorted(kept.items()):
        table.add_row("kept", k if k != "kept" else "camera / mixed motion", str(v))
    for k, v in sorted(counts.items()):
        if k.startswith("rejected:"):
            table.add_row("rejected", k.split(":", 1)[1], str(v))
    table.add_row("total", "", str(sum(counts.values())))
    return table


def learn_command(
    traces: list[str] = typer.Argument(..., help="Trace files, globs, folders or fsspec URLs."),
    task: str = typer.Option(..., "--task", help="Task KB file (path or URL) the sessions ran with."),
    output: Path = typer.Option(..., "-o", "--output", help="Policy JSON to write."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="Dask scheduler address, or 'serial'."),
    strict: bool = typer.Option(False, "--strict", help="Stop at the first bad trace (write nothing)."),
    beta: float | None = typer.Option(None, "--beta", min=1e-6, help="Fix beta (default: calibrate LOSO)."),
    records: str = typer.Option(
        "evidence", "--records", help="e^r source: evidence | verdicts | resolution."
    ),
    no_transfer_filter: bool = typer.Option(
        False, "--no-transfer-filter", help="Ablation: admit every record."
    ),
    no_calibration: bool = typer.Option(False, "--no-calibration", help="Ablation: A = 1."),
    no_requirement_weighting: bool = typer.Option(
        False, "--no-requirement-weighting", help="Ablation: R = R_0."
    ),
    no_claim_counts: bool = typer.Option(
        False, "--no-claim-counts", help="Ablation: role / global counts only."
    ),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
) -> None:
    """Learn a view-preference policy from session traces (map on Dask, fit as the reduce)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from inspection.learn import LearningSettings, learn, load_kb_source

    try:
        kb = load_kb_source(task)
    except ValueError as exc:
        fail(exc)
    urls = _expand(traces)
    if not urls:
        fail("no traces given", EXIT_USAGE)
    if records not in ("evidence", "verdicts", "resolution"):
        fail(f"--records must be evidence, verdicts or resolution, got {records!r}", EXIT_USAGE)
    settings = LearningSettings(
        records=records,  # type: ignore[arg-type]
        beta=beta, transfer_filter=not no_transfer_filter, calibration=not no_calibration,
        requirement_weighting=not no_requirement_weighting, claim_counts=not no_claim_counts,
    )  # fmt: skip
    t0 = time.perf_counter()
    if quiet:
        result = learn(urls, kb, settings, scheduler=scheduler, strict=strict)
    else:
        columns = (TextColumn("traces"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        with Progress(*columns, console=Console(stderr=True), transient=False) as progress:
            bar = progress.add_task("traces", total=len(urls))
            result = learn(urls, kb, settings, scheduler=scheduler, strict=strict,
                           progress=lambda done, total: progress.update(bar, completed=done))  # fmt: skip
    for problem in result.problems:
        report_problem(problem.message)
    if strict and result.problems:
        raise typer.Exit(1)
    art = result.artifact
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(art.model_dump_json(indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        fail(f"cannot write {output}: {exc.strerror or exc}")
    con = out_console()
    con.print(counts_table(art.provenance.counts, "role records kept and rejected"))
    con.print(
        f"wrote {output}: {len(art.provenance.traces)} traces, {len(art.records)} role records, "
        f"{art.provenance.validity_records} validity records, in {time.perf_counter() - t0:.1f} s",
        markup=False,
    )
    if result.problems:
        raise typer.Exit(1)


@policy_app.command("show")
def show(file: Path = typer.Argument(..., help="Policy JSON written by 'inspect-assist learn'.")) -> None:
    """Print a policy's provenance, settings, record counts, R(c,q) and P(a|c,q)."""
    from inspection.policy import PolicyLoadError, load_policy
    from protocols import REFLECTION_FAMILIES

    try:
        policy = load_policy(file)
    except PolicyLoadError as exc:
        fail(exc)
    art = policy.artifact
    prov = art.provenance
    con = out_console()
    con.print(f"policy for task {art.task!r} (format {art.version}), KB {prov.kb_digest}, "
              f"{len(prov.traces)} traces, {len(art.records)} role records", markup=False)  # fmt: skip
    con.print(f"settings: {art.settings.model_dump_json()}", markup=False)
    if prov.calibration:
        con.print(f"calibration: {json.dumps(prov.calibration)}", markup=False)
    con.print(counts_table(prov.counts, "role records kept and rejected"))
    req = Table(title="requirements R(c,q) (Eq. requirement)")
    roles = sorted({q for t in art.requirements.values() for q in t})
    req.add_column("claim")
    for q in roles:
        req.add_column(q, justify="right")
    for claim, table in art.requirements.items():
        if claim in art.relative_prior:
            req.add_row(claim, *(f"{table[q]:.3f}" if q in table else "-" for q in roles))
    con.print(req)
    rel = Table(title="relative prior P(a|c,q) (Eq. relative_prior)")
    rel.add_column("claim")
    rel.add_column("role")
    for fam in REFLECTION_FAMILIES:
        rel.add_column(fam, justify="right")
    for claim, by_role in art.relative_prior.items():
        for role, probs in by_role.items():
            rel.add_row(claim, role, *(f"{probs[f]:.3f}" for f in REFLECTION_FAMILIES))
    con.print(rel)


def register(root: typer.Typer) -> None:
    root.command("learn")(learn_command)
    root.add_typer(policy_app, name="policy")
    from clients.commands.bench import app as bench_app

    bench_app.command("learn")(bench_learn)


def bench_learn(
    corpus: Path = typer.Option(..., "--corpus", help="Folder with traces/*.mcap (replicated to each size)."),
    task: str | None = typer.Option(None, "--task", help="Task KB (default: the shipped gearbox KB)."),
    hours: str = typer.Option("0.1,0.5,1,2", "--hours", help="Trace hours to learn from, comma-separated."),
    repeats: int = typer.Option(1, "--repeats", min=1, max=20, help="Runs per size (p50/p95 over them)."),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Dask address or 'serial' (default: 2 local workers)."
    ),
    records: str | None = typer.Option(
        None,
        "--records",
        help="Also time the fit against role-record counts, comma-separated (e.g. 100,1000,10000,100000): "
        "the corpus's records replicated into new sessions.",
    ),
    out: Path | None = typer.Option(None, "--out", help="Also write both tables as JSON here."),
) -> None:
    """Learning time against trace hours (the corpus's traces repeated to reach each size), and the
    fit's time against record count (--records)."""
    import numpy as np

    from inspection.learn import LearningSettings, learn, load_kb_source
    from inspection.supervision.records import load_session_trace
    from kb import shipped_task

    traces = sorted((corpus / "traces").glob("*.mcap"))
    if not traces:
        fail(f"{corpus}: no traces (expected {corpus / 'traces'}/*.mcap)")
    try:
        sizes = [float(h) for h in hours.split(",") if h.strip()]
    except ValueError:
        fail(f"--hours must be comma-separated numbers, got {hours!r}", EXIT_USAGE)
    try:
        counts = [int(c) for c in (records or "").split(",") if c.strip()]
    except ValueError:
        fail(f"--records must be comma-separated integers, got {records!r}", EXIT_USAGE)
    if any(c < 1 for c in counts) or any(h <= 0 for h in sizes):
        fail("--hours and --records must be positive", EXIT_USAGE)
    kb = load_kb_source(task or str(shipped_task("gearbox")))
    durations = [load_session_trace(str(p)).duration_s for p in traces]  # capture clock, not log time
    per_trace = float(np.mean(durations))
    table = Table(title=f"learning time ({len(traces)} distinct traces of {per_trace:.0f} s, repeated)")
    for col in ("trace hours", "traces", "runs", "wall p50 (s)", "wall p95 (s)", "s per trace hour",
                "extract/trace p50 (s)", "extract/trace p95 (s)"):  # fmt: skip
        table.add_column(col, justify="right")
    hour_rows: list[dict] = []
    for h in sizes:
        n = max(1, round(h * 3600 / per_trace))
        urls = [str(traces[i % len(traces)]) for i in range(n)]
        walls: list[float] = []
        extract: list[float] = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = learn(urls, kb, LearningSettings(), scheduler=scheduler)
            walls.append(time.perf_counter() - t0)
            extract.extend(o.seconds for o in res.outcomes)
        real_h = n * per_trace / 3600
        p50, p95 = float(np.percentile(walls, 50)), float(np.percentile(walls, 95))
        table.add_row(f"{real_h:.2f}", str(n), str(repeats), f"{p50:.1f}", f"{p95:.1f}", f"{p50 / real_h:.1f}",
                      f"{np.percentile(extract, 50):.2f}", f"{np.percentile(extract, 95):.2f}")  # fmt: skip
        hour_rows.append({"trace_hours": round(real_h, 4), "traces": n, "wall_p50_s": round(p50, 3),
                          "wall_p95_s": round(p95, 3), "s_per_trace_hour": round(p50 / real_h, 3)})  # fmt: skip
    con = out_console()
    if sizes:
        con.print(table)
    record_rows = _bench_records(kb, [str(p) for p in traces], counts, repeats, con) if counts else []
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"by_trace_hours": hour_rows, "by_record_count": record_rows}, indent=1))


def _bench_records(
    kb: KBSource, urls: list[str], counts: list[int], repeats: int, con: Console
) -> list[dict]:
    """The fit's time against record count (``clients.bench.learning``), printed as a table."""
    import numpy as np

    from clients.bench.learning import replicate_records, time_fit
    from inspection.learn import LearningSettings, learn

    base = learn(urls, kb, LearningSettings(), scheduler="serial").artifact.records
    table = Table(title=f"fit time against role records ({len(base)} extracted records, replicated)")
    for col in ("records", "sessions", "calibrate R p50 (s)", "calibrate kernel p50 (s)", "fit p50 (s)",
                "total p50 (s)", "total p95 (s)"):  # fmt: skip
        table.add_column(col, justify="right")
    rows = []
    for n in counts:
        recs = replicate_records(base, n)
        runs = [time_fit(kb, recs) for _ in range(repeats)]
        med = {k: float(np.median([getattr(r, k) for r in runs]))
               for k in ("calibrate_requirements_s", "calibrate_kernel_s", "fit_s", "total_s")}  # fmt: skip
        p95 = float(np.percentile([r.total_s for r in runs], 95))
        table.add_row(str(n), str(runs[0].sessions), f"{med['calibrate_requirements_s']:.3f}",
                      f"{med['calibrate_kernel_s']:.3f}", f"{med['fit_s']:.3f}", f"{med['total_s']:.3f}",
                      f"{p95:.3f}")  # fmt: skip
        rows.append({"records": n, "sessions": runs[0].sessions, **{k: round(v, 4) for k, v in med.items()},
                     "total_p95_s": round(p95, 4)})  # fmt: skip
    con.print(table)
    return rows
