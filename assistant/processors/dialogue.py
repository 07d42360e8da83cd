"""Operator input to answers: spoken or typed utterances and button feedback.

An utterance is parsed into an intent (``intent`` event, traced on ``/dialogue/intent``), answered
by the engine, and the answer is sent. A confirmation or correction - spoken, typed or a button -
that memory applied as a label is traced as a :class:`~protocols.FeedbackRecord` on
``/dialogue/feedback`` (channel ``voice`` / ``text`` / ``button``, confidence rho, utterance id and
text), followed by the validity and resolution records it produced. A request for a check goes out
as a deficit with reason ``operator_request``; the answer says so when no robot took it.

Every utterance is also traced as a ``LogLine`` (name ``operator``) on ``/dialogue/log``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

from assistant.processors.claims import ClaimBoard
from assistant.processors.clock import CaptureClock
from assistant.processors.deficits import DeficitProcessor
from assistant.processors.ports import EventSink, TraceSink
from assistant.processors.responses import ResponseSender, ResponseTiming
from assistant.processors.supervision import LabelContext, SupervisionRecorder
from assistant.reasoning.engine import ReasoningEngine
from assistant.speech.intents import IntentParser
from protocols import Feedback, FeedbackRecord, IntentEvent, IntentSlots, LogLine, Topic

__all__ = ["DialogueProcessor", "Utterance"]


@dataclass(frozen=True, slots=True)
class Utterance:
    """One thing the operator said or typed."""

    utterance_id: int
    text: str
    source: Literal["voice", "text"]
    t_ns: int  # capture clock: end of speech, or the estimate when a query was typed
    timing: ResponseTiming = field(default_factory=ResponseTiming)
    start_ns: int | None = None  # capture clock: start of speech (None when typed)


class DialogueProcessor:
    def __init__(
        self,
        engine: ReasoningEngine,
        intents: IntentParser,
        board: ClaimBoard,
        recorder: SupervisionRecorder,
        deficits: DeficitProcessor,
        responses: ResponseSender,
        events: EventSink,
        trace: TraceSink,
        clock: CaptureClock,
    ) -> None:
        self.engine = engine
        self.intents = intents
        self.board = board
        self.recorder = recorder
        self.deficits = deficits
        self.responses = responses
        self.events = events
        self.trace = trace
        self.clock = clock

    async def process_input(self, item: Utterance | Feedback) -> None:
        if isinstance(item, Utterance):
            await self._utterance(item)
        else:
            await self._feedback(item)

    async def _utterance(self, u: Utterance) -> None:
        self.trace.record(Topic.DIALOGUE_LOG, LogLine(t_ns=u.t_ns, name="operator", message=u.text), u.t_ns)
        started = u.start_ns / 1e9 if u.start_ns is not None else None
        intent = self.intents.parse(u.text, self.engine.intent_context(started))
        event = await self.events.emit(
            IntentEvent,
            utterance_id=u.utterance_id,
            name=intent.name,
            slots=IntentSlots(part=intent.slots.part, claim=intent.slots.claim, step=intent.slots.step),
            confidence=float(min(1.0, max(0.0, intent.confidence))),
            text=u.text,
        )
        self.trace.record(Topic.DIALOGUE_INTENT, event, u.t_ns)
        labels_before = len(self.engine.memory.validity_labels)
        response = self.engine.on_intent(intent, u.t_ns / 1e9, started)
        self._trace_labels(labels_before, u.source, u.utterance_id, u.text, u.t_ns)
        self.recorder.drain(LabelContext(u.source, u.utterance_id, u.t_ns))
        if intent.name == "request_check" and response.claim and not response.asserted:
            verdict = self.engine.verdicts.get(response.claim)
            if not await self.deficits.process_claim(response.claim, verdict, "operator_request"):
                response = replace(
                    response, text=response.text + " No inspection robot is connected right now."
                )
        await self.responses.send(response, u.utterance_id, u.timing)

    async def _feedback(self, event: Feedback) -> None:
        kb = self.engine.kb
        if event.claim is not None and not kb.has_claim(event.claim):
            await self.events.error("unknown_claim", f"claim {event.claim!r} is not in task {kb.task!r}")
            return
        t_ns = event.t_ns if event.t_ns is not None else self.clock.now_ns()
        timing = ResponseTiming.now()
        labels_before = len(self.engine.memory.validity_labels)
        response = self.engine.on_feedback(event.claim, event.value, t_ns / 1e9)
        self._trace_labels(labels_before, "button", None, "", t_ns)
        self.recorder.drain(LabelContext("button", None, t_ns))
        await self.responses.send(response, None, timing)
        await self.board.refresh(self.engine.verdicts, t_ns)

    def _trace_labels(
        self,
        labels_before: int,
        source: Literal["button", "voice", "text"],
        utterance_id: int | None,
        text: str,
        t_ns: int,
    ) -> None:
        """A FeedbackRecord for every label the last engine call put into memory."""
        for label in self.engine.memory.validity_labels[labels_before:]:
            step = self.engine.kb.step_of_claim(label.claim)
            record = FeedbackRecord(
                t_ns=t_ns,
                claim=label.claim,
                value="confirm" if label.label > 0 else "correct",
                source=source,
                confidence=min(1.0, max(0.0, label.rho)),
                step=step.id if step is not None else None,
                utterance_id=utterance_id,
                text=text,
            )
            self.trace.record(Topic.DIALOGUE_FEEDBACK, record, t_ns)
