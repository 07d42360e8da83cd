"""Frames to evidence: latest-frame-wins analysis on the vision executor.

Why latest-frame-wins: perception (~20-30 ms a frame) may fall behind the camera. While one frame is
analysed, a newer frame replaces the waiting one and the replaced frame is counted as dropped, so
the operator always gets the verdict of the newest view, never a growing backlog. The next frame's
analysis overlaps the previous frame's reasoning (see :meth:`VisionProcessor.run`). The detector runs
on the service's vision executor (one thread: the detector is not re-entrant and keeps tracing
state), off the event loop; the evidence comes back to the loop and goes to the evidence consumer.

Each analysed frame is traced on ``/perception/evidence`` (the evidence z_t), ``/perception/detections``
(detector output and tracks) and ``/perception/annotations`` (the boxes for Foxglove's image panel),
all with the frame's capture time as publish time.
"""

from __future__ import annotations

import asyncio
import logging
import time
from concurrent.futures import Executor
from typing import Protocol

from assistant.processors.ports import EventSink, FrameAnalysis, SessionMetrics, TraceSink
from protocols import (
    BoxAnnotation,
    CameraIntrinsics,
    CameraPose,
    DetectionSet,
    Evidence,
    ImageAnnotations,
    Pose,
    ProtocolError,
    Topic,
)

__all__ = ["EvidenceConsumer", "VisionProcessor", "annotations_of"]

log = logging.getLogger(__name__)


class EvidenceConsumer(Protocol):
    async def process_evidence(self, evidence: Evidence, arrived_mono: float | None = None) -> object: ...


def annotations_of(evidence: Evidence) -> ImageAnnotations:
    """The frame's detections as boxes over the image (Foxglove's image panel)."""
    return ImageAnnotations(
        t_ns=evidence.t_ns,
        boxes=[
            BoxAnnotation(
                x1=d.box[0], y1=d.box[1], x2=d.box[2], y2=d.box[3], label=d.label, score=d.confidence
            )
            for d in evidence.detections
        ],
    )


class VisionProcessor:
    def __init__(
        self,
        session_id: str,
        analyzer: FrameAnalysis,
        executor: Executor,
        consumer: EvidenceConsumer,
        events: EventSink,
        trace: TraceSink,
        metrics: SessionMetrics,
    ) -> None:
        self.session_id = session_id
        self.analyzer = analyzer
        self.executor = executor
        self.consumer = consumer
        self.events = events
        self.trace = trace
        self.metrics = metrics
        self.pose: Pose | None = None
        self.intrinsics: CameraIntrinsics | None = None
        self.frames_dropped = 0
        self.frames_processed = 0
        self._slot: tuple[int, bytes, float] | None = None
        self._ready = asyncio.Event()
        self._closed = False

    def set_pose(self, event: CameraPose) -> None:
        """The camera pose of the newest frame (the glasses send it just before the frame)."""
        self.pose = event.pose

    def offer(self, t_ns: int, jpeg: bytes) -> None:
        """A frame arrived: it replaces any frame still waiting (which counts as dropped)."""
        if self._slot is not None:
            self.frames_dropped += 1
            self.metrics.frame_dropped()
        self._slot = (t_ns, jpeg, time.monotonic())
        self._ready.set()

    async def run(self) -> None:
        """Analyse waiting frames until :meth:`stop` (one at a time, newest first).

        Analysis and reasoning overlap: while frame n's evidence is traced and verified on the event
        loop, frame n+1 is already in the detector. Evidence is still consumed strictly in frame
        order (n's consumer finishes before n+1's starts), so the claim tracker sees the same sequence
        as without the overlap.
        """
        consuming: asyncio.Task[None] | None = None
        try:
            while not self._closed:
                await self._ready.wait()
                self._ready.clear()
                slot, self._slot = self._slot, None
                if slot is None:
                    continue
                evidence = await self._analyse(*slot[:2])
                if consuming is not None:
                    await consuming
                    consuming = None
                if evidence is not None:
                    consuming = asyncio.create_task(self._consume(evidence, slot[2]))
            if consuming is not None:
                await consuming
        finally:
            if consuming is not None and not consuming.done():
                await asyncio.wait([consuming])  # cancelled mid-frame: let that frame's reasoning end

    def stop(self) -> None:
        self._closed = True
        self._ready.set()

    async def process_frame(
        self, t_ns: int, jpeg: bytes, arrived_mono: float | None = None
    ) -> Evidence | None:
        """Analyse one frame and hand its evidence on; errors go to the client, never end the session."""
        evidence = await self._analyse(t_ns, jpeg)
        if evidence is not None:
            await self._consume(evidence, arrived_mono)
        return evidence

    async def _analyse(self, t_ns: int, jpeg: bytes) -> Evidence | None:
        """The frame's evidence from the shared analyser (off the loop), or None after an error event."""
        loop = asyncio.get_running_loop()
        try:
            evidence = await loop.run_in_executor(
                self.executor, self.analyzer.analyze, self.session_id, jpeg, t_ns, self.pose, self.intrinsics
            )
        except ProtocolError as exc:
            await self.events.error(exc.code, exc.message)
            return None
        except Exception as exc:  # a perception bug must not end the session
            log.exception("perception failed on a frame")
            await self.events.error("perception_failed", f"{type(exc).__name__}: {exc}")
            return None
        self.frames_processed += 1
        return evidence

    async def _consume(self, evidence: Evidence, arrived_mono: float | None) -> None:
        """Trace the evidence and hand it to reasoning; a reasoning error is reported, not raised."""
        self.trace.record(Topic.PERCEPTION_EVIDENCE, evidence, evidence.t_ns)
        self.trace.record(
            Topic.PERCEPTION_DETECTIONS,
            DetectionSet(
                t_ns=evidence.t_ns,
                frame_index=evidence.frame_index,
                image_size=evidence.image_size,
                detections=evidence.detections,
                tracks=evidence.tracks,
                latency_ms=evidence.latency_ms,
            ),
            evidence.t_ns,
        )
        self.trace.record(Topic.PERCEPTION_ANNOTATIONS, annotations_of(evidence), evidence.t_ns)
        try:
            await self.consumer.process_evidence(evidence, arrived_mono)
        except Exception as exc:  # a reasoning bug on one frame must not stop the vision path
            log.exception("reasoning failed on a frame")
            await self.events.error("reasoning_failed", f"{type(exc).__name__}: {exc}")
