"""``inspect-assist replay annotations FILE.jsonl`` and ``inspect-assist replay trace FILE.mcap -o NEW.mcap``.

``replay trace`` re-runs speech, perception and reasoning offline on a recorded trace
(``clients.evaluation.trace_replay``) and prints how the claim and step timelines changed.

Replays annotated claim states and operator utterances through the same reasoning engine and intent
parser a live session uses, and prints the procedure timeline with the responses.

Each line of FILE is one JSON object, in time order:

* ``{"t": seconds, "claim": id, "state": "supported|contradicted|insufficient"}`` — an annotated
  state, entered as simulated spoken feedback (``ReasoningEngine.on_annotation``); extra keys such as
  the simulator's ``reason`` are ignored, so a simulated session's ``annotations.jsonl`` replays as is;
* ``{"t": seconds, "utterance": "text the operator said"}`` — parsed like live speech.

Blank lines are skipped. Any bad line stops the replay with ``FILE:LINE: message`` and exit code 2.
With ``--json`` each event prints one JSON object with ``t``, ``event``, ``response`` (text or null),
``responses``, ``intent``, ``current_step``, ``supported``, ``contradicted``, ``pending`` and
``completed_steps``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer
from rich.console import Console

from clients.commands._output import EXIT_USAGE, command_group, fail, out_console
from clients.commands._task import task_file
from kb import KBValidationError, TaskKB, load_kb

app = command_group("Replay recorded inputs through the reasoning engine.")

_STATES = ("supported", "contradicted", "insufficient")


class ReplayInputError(ValueError):
    """A line of the replay file that cannot be replayed."""

    def __init__(self, file: str, line: int, message: str) -> None:
        self.file, self.line, self.message = file, line, message
        super().__init__(f"{file}:{line}: {message}")


@dataclass(frozen=True, slots=True)
class ReplayEvent:
    line: int
    t: float
    claim: str | None = None
    state: str | None = None
    utterance: str | None = None


def parse_events(lines: Iterable[str], kb: TaskKB, file: str = "<input>") -> list[ReplayEvent]:
    """Validate every line first, so a bad file fails before anything is replayed."""
    step_claims = set(kb.step_claims())
    events: list[ReplayEvent] = []
    last_t = -math.inf
    for number, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text:
            continue
        try:
            obj = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ReplayInputError(file, number, f"not JSON: {exc.msg}") from None
        if not isinstance(obj, dict):
            raise ReplayInputError(file, number, "each line must be a JSON object")
        t = obj.get("t")
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0:
            raise ReplayInputError(file, number, f"'t' must be a non-negative number of seconds, got {t!r}")
        if t < last_t:
            raise ReplayInputError(file, number, f"events must be in time order ({t} after {last_t})")
        last_t = float(t)
        if "utterance" in obj:
            if "claim" in obj or "state" in obj:
                raise ReplayInputError(
                    file, number, "a line is either an utterance or a claim state, not both"
                )
            utterance = obj["utterance"]
            if not isinstance(utterance, str) or not utterance.strip():
                raise ReplayInputError(file, number, "'utterance' must be a non-empty string")
            events.append(ReplayEvent(number, float(t), utterance=utterance))
            continue
        claim, state = obj.get("claim"), obj.get("state")
        if claim is None or state is None:
            raise ReplayInputError(file, number, "a line needs 'utterance', or 'claim' and 'state'")
        if not isinstance(claim, str) or claim not in step_claims:
            known = ", ".join(sorted(step_claims))
            raise ReplayInputError(
                file, number, f"unknown claim {claim!r} for task {kb.task!r} (known: {known})"
            )
        if state not in _STATES:
            raise ReplayInputError(
                file, number, f"'state' must be one of {', '.join(_STATES)}, got {state!r}"
            )
        events.append(ReplayEvent(number, float(t), claim=claim, state=state))
    return events


def replay(events: Iterable[ReplayEvent], kb: TaskKB) -> Iterator[dict[str, Any]]:
    """Drive one engine through the events; yield one record per event (the ``--json`` lines)."""
    from assistant.reasoning import ReasoningEngine
    from assistant.speech.intents import IntentParser

    engine = ReasoningEngine(kb, t0=0.0)  # replay times are seconds from the session start
    parser = IntentParser(kb)
    for event in events:
        record: dict[str, Any] = {"t": event.t}
        if event.utterance is not None:
            intent = parser.parse(event.utterance, engine.intent_context())
            response = engine.on_intent(intent, event.t)
            responses = [response]
            record.update(
                event="utterance",
                utterance=event.utterance,
                intent={
                    "name": intent.name,
                    "confidence": intent.confidence,
                    "part": intent.slots.part,
                    "claim": intent.slots.claim,
                    "clarify": intent.clarify,
                },
            )
        else:
            assert event.claim is not None and event.state is not None
            update = engine.on_annotation(event.t, event.claim, event.state)
            responses = list(update.responses)
            record.update(event="annotation", claim=event.claim, state=event.state, intent=None)
        snap = engine.snapshot()
        record.update(
            response=" ".join(r.text for r in responses) if responses else None,
            responses=[
                {"text": r.text, "kind": r.kind, "grounded_on": list(r.grounded_on)} for r in responses
            ],
            current_step=snap.current_step,
            supported=list(snap.supported),
            contradicted=list(snap.contradicted),
            pending=list(snap.pending),
            completed_steps=list(snap.completed_steps),
        )
        yield record
    yield {"event": "end", **_timeline(engine, kb)}


def _timeline(engine: Any, kb: TaskKB) -> dict[str, Any]:
    memory = engine.memory
    return {
        "timeline": [{"t": c.t, "step": c.step, "source": c.source} for c in memory.completions],
        "history": [
            {"t": h.t, "claim": h.claim, "before": str(h.before), "after": str(h.after), "source": h.source}
            for h in memory.history
        ],
        "validity_labels": len(memory.validity_labels),
        "resolutions": len(memory.resolutions),
    }


def _load_task(task: str | None) -> TaskKB:
    return load_kb(task_file(task))


@app.command("annotations")
def annotations(
    file: Path = typer.Argument(..., help="JSONL file of annotated claim states and utterances."),
    task: str | None = typer.Option(
        None, "--task", help="Task KB: shipped name or YAML file (default: gearbox)."
    ),
    json_lines: bool = typer.Option(False, "--json", help="One JSON object per event instead of text."),
) -> None:
    """Replay annotations and utterances; print the timeline and the responses."""
    try:
        kb = _load_task(task)
    except KBValidationError as exc:
        fail(str(exc))
    try:
        lines = file.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        fail(f"{file}: cannot read: {getattr(exc, 'strerror', None) or exc}")
    try:
        events = parse_events(lines, kb, str(file))
    except ReplayInputError as exc:
        fail(str(exc))
    out = out_console()
    for record in replay(events, kb):
        if json_lines:
            if record["event"] != "end":
                print(json.dumps(record, sort_keys=True))
            continue
        _print_record(out, record, kb)


def _print_record(out: Console, record: dict[str, Any], kb: TaskKB) -> None:
    if record["event"] == "end":
        out.print("\nProcedure timeline:", markup=False)
        if not record["timeline"]:
            out.print("  no step completed", markup=False)
        for item in record["timeline"]:
            step = kb.step(item["step"])
            out.print(f"  {item['t']:7.2f}s  {step.id}  {step.name}  ({item['source']})", markup=False)
        out.print(
            f"  {record['validity_labels']} validity labels, {record['resolutions']} resolution records",
            markup=False,
        )
        return
    if record["event"] == "utterance":
        intent = record["intent"]
        what = f'"{record["utterance"]}" -> {intent["name"]}'
    else:
        what = f"{record['claim']} = {record['state']}"
    out.print(f"{record['t']:7.2f}s  {what}   [step {record['current_step'] or 'done'}]", markup=False)
    for r in record["responses"]:
        out.print(f"           {r['kind']}: {r['text']}", markup=False)


@app.command("trace")
def trace(
    file: Path = typer.Argument(..., help="A session trace (.mcap) recorded by the service."),
    output: Path = typer.Option(..., "-o", "--output", help="The new trace to write (.mcap)."),
    task: str | None = typer.Option(
        None, "--task", help="Task KB: shipped name or YAML file (default: gearbox)."
    ),
    detector: Path | None = typer.Option(None, "--detector", help="Detector weights (default: shipped)."),
    config: Path | None = typer.Option(
        None, "--config", help="YAML/JSON replay settings (clients.evaluation.trace_replay.ReplayOptions)."
    ),
    evidence: str = typer.Option(
        "rerun", "--evidence", help="rerun | detections | recorded (faster, fewer parts re-run)."
    ),
    speech: str = typer.Option("rerun", "--speech", help="rerun | recorded transcripts."),
) -> None:
    """Re-run speech, perception and reasoning on a trace offline; write a new trace and print the diff."""
    import time as _time

    import yaml
    from pydantic import ValidationError

    from clients.evaluation.live_trace import read_timelines
    from clients.evaluation.timeline_diff import diff_timelines, format_diff
    from clients.evaluation.trace_replay import ReplayOptions, load_recording, replay_recording
    from protocols import ProtocolError

    try:
        kb = _load_task(task)
    except KBValidationError as exc:
        fail(exc)
    settings: dict[str, Any] = {}
    if config is not None:
        try:
            text = config.read_text(encoding="utf-8")
            loaded = json.loads(text) if config.suffix == ".json" else yaml.safe_load(text)
        except (OSError, ValueError, yaml.YAMLError) as exc:
            fail(f"{config}: cannot read replay settings: {getattr(exc, 'strerror', None) or exc}")
        if not isinstance(loaded, dict):
            fail(f"{config}: replay settings must be a mapping", EXIT_USAGE)
        settings.update(loaded)
    settings.update(evidence=evidence, speech=speech)
    if detector is not None:
        settings["weights"] = str(detector)
    try:
        options = ReplayOptions.model_validate(settings)
    except ValidationError as exc:
        problem = exc.errors(include_url=False)[0]
        fail(f"replay settings: {'.'.join(str(p) for p in problem['loc'])}: {problem['msg']}", EXIT_USAGE)
    if output.resolve() == file.resolve():
        fail("the output must not be the input trace", EXIT_USAGE)
    try:
        recording = load_recording(file)
    except ProtocolError as exc:
        fail(exc)
    if not recording.frames:
        fail(f"{file}: the trace holds no frames to replay")
    t0 = _time.perf_counter()
    try:
        result = replay_recording(recording, kb, output, options)
    except (OSError, RuntimeError, ValueError) as exc:
        fail(exc)
    wall = _time.perf_counter() - t0
    out = out_console()
    out.print(
        f"replayed {result.frames} frames and {result.utterances} utterances of {result.recorded_s:.1f} s "
        f"in {wall:.1f} s ({result.recorded_s / max(wall, 1e-9):.1f}x real time) -> {result.path}",
        markup=False,
    )
    diffs = diff_timelines(read_timelines(file, kb), read_timelines(output, kb), list(kb.step_claims()))
    for line in format_diff(diffs):
        out.print(line, markup=False)
