"""One glasses session: the wiring of its processors (:mod:`assistant.processors`).

The session builds one processor per job - ingest, speech, vision, verification, dialogue, deficits,
robot results - connects them through their narrow ports, and owns their lifecycle and the trace.
It does no work of its own beyond answering ``session.update``.

Threading model (why it is safe):

* Everything that touches the reasoning engine, the outbox and the deficit timers runs on the
  asyncio loop. The engine is pure and fast (well under a millisecond per frame).
* JPEG decoding and perception run on the shared vision executor; speech recognition runs on the
  speech pipeline's worker. Their results come back to the loop (``run_in_executor`` /
  ``call_soon_threadsafe``).
* Frames follow latest-frame-wins backpressure (:class:`~assistant.processors.VisionProcessor`);
  audio is never dropped at ingest, the speech pipeline bounds its own backlog.
* Each server event gets the next ``seq`` and a server timestamp on the loop, then goes to an outbox
  drained by one writer task, so events leave in ``seq`` order.

Clocks: the engine and every supervision record run on the glasses' capture clock
(:class:`~assistant.processors.CaptureClock`), so the trace's ``publish_time`` joins a label, its
verdicts and its frames; ``log_time`` is the server clock.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import time
from collections.abc import Awaitable, Callable, Mapping
from typing import Any

from assistant.deficits import DeficitTracker
from assistant.outbox import EventOutbox
from assistant.processors import (
    CaptureClock,
    ClaimBoard,
    DeficitProcessor,
    DialogueProcessor,
    IngestProcessor,
    ResponseSender,
    RobotResultProcessor,
    SessionOutput,
    SpeechProcessor,
    SupervisionRecorder,
    VerificationProcessor,
    VisionProcessor,
)
from assistant.reasoning.engine import ReasoningEngine
from assistant.services import Services
from assistant.speech import SpeechPipeline
from assistant.speech.intents import IntentParser
from assistant.speech.turns import IntentTurnJudge
from assistant.utterances import UtteranceLedger
from protocols import InspectionResult, SessionCreatedEvent, SessionInfo, SessionUpdate, Topic
from protocols.traces import TraceConfig, TraceWriter

__all__ = ["Session", "flat_config"]

log = logging.getLogger(__name__)
_SUPPORTED_RATES = (16000,)


def flat_config(sections: Mapping[str, Any]) -> dict[str, str | int | float | bool | None]:
    """Nested settings as dotted scalar keys (lists and other values as JSON text), for SessionInfo."""
    out: dict[str, str | int | float | bool | None] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, Mapping):
            for key, inner in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), inner)
        elif value is None or isinstance(value, str | int | float | bool):
            out[prefix] = value
        else:
            out[prefix] = json.dumps(value, default=str)

    walk("", sections)
    return out


class _MetricsPort:
    """The processors' SessionMetrics port on the service's metrics."""

    def __init__(self, services: Services) -> None:
        self._m = services.metrics

    def frame_received(self) -> None:
        self._m.frames.inc()

    def frame_dropped(self) -> None:
        self._m.frames_dropped.inc()

    def audio_dropped(self, samples: float) -> None:
        self._m.audio_dropped.inc(samples)

    def transcript_done(self, stt_ms: float) -> None:
        self._m.stt_ms.observe(stt_ms)

    def response_sent(self, total_ms: float) -> None:
        self._m.response_ms.observe(total_ms)

    def claim_shown(self, frame_to_claim_ms: float) -> None:
        self._m.frame_to_claim_ms.observe(frame_to_claim_ms)

    def error(self, code: str) -> None:
        self._m.errors.inc(code=code)


class Session:
    def __init__(self, session_id: str, services: Services, send: Callable[[str], Awaitable[None]]) -> None:
        self.id = session_id
        self.svc = services
        self.kb = services.kb
        self.loop: asyncio.AbstractEventLoop | None = None
        self.closed = False
        self.close_requested = False  # the client sent session.close; the socket loop ends
        self.started_ns = time.time_ns()
        self.client: str | None = None
        self.sample_rate = 16000
        self.intrinsics = None
        self.engine = ReasoningEngine(self.kb, services.reasoning_config)
        self.metrics = _MetricsPort(services)
        self.clock = CaptureClock()
        self.ledger = UtteranceLedger()
        self.outbox = EventOutbox(
            session_id,
            send,
            max_events=services.config.limits.outbox_events,
            on_drop=services.metrics.events_dropped.inc,
        )
        self.output = SessionOutput(self.outbox, None, on_error=self.metrics.error)
        self.trace: TraceWriter | None = None
        self.speech_pipeline: SpeechPipeline | None = None
        self._tasks: list[asyncio.Task] = []
        self._background: set[asyncio.Future] = set()
        self._build_processors()

    def _build_processors(self) -> None:
        svc, out, engine, clock = self.svc, self.output, self.engine, self.clock
        self.board = ClaimBoard(self.kb, engine.memory, out, out, engine.shown_state)
        self.recorder = SupervisionRecorder(self.kb, engine.memory, out)
        self.responses = ResponseSender(engine, self.board, out, out, self.metrics, clock)
        self.deficits = DeficitProcessor(
            self.id, engine, DeficitTracker(svc.config.deficits), svc, out, out, clock
        )
        self.verification = VerificationProcessor(
            engine, self.board, self.recorder, self.deficits, self.responses, out, out, self.metrics
        )
        self.dialogue = DialogueProcessor(
            engine,
            IntentParser(self.kb, classifier=svc.intent_classifier),
            self.board,
            self.recorder,
            self.deficits,
            self.responses,
            out,
            out,
            clock,
        )
        self.robot = RobotResultProcessor(
            engine, self.board, self.recorder, self.responses, out, out, clock, svc.robot_label_confidence
        )
        self.speech = SpeechProcessor(self.ledger, self.dialogue, self.responses, out, out, self.metrics)
        self.vision: VisionProcessor | None = None
        if svc.analyzer is not None:
            self.vision = VisionProcessor(
                self.id, svc.analyzer, svc.vision_executor, self.verification, out, out, self.metrics
            )
        limits = svc.config.limits
        self.ingest = IngestProcessor(
            self,
            self.dialogue,
            self.ledger,
            out,
            out,
            self.metrics,
            clock,
            frames=self.vision,
            max_text_bytes=limits.max_text_bytes,
            max_binary_bytes=limits.max_binary_bytes,
        )

    # -- lifecycle ---------------------------------------------------------------------------------
    async def start(self) -> None:
        self.loop = asyncio.get_running_loop()
        svc = self.svc
        svc.metrics.sessions.inc()
        svc.metrics.sessions_total.inc()
        self.outbox.start()
        self.trace = TraceWriter(TraceConfig(directory=svc.config.trace_dir), self.id, self._info("start"))
        self.output.trace = self.trace
        self.deficits.trace_file = self.trace.path.name
        if svc.stt is not None:
            # The rules alone judge the end of a turn: it runs on every partial transcript, and
            # an unrecognised request only keeps the longer pause (the measured cut-early rate is theirs).
            judge = IntentTurnJudge(
                IntentParser(self.kb), svc.speech_config.turns, self.engine.intent_context
            )
            self.speech_pipeline = SpeechPipeline(
                svc.speech_config,
                svc.stt,
                self.speech.enqueue,
                loop=self.loop,
                executor=svc.stt_executor,
                turn_judge=judge,
                load=svc.stt_load,
            )
            self.ingest.audio = self.speech_pipeline
            self._tasks.append(asyncio.create_task(self.speech.run(), name=f"speech-{self.id}"))
        if self.vision is not None:
            self._tasks.append(asyncio.create_task(self.vision.run(), name=f"vision-{self.id}"))
        svc.register_session(self)
        await self.output.emit(
            SessionCreatedEvent,
            task=self.kb.task,
            task_title=self.kb.title,
            sample_rate=self.sample_rate,
            max_frame_bytes=svc.config.limits.max_binary_bytes,
            max_event_bytes=svc.config.limits.max_text_bytes,
            trace=self.trace.path.name,
        )

    def _info(self, reason: str) -> SessionInfo:
        svc = self.svc
        return SessionInfo(
            session=self.id,
            task=self.kb.task,
            task_title=self.kb.title,
            kb_digest=svc.kb_digest,
            client=self.client,
            sample_rate=self.sample_rate,
            intrinsics=self.intrinsics,
            started_ns=self.started_ns,
            software="inspect-assist",
            config=flat_config(
                {
                    "service": svc.config.model_dump(mode="json"),
                    "reasoning": svc.reasoning_config.model_dump(mode="json"),
                }
            ),
            reason=reason,  # type: ignore[arg-type]
            reasoning_preset=svc.config.reasoning_preset,
        )

    async def close(self, reason: str = "closed") -> None:
        if self.closed:
            return
        self.closed = True
        self.svc.unregister_session(self)
        self.speech.stop()
        if self.vision is not None:
            self.vision.stop()
        if self.speech_pipeline is not None:
            await asyncio.to_thread(self.speech_pipeline.close)
        for task in self._tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        await self.outbox.finish()
        if self.trace is not None:
            await asyncio.to_thread(self.trace.close)
        self.svc.metrics.sessions.dec()
        log.info("session %s closed: %s", self.id, reason)

    async def fatal(self, code: str, message: str) -> None:
        """A hard limit was hit: say why, then the caller closes the socket."""
        await self.output.error(code, message, fatal=True)
        await self.outbox.finish(timeout=2.0)

    @property
    def errors(self) -> int:
        return self.output.errors

    # -- ingest (the socket loop calls these) ------------------------------------------------------
    async def on_text(self, text: str) -> None:
        await self.ingest.process_message(text)

    async def on_binary(self, data: bytes) -> None:
        await self.ingest.process_message(data)

    # -- SessionControl port -----------------------------------------------------------------------
    async def update(self, event: SessionUpdate) -> None:
        """``session.update``: audio rate, intrinsics, client name; traced as a new SessionInfo."""
        if event.sample_rate not in _SUPPORTED_RATES:
            await self.output.error(
                "unsupported_sample_rate", f"audio must be 16 kHz mono PCM16, got {event.sample_rate} Hz"
            )
            return
        self.sample_rate = event.sample_rate
        self.ingest.sample_rate = self.speech.sample_rate = event.sample_rate
        self.intrinsics = event.intrinsics or self.intrinsics
        if self.vision is not None:
            self.vision.intrinsics = self.intrinsics
        self.client = event.client or self.client
        self.output.record(Topic.SESSION_INFO, self._info("session.update"), self.clock.now_ns())

    def request_close(self) -> None:
        self.close_requested = True

    # -- robot results -----------------------------------------------------------------------------
    def deliver_result(self, result: InspectionResult) -> None:
        """Called on the loop by the services when a robot result for this session arrives."""
        if self.closed:
            return
        task = asyncio.ensure_future(self.robot.process_result(result))
        self._background.add(task)
        task.add_done_callback(self._background.discard)

    # -- inspection over HTTP ----------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        snap = self.engine.snapshot()
        return {
            "session": self.id,
            "task": self.kb.task,
            "client": self.client,
            "current_step": snap.current_step,
            "frames_received": self.ingest.frames_received,
            "frames_dropped": self.vision.frames_dropped if self.vision is not None else 0,
            "events_created": self.outbox.seq,
            "events_queued": self.outbox.queued,
            "events_dropped": self.outbox.dropped,
            "trace": self.trace.path.name if self.trace else None,
        }

    def detail(self) -> dict[str, Any]:
        snap = self.engine.snapshot()
        memory = self.engine.memory
        return {
            **self.summary(),
            "supported": list(snap.supported),
            "contradicted": list(snap.contradicted),
            "pending": list(snap.pending),
            "completed_steps": list(snap.completed_steps),
            "claims": {c: memory.state(c).value for c in self.kb.step_claims()},
            "deficits": [d.claim for d in self.deficits.sent],
            "inspection_results": [r.model_dump(mode="json") for r in self.robot.results],
            "frames_processed": self.vision.frames_processed if self.vision is not None else 0,
            "errors": self.errors,
        }
