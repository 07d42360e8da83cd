"""Frame analysis for live sessions: JPEG decode + perception, one tracker state per session.

The detector (the expensive part, ~20-30 ms per frame at 320 px) is loaded once and shared; each
session gets its own :class:`~assistant.perception.PerceptionPipeline` so tracks never mix between
sessions.

Batching across sessions (flat combining): :meth:`FrameAnalyzer.analyze` may be called from several
vision threads at once, one per session with a frame waiting. Each call decodes its JPEG in its own
thread (OpenCV releases the GIL), queues the image and then takes the detector lock; whoever holds it
runs *every* queued image - up to ``max_batch``; for the traced torch backend rounded down to a
power of two so the network sees few input shapes - in one batched detector call and hands each caller its detections. Only the
detector call is serialised: each caller then runs its own session's tracking and role scoring in
its own thread, so the next batch can start meanwhile. The detector is used by one thread at a time
(also by :meth:`analyze_once`, the robot's verify path), and a frame never waits behind more than
one batch.

Geometry: a ``camera.pose`` event from the glasses (same capture timestamp, or the latest before the
frame) makes the pose *known*; otherwise the evidence carries ``source="none"``.
"""

from __future__ import annotations

import logging
import threading
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from assistant.config import VisionSettings
from assistant.perception import (
    DEFAULT_WEIGHTS,
    Detector,
    DetectorConfig,
    KnownPoseProvider,
    PerceptionConfig,
    PerceptionError,
    PerceptionPipeline,
    TrackerConfig,
    int8_graph_path,
    int8_graph_problem,
)
from assistant.perception.slot_identity import SlotIdentityClassifier, SlotIdentityConfig, SlotIdentityError
from kb import TaskKB
from protocols import CameraGeometry, CameraIntrinsics, Detection, Evidence, Pose, ProtocolError

__all__ = ["FrameAnalyzer", "FrameRequest", "batch_size_for", "decode_jpeg", "resolve_precision"]

SLOT_IDENTITY_KEEP = 0.8  # identity kept along tracks with the crops (replayed operating point, README)
# The live stream's perception point (replayed, README: live claims): how surely a target is seen is
# kept along its track (``tracking.PresenceAccumulator``), and a faint box on the target does not
# fill its slot (``PerceptionConfig.occupied_min_confidence``). Live only: the robot's single views
# have no track to keep anything along, and its figures were measured without them.
LIVE_PRESENCE_KEEP = 0.98
LIVE_OCCUPIED_MIN_CONFIDENCE = 0.3

log = logging.getLogger(__name__)


MIN_FRAME_SIDE = 8  # the detector's smallest input (assistant.perception.Detector)


def decode_jpeg(jpeg: bytes) -> np.ndarray:
    """RGB uint8 image of a JPEG; anything OpenCV cannot decode, or smaller than
    ``MIN_FRAME_SIDE`` a side, is a ``bad_jpeg`` ProtocolError."""
    import cv2

    buf = np.frombuffer(jpeg, dtype=np.uint8)
    bgr = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    if bgr is None or bgr.ndim != 3:
        raise ProtocolError("bad_jpeg", "frame payload is not a decodable JPEG image")
    if min(bgr.shape[:2]) < MIN_FRAME_SIDE:  # would fail the whole detector batch it joins
        h, w = bgr.shape[:2]
        raise ProtocolError("bad_jpeg", f"frame is {w}x{h} px; frames need >= {MIN_FRAME_SIDE} px a side")
    return bgr[:, :, ::-1].copy()


def resolve_precision(weights: Path | None, backend: str) -> tuple[Literal["float32", "int8"], str]:
    """``vision.precision = "auto"``: int8 when it can run these weights, else float32, and why."""
    path = weights or DEFAULT_WEIGHTS
    if backend != "onnxruntime":
        return "float32", f"the {backend} backend runs float32 only"
    problem = int8_graph_problem(path)
    if problem is not None:
        return "float32", str(problem)
    return "int8", f"{int8_graph_path(path).name}, quantized from {path.name}"


def batch_size_for(waiting: int, max_batch: int, powers_of_two: bool = True) -> int:
    """How many waiting requests one detector call takes: all of them up to ``max_batch``; with
    ``powers_of_two`` (a network traced per input shape) the largest power of two <= both."""
    n = max(1, min(waiting, max_batch))
    return 1 << (n.bit_length() - 1) if powers_of_two else n


@dataclass
class FrameRequest:
    """One session's decoded frame waiting for the detector, and where its detections go."""

    session: str
    rgb: np.ndarray
    detections: Future[list[Detection]] = field(default_factory=Future)


