"""What every session of one service shares: KB, models, executors, metrics, the Zenoh bridge.

Built once at startup (loading the STT model and the detector takes a second or two) and closed at
shutdown. Sessions register here (as :class:`ResultReceiver`, so this module never imports the
session) so robot results arriving over Zenoh reach the right session.

The vision executor has one thread per session frame that may be batched (``vision.max_batch``) plus
one for the verify path: the threads wait on the analyzer's detector lock, and whichever holds it runs
the waiting frames of all sessions in one detector call (:mod:`assistant.vision`), so the shared
detector (not re-entrant, keeps tracing state) is used by one thread at a time.

The verify queryable (:meth:`Services.verify`) is called on a Zenoh thread. It runs the detector on
the vision executor and waits for the reply there; and it always uses the verifier's
robot-evaluation operating point (:meth:`ReasoningConfig.robot_evaluation`, DESIGN.md §8), whatever
preset the live sessions run with: a robot's re-verification is scored on its own operating point.
"""

from __future__ import annotations

import asyncio
import hashlib
import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from assistant.config import ServiceConfig
from assistant.metrics import ServiceMetrics
from assistant.reasoning.config import ReasoningConfig
from kb import KBValidationError, TaskKB, load_kb
from protocols import ClaimDeficit, InspectionResult, KeySpace, VerifyReply, VerifyRequest
from protocols.transport import TransportError

if TYPE_CHECKING:
    from assistant.live_view import LiveView
    from assistant.speech import PipelineConfig
    from assistant.speech.intents import IntentClassifier
    from assistant.speech.load import RecognizerLoad
    from assistant.speech.stt import WhisperSTT
    from assistant.vision import FrameAnalyzer
    from assistant.zenoh_bridge import ZenohBridge
    from protocols.traces import TraceWriter

__all__ = ["ResultReceiver", "ServiceMetrics", "ServiceStartupError", "Services"]

log = logging.getLogger(__name__)


class ResultReceiver(Protocol):
    """What the services need of a session: its id, its loop, its trace (a live view taps it), and a
    way to hand it a robot result."""

    id: str
    loop: asyncio.AbstractEventLoop | None
    trace: TraceWriter | None

    def deliver_result(self, result: InspectionResult) -> None: ...


class ServiceStartupError(RuntimeError):
    """The service cannot start: bad task file, missing model, Zenoh endpoint in use..."""


