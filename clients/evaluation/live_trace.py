"""Read a session trace and the simulator's ``truth.jsonl`` into the timelines ``live_scoring`` scores.

Clock: the session clock is seconds from the first recorded frame. Records stamped with a capture
time (``/reasoning/claims`` and ``/reasoning/proposal`` carry the frame's ``t_ns``) use it; records
stamped only on the service's wall clock (label-driven claim changes, responses) are mapped to the
capture clock by interpolating the (log time, capture time) pairs of the ``/glasses/image`` records,
which holds at any streaming speed.

A part-query answer *names* a part when exactly one KB part name comes first in its text (step names
are removed first, since they contain part words) and the text holds no hedge ("can't", "or the").
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clients.evaluation.live_scoring import ClaimTruth, ProposalEvent, ShownState, TruthFrame, Utterance
from kb import TaskKB
from protocols import Topic
from protocols.traces import read_trace

__all__ = ["SessionTimelines", "TraceClock", "named_part", "read_timelines", "read_truth", "trace_clock"]

_HEDGES = ("can't", "cannot", " or the ", "not sure", "i don't know")
_LOOSE_STATES = ("on_table",)


@dataclass(frozen=True)
class TraceClock:
    """Maps service wall-clock log times to session seconds via the image records."""

    log_ns: np.ndarray
    capture_ns: np.ndarray
    t0_ns: int

    def capture_s(self, t_ns: int) -> float:
        return (t_ns - self.t0_ns) / 1e9

    def log_s(self, log_ns: int) -> float:
        if self.log_ns.size == 0:
            return 0.0
        return (float(np.interp(log_ns, self.log_ns, self.capture_ns)) - self.t0_ns) / 1e9


@dataclass
class SessionTimelines:
    shown: list[ShownState]
    proposals: list[ProposalEvent]
    utterances: list[Utterance]
    evidence_times: list[float]


def read_truth(folder: Path) -> list[TruthFrame]:
    """``truth.jsonl`` of a rendered session as :class:`TruthFrame` rows."""
    frames: list[TruthFrame] = []
    for line in (Path(folder) / "truth.jsonl").read_text().splitlines():
        if not line.strip():
            continue
        row = json.loads(line)
        claims = {c: ClaimTruth(v["truth"], v["state"]) for c, v in row["claims"].items()}
        parts = row.get("parts", {})
        boxes = row.get("boxes", {})
        loose = tuple(p for p, s in parts.items() if s in _LOOSE_STATES and p in boxes)
        frames.append(TruthFrame(float(row["t_s"]), claims, tuple(row.get("carrying", ())), loose))
    return frames


def named_part(text: str, kb: TaskKB) -> str | None:
    """The one part a part-query answer names, or None when it hedges (module docstring)."""
    low = text.lower()
    if any(h in low for h in _HEDGES):
        return None
    for step in kb.steps:
        low = low.replace(step.name.lower(), " ")
    best: tuple[int, int, str] | None = None
    for part in kb.parts:
        for name in (part.name, *part.synonyms):
            m = re.search(rf"\b{re.escape(name.lower())}\b", low)
            if m and (best is None or (m.start(), -len(name)) < (best[0], best[1])):
                best = (m.start(), -len(name), part.id)
    return best[2] if best is not None else None


def trace_clock(path: Path) -> TraceClock:
    """The clock of one trace: its image records map log times to capture times (session seconds)."""
    pairs = sorted(
        (r.log_time_ns, r.publish_time_ns) for r in read_trace(path, [Topic.GLASSES_IMAGE], skip_invalid=True)
    )
    if not pairs:
        raise ValueError(f"{path}: no frames in the trace")
    log = np.array([p[0] for p in pairs], dtype=np.float64)
    cap = np.maximum.accumulate(np.array([p[1] for p in pairs], dtype=np.float64))
    return TraceClock(log, cap, int(min(p[1] for p in pairs)))


def read_timelines(path: Path, kb: TaskKB) -> SessionTimelines:
    """Shown claim states, step proposals and responses of one trace, on the session clock."""
    path = Path(path)
    clock = trace_clock(path)
    topics = [
        Topic.REASONING_CLAIMS,
        Topic.REASONING_PROPOSAL,
        Topic.DIALOGUE_RESPONSE,
        Topic.SPEECH_TRANSCRIPT,
        Topic.DIALOGUE_INTENT,
        Topic.PERCEPTION_EVIDENCE,
    ]
    shown: list[ShownState] = []
    proposals: list[ProposalEvent] = []
    responses: list[tuple[float, object]] = []
    heard: dict[int, str] = {}
    intents: dict[int, str] = {}
    evidence_times: list[float] = []
    for rec in read_trace(path, topics, skip_invalid=True):
        m = rec.message
        if rec.topic == Topic.REASONING_CLAIMS:
            t = clock.capture_s(m.t_ns) if m.t_ns else clock.log_s(rec.log_time_ns)
            shown.append(ShownState(t, m.claim, m.state))
        elif rec.topic == Topic.REASONING_PROPOSAL:
            if m.step is not None:
                t = clock.capture_s(m.t_ns) if m.t_ns else clock.log_s(rec.log_time_ns)
                proposals.append(ProposalEvent(t, m.step))
        elif rec.topic == Topic.DIALOGUE_RESPONSE:
            responses.append((clock.log_s(rec.log_time_ns), m))
        elif rec.topic == Topic.SPEECH_TRANSCRIPT and m.utterance_id is not None:
            heard[m.utterance_id] = m.text
        elif rec.topic == Topic.DIALOGUE_INTENT and m.utterance_id is not None:
            intents[m.utterance_id] = m.name
        elif rec.topic == Topic.PERCEPTION_EVIDENCE:
            evidence_times.append(clock.capture_s(m.t_ns))
    utterances: list[Utterance] = []
    for t, m in responses:
        uid = m.utterance_id
        intent = m.intent or (intents.get(uid) if uid is not None else None)
        g = m.grounded_on
        stated = {c: g.states[c] for c in g.claims if c in g.states}
        named = named_part(m.text, kb) if intent == "part_query" else None
        utterances.append(
            Utterance(
                t=t,
                text=m.text,
                kind=m.kind,
                heard=heard.get(uid) if uid is not None else None,
                intent=intent,
                stated=stated,
                named_part=named,
            )
        )
    shown.sort(key=lambda e: e.t)
    proposals.sort(key=lambda e: e.t)
    utterances.sort(key=lambda u: u.t)
    return SessionTimelines(shown, proposals, utterances, sorted(evidence_times))
