"""``inspect-assist evaluate verification --out DIR (--samples FILE | --sessions DIR)``.

Table verification of the paper (N, Sup. P, Sup. R, False Sup., Macro-F1) for single-frame and
temporal-filter verification, with scenario-grouped outer folds and thresholds chosen on grouped
inner folds (``assistant.reasoning.evaluation``). Writes ``DIR/verification.json`` with
``single_frame`` and ``temporal`` entries and prints the table.

Evidence sources (a source is a function returning labelled samples):

* ``--samples FILE`` — JSONL, one object per line: ``scenario_group``, ``sequence_id``, ``t``,
  ``claim``, ``gt_state`` and ``evidence`` (the ``protocols.Evidence`` JSON);
* ``--sessions DIR`` — simulated operator sessions (``inspect-assist sim session``): perception runs on
  every ``--stride``-th labelled frame, whose active claims are labelled from the session's
  ``truth.jsonl``. See :func:`samples_from_sessions` (the perception plug-in point).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import typer

from clients.commands._output import EXIT_USAGE, command_group, fail, out_console
from clients.commands._task import task_file
from kb import KBValidationError, TaskKB, load_kb

app = command_group("Evaluations.")


class SourceError(ValueError):
    """An evidence source that cannot produce samples (bad file, missing perception, bad session)."""


def samples_from_jsonl(path: Path, kb: TaskKB) -> list[Any]:
    from assistant.reasoning.evaluation import SampleError, parse_sample

    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise SourceError(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    samples = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise SourceError(f"{path}:{number}: not JSON: {exc.msg}") from None
        try:
            samples.append(parse_sample(obj, kb))
        except SampleError as exc:
            raise SourceError(f"{path}:{number}: {exc}") from None
    return samples


def active_claim_labels(
    kb: TaskKB, truth_rows: Sequence[dict[str, Any]]
) -> list[tuple[int, float, str, str]]:
    """(frame index, t, claim, observable state) for the annotated active claims of each frame.

    A frame has up to two active claims: the claims of the step in progress (the first step, in KB
    order, one of whose claims does not truly hold yet) and the claim whose truth changed last (the
    work just done, which the operator still looks at); a workpiece that is complete from the start
    has the final step's claims active. Each is labelled with the simulator's
    observable state: the truth where the frame decides the claim, insufficient otherwise.
    """
    order = kb.step_order()
    out: list[tuple[int, float, str, str]] = []
    previous: dict[str, str] = {}
    last_changed: str | None = None
    for row in sorted(truth_rows, key=lambda r: float(r["t_s"])):
        claims = row.get("claims") or {}
        truth = {c: str(v.get("truth")) for c, v in claims.items()}
        changed = [c for c in kb.step_claims() if c in truth and c in previous and truth[c] != previous[c]]
        if changed:
            last_changed = changed[-1]
        previous = truth
        in_progress = next(
            (s for s in order if any(truth.get(c) != "supported" for c in kb.step(s).claims)), None
        )
        active = dict.fromkeys([last_changed] if last_changed else [])
        if in_progress is not None:
            active.update(dict.fromkeys(kb.step(in_progress).claims))
        elif not active:  # an assembled workpiece from the start: the final step is what is inspected
            active.update(dict.fromkeys(kb.step(order[-1]).claims))
        for cid in active:
            if cid in claims:
                out.append((int(row["index"]), float(row["t_s"]), cid, str(claims[cid]["state"])))
    return out


def samples_from_sessions(sessions: Path, kb: TaskKB, stride: int = 1) -> list[Any]:
    """PERCEPTION PLUG-IN POINT: evidence by running perception on simulated sessions.

    Each session folder under DIR, at any depth (``session.json``, ``frames/``, ``truth.jsonl``), is one
    sequence named by its path; its scenario group is ``session.json``'s ``scenario`` field when present, else its ``name`` (sessions rendered
    from one scenario with several seeds share a group). Labels come from
    :func:`active_claim_labels`. The detector, tracker and role scoring are
    ``assistant.perception.PerceptionPipeline`` with the simulator's known camera pose; change this
    function when perception's API changes.
    """
    from assistant.reasoning.evaluation import LabelledSample
    from assistant.reasoning.states import ClaimState

    folders = sorted(p.parent for p in sessions.rglob("session.json"))
    if not folders:
        raise SourceError(f"{sessions}: no session folders (DIR/NAME/session.json)")
    try:
        import cv2

        from assistant.perception import PerceptionError, PerceptionPipeline
        from protocols import CameraGeometry, Pose
    except ImportError as exc:  # perception is optional in a slim install
        raise SourceError(f"perception is not available: {exc}") from None
    try:
        pipeline = PerceptionPipeline(kb)
    except (PerceptionError, OSError, ValueError) as exc:
        raise SourceError(f"cannot start perception: {exc}") from None
    samples: list[LabelledSample] = []
    for folder in folders:
        try:
            meta = json.loads((folder / "session.json").read_text(encoding="utf-8"))
            truth = [
                json.loads(line)
                for line in (folder / "truth.jsonl").read_text(encoding="utf-8").splitlines()
                if line.strip()
            ]
            frames = {int(f["index"]): f for f in meta["frames"]}
            labelled = active_claim_labels(kb, truth)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SourceError(f"{folder}: not a simulated session: {exc}") from None
        if meta.get("task") not in (None, kb.task):
            raise SourceError(f"{folder}: session is for task {meta.get('task')!r}, not {kb.task!r}")
        group = str(meta.get("scenario") or meta.get("name") or folder.name)
        sequence = folder.relative_to(sessions).as_posix() if folder != sessions else folder.name
        pipeline.reset()
        wanted = sorted({index for index, *_ in labelled})[::stride]
        evidence_of: dict[int, Any] = {}
        for index in wanted:
            if index not in frames:
                raise SourceError(f"{folder}: truth.jsonl names frame {index}, which session.json lacks")
            frame = frames[index]
            rgb = cv2.imread(str(folder / frame["file"]), cv2.IMREAD_COLOR)
            if rgb is None:
                raise SourceError(f"{folder / frame['file']}: cannot read image")
            pose = frame.get("pose")
            geometry = CameraGeometry(
                source="known",
                pose=Pose.model_validate(pose) if pose else None,
                azimuth_deg=frame.get("azimuth_deg"),
                elevation_deg=frame.get("elevation_deg"),
                quality=1.0,
            )
            t_ns = round(float(frame["t_s"]) * 1e9)
            try:
                evidence_of[index] = pipeline.process(rgb[:, :, ::-1].copy(), t_ns, geometry=geometry)
            except PerceptionError as exc:
                raise SourceError(f"{folder}: frame {index}: {exc}") from None
        for index, t, claim, state in labelled:
            if index in evidence_of:
                samples.append(
                    LabelledSample(group, sequence, t, claim, ClaimState(state), evidence_of[index])
                )
    return samples


def write_samples(path: Path, samples: Sequence[Any]) -> None:
    """The ``--samples`` JSONL format, one labelled sample per line."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as f:
        for s in samples:
            row = {
                "scenario_group": s.scenario_group,
                "sequence_id": s.sequence_id,
                "t": s.t,
                "claim": s.claim,
                "gt_state": str(s.gt_state),
                "evidence": s.evidence.model_dump(mode="json"),
            }
            f.write(json.dumps(row) + "\n")


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


