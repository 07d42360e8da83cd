"""``inspect-assist evaluate supervision --corpus DIR``: the transfer gate against the simulator's truth.

For every trace of a corpus made by ``inspect-assist sim corpus``, the learning map step
(``inspection.learn``) gates each resolved transition; the true cause of the transition is what the
simulator changed in the transition's frames (``DIR/sessions/<name>/truth.jsonl``, read here for
evaluation only, ``clients.sim.corpus.change_cause``). Prints the confusion matrix (true causes x
gate reasons) and the precision of "camera motion, transferable"; ``--out`` writes it as JSON.

``--corpus`` may be given several times (e.g. the corpora of held-out seeds): the matrix and the
precision are pooled over all of them, and each corpus gets its own line (and ``per_corpus`` entry
in the JSON), so a small corpus's 1.000 is never read without its count.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer
from rich.table import Table

from clients.commands._output import command_group, fail, out_console
from clients.commands.learn import report_problem

__all__ = ["app"]

app = command_group("Evaluations.")


@app.command("supervision")
def evaluate_supervision(
    corpus: list[Path] = typer.Option(
        ..., "--corpus", help="Corpus folder of 'inspect-assist sim corpus' (repeat to pool several)."
    ),
    task: str | None = typer.Option(
        None, "--task", help="Task KB (default: the shipped KB of the corpus task)."
    ),
    out: Path | None = typer.Option(None, "--out", help="Also write the result as JSON here."),
    scheduler: str | None = typer.Option(
        "serial", "--scheduler", help="Dask scheduler address, or 'serial'."
    ),
) -> None:
    """Transfer-gate confusion matrix against the simulator's causes, and camera-motion precision."""
    from inspection.supervision.accuracy import GATE_COLUMNS, GateAccuracy, gate_accuracy

    per_corpus: dict[str, list[tuple[str, str]]] = {}
    sessions = 0
    failed = False
    for folder in corpus:
        pairs, n, problems = _corpus_pairs(folder, task, scheduler)
        per_corpus[str(folder)] = pairs
        sessions += n
        failed = failed or problems
    acc = gate_accuracy(p for pairs in per_corpus.values() for p in pairs)
    table = Table(
        title=f"transfer gate vs simulator causes ({acc.transitions} transitions, {sessions} sessions, "
        f"{len(corpus)} {'corpus' if len(corpus) == 1 else 'corpora'})"
    )
    table.add_column("true cause")
    cols = [c for c in GATE_COLUMNS if any(acc.matrix[r][c] for r in acc.matrix)]
    for c in cols:
        table.add_column(c, justify="right")
    for r in acc.row_names():
        table.add_row(r, *(str(acc.matrix[r][c]) for c in cols))
    con = out_console()
    con.print(table)

    def fmt(x: float) -> str:
        return "n/a" if math.isnan(x) else f"{x:.3f}"

    def line(a: GateAccuracy) -> str:
        return (f"{a.transferable} transitions, precision {fmt(a.precision)} (camera outcome alone: "
                f"{fmt(a.strict_precision)}), recall of camera-motion changes {fmt(a.recall)}")  # fmt: skip

    con.print(f"camera motion, transferable: {line(acc)}", markup=False)
    per: dict[str, dict] = {}
    if len(corpus) > 1:
        for name, pairs in per_corpus.items():
            a = gate_accuracy(pairs)
            per[name] = a.as_dict()
            con.print(f"  {name}: {a.transitions} gated, {line(a)}", markup=False)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        doc = {"corpus": [str(c) for c in corpus] if len(corpus) > 1 else str(corpus[0]), **acc.as_dict()}
        if per:
            doc["per_corpus"] = per
        out.write_text(json.dumps(doc, indent=1))
    if failed:
        raise typer.Exit(1)


def _corpus_pairs(
    corpus: Path, task: str | None, scheduler: str | None
) -> tuple[list[tuple[str, str]], int, bool]:
    """(true cause, gate reason) pairs of one corpus, its session count, and whether any trace failed."""
    from clients.sim.corpus import change_cause
    from inspection.learn import LearningSettings, learn, load_kb_source
    from kb import shipped_task

    traces = sorted((corpus / "traces").glob("*.mcap"))
    if not traces:
        fail(f"{corpus}: no traces (expected {corpus / 'traces'}/*.mcap)")
    meta_file = corpus / "corpus.json"
    task_id = json.loads(meta_file.read_text()).get("task", "gearbox") if meta_file.exists() else "gearbox"
    try:
        kb = load_kb_source(task or str(shipped_task(task_id)))
    except ValueError as exc:
        fail(exc)
    result = learn([str(p) for p in traces], kb, LearningSettings(beta=0.25), scheduler=scheduler)
    for problem in result.problems:
        report_problem(problem.message)
    pairs: list[tuple[str, str]] = []
    sessions = 0
    for o in result.outcomes:
        if o.problem is not None or o.first_frame_ns is None:
            continue
        truth_file = corpus / "sessions" / Path(o.file).stem / "truth.jsonl"
        if not truth_file.exists():
            report_problem(f"{truth_file}: missing (no simulator truth for trace {o.file})")
            continue
        rows = [json.loads(line) for line in truth_file.read_text().splitlines() if line.strip()]
        sessions += 1
        for t in o.transitions:
            t0, t1 = ((t[k] - o.first_frame_ns) / 1e9 for k in ("t_before_ns", "t_after_ns"))
            pairs.append((change_cause(rows, t0, t1), t["reason"]))
    return pairs, sessions, bool(result.problems)
