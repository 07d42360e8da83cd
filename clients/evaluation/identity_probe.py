"""Identity asked on every frame: "which part am I holding?" put to the assistant at each frame.

The live evaluation scores the part queries the simulated operator happens to ask, four or five per
ten sessions - too few to tell one way of answering from another. This probe replays a trace's
recorded evidence through a fresh :class:`~assistant.reasoning.ReasoningEngine` and, after every
frame, asks its responder the part query, reading the part the answer names as the live scoring
does (``live_trace.named_part``). A named part is correct by the live scoring's rule
(``live_scoring``: ``identity_accuracy``): it is being carried, or, with nothing carried, it is among
the loose parts in view; frames with neither are skipped. Frames with and without a carry are
counted apart, since they ask different things of the assistant (follow the hand, or read the
table).

Choices: the engine's memory comes from vision alone - the trace's spoken confirmations are not
applied (the probe asks about identity, which reads memory only to skip parts whose step is done);
the reasoning preset is the one the trace was made or replayed with (``ReasoningConfig.live`` for a
streamed run). A probe response is never sent or recorded; it runs on its own responder, so the
engine's dialogue state is untouched.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from assistant.reasoning import ReasoningConfig, ReasoningEngine, Responder
from assistant.speech.intents import Intent, IntentSlots
from clients.evaluation.live_scoring import TruthFrame
from clients.evaluation.live_trace import named_part, trace_clock
from kb import TaskKB
from protocols import Topic
from protocols.traces import read_trace

__all__ = ["IdentityProbe", "probe_identity"]

_QUERY = Intent("part_query", IntentSlots(), 1.0, "which part am I holding?")


@dataclass(frozen=True, slots=True)
class IdentityProbe:
    """Answers to the part query on every scorable frame, with and without a carry."""

    carrying_frames: int = 0
    carrying_named: int = 0
    carrying_correct: int = 0
    idle_frames: int = 0
    idle_named: int = 0
    idle_correct: int = 0


def probe_identity(
    trace: Path, frames: Sequence[TruthFrame], kb: TaskKB, reasoning: ReasoningConfig | None = None
) -> IdentityProbe:
    """Ask the part query after every frame of ``trace`` and score the answers against ``frames``."""
    engine = ReasoningEngine(kb, reasoning or ReasoningConfig.live())
    responder = Responder(kb, engine.config.responder)
    counts = dict.fromkeys(IdentityProbe.__dataclass_fields__, 0)
    clock = trace_clock(trace)
    i = 0
    for record in read_trace(trace, [Topic.PERCEPTION_EVIDENCE], skip_invalid=True):
        message = record.message
        engine.on_evidence(message)
        t = clock.capture_s(message.t_ns)
        while i + 1 < len(frames) and frames[i + 1].t <= t + 1e-6:
            i += 1
        if not frames or frames[i].t > t + 1e-6:
            continue
        truth = frames[i]
        wanted = truth.carrying or truth.loose_in_view
        if not wanted:
            continue
        kind = "carrying" if truth.carrying else "idle"
        counts[f"{kind}_frames"] += 1
        part = named_part(responder.respond(_QUERY, engine.view()).text, kb)
        if part is not None:
            counts[f"{kind}_named"] += 1
            counts[f"{kind}_correct"] += part in wanted
    return IdentityProbe(**counts)