@app.command("verification")
def verification(
    out: Path = typer.Option(..., "--out", help="Output folder; verification.json is written there."),
    samples: Path | None = typer.Option(None, "--samples", help="JSONL of labelled evidence samples."),
    sessions: Path | None = typer.Option(None, "--sessions", help="Folder of simulated sessions."),
    task: str | None = typer.Option(
        None, "--task", help="Task KB: shipped name or YAML file (default: gearbox)."
    ),
    folds: int = typer.Option(5, "--folds", min=2, help="Scenario-grouped outer folds."),
    inner_folds: int = typer.Option(3, "--inner-folds", min=1, help="Grouped inner folds for thresholds."),
    stride: int = typer.Option(1, "--stride", min=1, help="With --sessions: use every N-th frame."),
    save_samples: Path | None = typer.Option(
        None, "--save-samples", help="Also write the samples as JSONL (re-run later with --samples)."
    ),
) -> None:
    """Single-frame and temporal-filter verification metrics (Table verification)."""
    from assistant.reasoning.evaluation import EvaluationConfig, SampleError, evaluate_verification

    if (samples is None) == (sessions is None):
        fail("give exactly one evidence source: --samples FILE or --sessions DIR", EXIT_USAGE)
    try:
        kb = load_kb(task_file(task))
    except KBValidationError as exc:
        fail(str(exc))
    try:
        data = (
            samples_from_jsonl(samples, kb)
            if samples is not None
            else samples_from_sessions(sessions, kb, stride)
        )
        result = evaluate_verification(data, kb, EvaluationConfig(outer_folds=folds, inner_folds=inner_folds))
    except (SourceError, SampleError) as exc:
        fail(str(exc))
    result["source"] = {"samples": str(samples)} if samples is not None else {"sessions": str(sessions)}
    try:
        if save_samples is not None:
            write_samples(save_samples, data)
        out.mkdir(parents=True, exist_ok=True)
        (out / "verification.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        fail(f"{out}: cannot write: {exc.strerror or exc}")
    console = out_console()
    console.print(
        f"{'Model and context':<28} {'N':>6} {'Sup. P':>7} {'Sup. R':>7} {'False Sup.':>10} {'Macro-F1':>9}",
        markup=False,
    )
    for key, label in (
        ("single_frame", "Verifier (single-frame)"),
        ("temporal", "Verifier (temporal filter)"),
    ):
        row = result[key]
        console.print(
            f"{label:<28} {row['N']:>6} {_fmt(row['sup_p']):>7} {_fmt(row['sup_r']):>7} "
            f"{_fmt(row['false_sup']):>10} {_fmt(row['macro_f1']):>9}",
            markup=False,
        )
    console.print(f"wrote {out / 'verification.json'}", markup=False)