class FrameAnalyzer:
    """Shared detector + per-session perception pipelines; frames of concurrent sessions batched."""

    def __init__(
        self,
        kb: TaskKB,
        detector: Detector,
        config: PerceptionConfig,
        max_batch: int = 8,
        slot_identity: SlotIdentityClassifier | None = None,
    ) -> None:
        if max_batch < 1:
            raise ValueError(f"max_batch must be >= 1, got {max_batch}")
        self.kb = kb
        self.detector = detector
        self.config = config
        self._slot_identity = slot_identity  # shared by the sessions' pipelines (None: each builds its own)
        self.max_batch = max_batch
        self._pipelines: dict[str, PerceptionPipeline] = {}
        self._providers: dict[str, KnownPoseProvider] = {}
        self._lock = threading.Lock()  # guards the pipeline maps
        self._detector_lock = threading.Lock()  # one thread in the detector at a time
        self._queue_lock = threading.Lock()
        self._waiting: list[FrameRequest] = []
        self.batches: dict[int, int] = {}  # batch size -> detector calls of that size (diagnostics)
        # A traced torch network is specialised per input shape: keep to few batch sizes. ONNX Runtime
        # runs any batch size at the same cost per image, so it takes every waiting frame.
        self._pow2 = detector.config.backend == "torch" and detector.config.jit

    @property
    def waiting(self) -> int:
        """Frames queued for the next detector call."""
        with self._queue_lock:
            return len(self._waiting)

    @property
    def slot_identity(self) -> SlotIdentityClassifier | None:
        """The crop classifier the sessions' pipelines share (None: each builds its own, or off)."""
        return self._slot_identity

    @property
    def detector_lock(self) -> threading.Lock:
        """Held while the shared detector runs (tests hold it to line frames up for one batch)."""
        return self._detector_lock

    @classmethod
    def build(cls, kb: TaskKB, settings: VisionSettings) -> FrameAnalyzer:
        weights = Path(settings.weights) if settings.weights else None
        precision, why = settings.precision, "vision.precision"
        if precision == "auto":
            precision, why = resolve_precision(weights, settings.backend)
        log.info("detector precision %s: %s", precision, why)
        try:
            det_cfg = DetectorConfig(
                imgsz=settings.imgsz,
                conf=settings.conf,
                backend=settings.backend,
                threads=settings.threads,
                precision=precision,
            )
        except ValueError as exc:
            raise RuntimeError(f"bad vision settings: {exc}") from None
        crops: Path | Literal[False] | None = False
        if settings.slot_identity:
            crops = Path(settings.slot_identity_weights) if settings.slot_identity_weights else None
        # with the crops, identity is kept along tracks (ReasoningConfig.live_with_slot_identity)
        tracker = TrackerConfig(
            identity_keep=SLOT_IDENTITY_KEEP if crops is not False else 0.0, presence_keep=LIVE_PRESENCE_KEEP
        )
        config = PerceptionConfig(
            weights=weights, detector=det_cfg, slot_identity=crops, tracker=tracker,
            occupied_min_confidence=LIVE_OCCUPIED_MIN_CONFIDENCE,
        )  # fmt: skip
        try:
            detector = Detector(config.weights, det_cfg)
        except PerceptionError as exc:
            raise RuntimeError(f"cannot load the detector: {exc}") from None
        shared = None
        if crops is not False:
            try:
                shared = SlotIdentityClassifier(SlotIdentityConfig(weights=crops))
            except SlotIdentityError as exc:
                raise RuntimeError(f"cannot load the slot-identity classifier: {exc}") from None
        analyzer = cls(kb, detector, config, max_batch=settings.max_batch, slot_identity=shared)
        analyzer.warmup()
        return analyzer

    def warmup(self, runs: int = 4, size: tuple[int, int] = (240, 320)) -> None:
        """Run the detector a few times on a blank 4:3 frame before serving.

        The traced detector is optimised by TorchScript over its first runs on a new input shape
        (seconds of CPU); doing that at startup keeps it off the first live frames and queries.
        """
        blank = np.zeros((*size, 3), dtype=np.uint8)
        with self._detector_lock:
            for _ in range(runs):
                self.detector.detect(blank)

    def _pipeline(self, session: str) -> tuple[PerceptionPipeline, KnownPoseProvider]:
        with self._lock:
            if session not in self._pipelines:
                provider = KnownPoseProvider()
                self._providers[session] = provider
                self._pipelines[session] = PerceptionPipeline(
                    self.kb, self.config, provider, self.detector, slot_identity=self._slot_identity
                )
            return self._pipelines[session], self._providers[session]

    def forget(self, session: str) -> None:
        with self._lock:
            self._pipelines.pop(session, None)
            self._providers.pop(session, None)

    def analyze(
        self,
        session: str,
        jpeg: bytes,
        t_ns: int,
        pose: Pose | None = None,
        intrinsics: CameraIntrinsics | None = None,
    ) -> Evidence:
        """Evidence of one session frame; blocks until a batch holding it has run (see module doc).

        Calls for one session must not overlap (its tracker is stateful); the vision processor
        analyses one frame of a session at a time.
        """
        rgb = decode_jpeg(jpeg)  # a bad JPEG fails here, before it can reach a batch
        request = FrameRequest(session, rgb)
        with self._queue_lock:
            self._waiting.append(request)
        while not request.detections.done():
            with self._detector_lock:
                if request.detections.done():
                    break
                with self._queue_lock:
                    n = batch_size_for(len(self._waiting), self.max_batch, self._pow2)
                    batch, self._waiting = self._waiting[:n], self._waiting[n:]
                self._run_batch(batch)
        detections = request.detections.result()
        pipeline, provider = self._pipeline(session)
        provider.set_pose(pose, intrinsics)
        return pipeline.process(rgb, t_ns, detections=detections)

    def _run_batch(self, batch: list[FrameRequest]) -> None:
        """One detector call for every image of the batch; each request gets its own detections."""
        if not batch:
            return
        self.batches[len(batch)] = self.batches.get(len(batch), 0) + 1
        try:
            detections = self.detector.detect_many([req.rgb for req in batch])
        except Exception as exc:
            for req in batch:
                req.detections.set_exception(exc)
            return
        for req, dets in zip(batch, detections, strict=True):
            req.detections.set_result(dets)

    def analyze_once(
        self, jpeg: bytes, t_ns: int, geometry: CameraGeometry | None = None, claims: list[str] | None = None
    ) -> Evidence:
        """Stateless analysis of one image (no tracking), e.g. a robot's acquired view."""
        rgb = decode_jpeg(jpeg)
        pipeline = PerceptionPipeline(
            self.kb, self.config.model_copy(update={"track": False}), None, self.detector
        )
        with self._detector_lock:
            return pipeline.process(rgb, t_ns, geometry=geometry, claims=claims)