@dataclass
class Services:
    config: ServiceConfig
    kb: TaskKB
    kb_digest: str
    metrics: ServiceMetrics
    reasoning_config: ReasoningConfig
    vision_executor: ThreadPoolExecutor
    stt: WhisperSTT | None = None
    speech_config: PipelineConfig | None = None
    stt_executor: ThreadPoolExecutor | None = None
    stt_load: RecognizerLoad | None = None  # decodes in flight on stt_executor (partials yield to it)
    analyzer: FrameAnalyzer | None = None
    intent_classifier: IntentClassifier | None = None  # shared by every session's parser
    bridge: ZenohBridge | None = None
    live_view: LiveView | None = None
    robot_label_confidence: float = 0.9
    verify_timeout_s: float = 30.0
    verify_config: ReasoningConfig = field(default_factory=ReasoningConfig.robot_evaluation)
    _sessions: dict[str, ResultReceiver] = field(default_factory=dict)
    _loop: asyncio.AbstractEventLoop | None = None

    @property
    def detector(self) -> Any:
        return self.analyzer

    @classmethod
    def build(cls, config: ServiceConfig) -> Services:
        try:
            kb = load_kb(config.task)
        except KBValidationError as exc:
            raise ServiceStartupError(f"task file is invalid:\n{exc}") from None
        digest = hashlib.sha256(config.task.read_bytes()).hexdigest()[:16]
        preset = config.reasoning_preset
        if preset not in ("live", "robot_evaluation"):
            raise ServiceStartupError(f"unknown reasoning preset {preset!r} (live | robot_evaluation)")
        reasoning = _reasoning_config(config)
        svc = cls(
            config=config,
            kb=kb,
            kb_digest=digest,
            metrics=ServiceMetrics(),
            reasoning_config=reasoning,
            vision_executor=ThreadPoolExecutor(
                max_workers=config.vision.max_batch + 1, thread_name_prefix="vision"
            ),
        )
        try:
            svc._start_models()
            svc._start_bridge()
            svc._start_live_view()
        except Exception:
            svc.close()
            raise
        return svc

    def _start_models(self) -> None:
        cfg = self.config
        if cfg.speech.enabled:
            from assistant.speech import PipelineConfig, STTConfig, STTModelError, VADConfig, WhisperSTT
            from assistant.speech.load import RecognizerLoad
            from assistant.speech.turns import EndOfTurnConfig

            # Bias recognition towards the task's words: part names and step names (DESIGN.md §10).
            vocabulary = tuple(
                dict.fromkeys([p.name for p in self.kb.parts] + [s.name for s in self.kb.steps])
            )
            try:
                self.stt = WhisperSTT(
                    STTConfig(
                        model=cfg.speech.model,
                        compute_type=cfg.speech.compute_type,
                        cpu_threads=cfg.speech.cpu_threads,
                        num_workers=cfg.speech.num_workers,
                        beam_size=cfg.speech.beam_size,
                        vocabulary=vocabulary,
                    )
                )
            except STTModelError as exc:
                raise ServiceStartupError(str(exc)) from None
            self.stt.warmup()
            self.speech_config = PipelineConfig(
                vad=VADConfig(min_silence_ms=cfg.speech.silence_ms),
                turns=EndOfTurnConfig(early_silence_ms=cfg.speech.turn_silence_ms),
                partial_interval_ms=cfg.speech.partial_interval_ms if cfg.speech.partials else None,
                vocabulary=vocabulary,
            )
            self.stt_executor = ThreadPoolExecutor(
                max_workers=cfg.speech.num_workers, thread_name_prefix="stt"
            )
            self.stt_load = RecognizerLoad(cfg.speech.num_workers, cfg.speech.partial_max_running)
        if cfg.intents.classifier:
            from assistant.speech.intents import IntentClassifier, IntentClassifierError

            head = Path(cfg.intents.head) if cfg.intents.head else None
            try:
                self.intent_classifier = IntentClassifier.shipped(head)
            except IntentClassifierError as exc:
                raise ServiceStartupError(str(exc)) from None
        if cfg.vision.enabled:
            from assistant.vision import FrameAnalyzer

            self.analyzer = FrameAnalyzer.build(self.kb, cfg.vision)

    def _start_bridge(self) -> None:
        if not self.config.zenoh_enabled:
            return
        from assistant.zenoh_bridge import ZenohBridge

        bridge = ZenohBridge(
            self.config.zenoh,
            KeySpace(self.config.site, self.config.key_prefix),
            self.config.service_id,
            on_result=self._on_result_thread,
            verify=self.verify if self.analyzer is not None else None,
        )
        try:
            bridge.start()
        except TransportError as exc:
            raise ServiceStartupError(str(exc)) from None
        self.bridge = bridge

    def _start_live_view(self) -> None:
        if self.config.live_view.port is None:
            return
        from assistant.live_view import LiveView, LiveViewError

        try:
            self.live_view = LiveView(
                self.config.live_view, name=self.config.service_id or "inspect-assist"
            ).start()
        except LiveViewError as exc:
            raise ServiceStartupError(str(exc)) from None

    def close(self) -> None:
        if self.live_view is not None:
            self.live_view.close()
            self.live_view = None
        if self.bridge is not None:
            self.bridge.close()
            self.bridge = None
        self.vision_executor.shutdown(wait=False, cancel_futures=True)
        if self.stt_executor is not None:
            self.stt_executor.shutdown(wait=False, cancel_futures=True)

    # -- sessions ----------------------------------------------------------------------------------
    def register_session(self, session: ResultReceiver) -> None:
        self._sessions[session.id] = session
        self._loop = session.loop
        if self.live_view is not None and session.trace is not None:
            session.trace.add_tap(self.live_view.tap(session.id))

    def unregister_session(self, session: ResultReceiver) -> None:
        self._sessions.pop(session.id, None)
        if self.live_view is not None:
            self.live_view.forget(session.id)
        if self.analyzer is not None:
            self.analyzer.forget(session.id)

    def publish_deficit(self, deficit: ClaimDeficit) -> bool:
        if self.bridge is None:
            return False
        ok = self.bridge.publish_deficit(deficit)
        if ok:
            self.metrics.deficits.inc()
        return ok

    def _on_result_thread(self, result: InspectionResult) -> None:
        """Zenoh thread: hand the result to its session on the loop (unknown sessions are ignored)."""
        loop = self._loop
        if loop is None:
            return
        loop.call_soon_threadsafe(self._deliver_result, result)

    def _deliver_result(self, result: InspectionResult) -> None:
        session = self._sessions.get(result.session)
        if session is None:
            log.info("inspection result for unknown session %s ignored", result.session)
            return
        session.deliver_result(result)

    # -- the shared verifier -----------------------------------------------------------------------
    def verify(self, request: VerifyRequest) -> VerifyReply:
        """Zenoh verify queryable: the live perception on the vision executor, robot operating point.

        Blocks the calling (Zenoh) thread until the vision thread has answered; a verification that
        takes longer than ``verify_timeout_s`` raises ``TimeoutError`` (the bridge replies an error).
        """
        from assistant.verify import verify_image

        if self.analyzer is None:
            raise RuntimeError("this service runs without perception")
        future = self.vision_executor.submit(
            verify_image, self.kb, self.analyzer, self.verify_config, request
        )
        return future.result(timeout=self.verify_timeout_s)


def _reasoning_config(config: ServiceConfig) -> ReasoningConfig:
    """The sessions' reasoning point: the preset, with the crops' own live point when they run."""
    if config.reasoning_preset == "robot_evaluation":
        return ReasoningConfig.robot_evaluation()
    if config.vision.enabled and config.vision.slot_identity:
        return ReasoningConfig.live_with_slot_identity()
    return ReasoningConfig.live()
