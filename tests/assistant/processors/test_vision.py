"""VisionProcessor on rendered frames with the real detector: evidence, traces, latest-frame-wins."""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from assistant.processors import VisionProcessor
from protocols import CameraPose, Evidence, Pose, Topic
from tests.assistant.processors.harness import Harness


class Collect:
    """An evidence consumer that keeps what it gets and can stop the processor after n frames."""

    def __init__(self, stop_after: int | None = None) -> None:
        self.got: list[Evidence] = []
        self.stop_after = stop_after
        self.processor: VisionProcessor | None = None

    async def process_evidence(self, evidence: Evidence, arrived_mono: float | None = None) -> None:
        self.got.append(evidence)
        if self.processor is not None and self.stop_after is not None and len(self.got) >= self.stop_after:
            self.processor.stop()


def _processor(h: Harness, analyzer, executor, consumer: Collect) -> VisionProcessor:
    p = VisionProcessor("proc-1", analyzer, executor, consumer, h.output, h.output, h.metrics)
    consumer.processor = p
    return p


def test_a_frame_becomes_evidence_and_is_traced_for_foxglove(tmp_path: Path, analyzer, rendered) -> None:
    jpeg, pose = rendered["housing"]

    async def scenario() -> tuple[Harness, Collect]:
        h, consumer = Harness(tmp_path), Collect()
        with ThreadPoolExecutor(1, thread_name_prefix="vision") as ex:
            p = _processor(h, analyzer, ex, consumer)
            p.set_pose(CameraPose(t_ns=7_000, pose=Pose.model_validate(pose)))
            evidence = await p.process_frame(7_000, jpeg)
        assert evidence is not None and consumer.got == [evidence]
        await h.finish()
        return h, consumer

    h, consumer = asyncio.run(scenario())
    evidence = consumer.got[0]
    assert evidence.t_ns == 7_000 and evidence.geometry.source == "known"
    assert {d.label for d in evidence.detections}, "the housing is in view"
    (ev,) = h.records(Topic.PERCEPTION_EVIDENCE)
    (dets,) = h.records(Topic.PERCEPTION_DETECTIONS)
    (ann,) = h.records(Topic.PERCEPTION_ANNOTATIONS)
    assert (
        ev.message == evidence and ev.publish_time_ns == dets.publish_time_ns == ann.publish_time_ns == 7_000
    )
    assert dets.message.detections == evidence.detections
    assert [(b.label, b.x1, b.y2) for b in ann.message.boxes] == [
        (d.label, d.box[0], d.box[3]) for d in evidence.detections
    ]


def test_newer_frames_replace_a_waiting_one(tmp_path: Path, analyzer, rendered) -> None:
    jpeg, _ = rendered["housing"]

    async def scenario() -> tuple[Harness, Collect, VisionProcessor]:
        h, consumer = Harness(tmp_path), Collect(stop_after=1)
        with ThreadPoolExecutor(1) as ex:
            p = _processor(h, analyzer, ex, consumer)
            for t in (1_000, 2_000, 3_000):  # all arrive before the loop analyses any
                p.offer(t, jpeg)
            await asyncio.wait_for(p.run(), timeout=60)
        await h.finish()
        return h, consumer, p

    h, consumer, p = asyncio.run(scenario())
    assert [e.t_ns for e in consumer.got] == [3_000]
    assert p.frames_dropped == 2 and h.metrics.counts["dropped"] == 2 and p.frames_processed == 1


def test_an_undecodable_frame_is_an_error_event(tmp_path: Path, analyzer) -> None:
    async def scenario() -> tuple[Harness, Collect]:
        h, consumer = Harness(tmp_path), Collect()
        with ThreadPoolExecutor(1) as ex:
            p = _processor(h, analyzer, ex, consumer)
            assert await p.process_frame(5, b"\xff\xd8\xff" + b"\x13" * 300) is None
        await h.finish()
        return h, consumer

    h, consumer = asyncio.run(scenario())
    assert consumer.got == []
    (error,) = h.events("error")
    assert error.code == "bad_jpeg" and not error.fatal and h.metrics.errors == ["bad_jpeg"]
    assert h.records(Topic.PERCEPTION_EVIDENCE) == []


class _CountingAnalyzer:
    """Wraps the real analyser and records, per frame, what was already consumed when it began."""

    def __init__(self, inner, consumed: list[int]) -> None:
        self.inner = inner
        self.consumed = consumed
        self.seen_at_start: dict[int, list[int]] = {}

    def analyze(self, session, jpeg, t_ns, pose=None, intrinsics=None):
        self.seen_at_start[t_ns] = list(self.consumed)
        return self.inner.analyze(session, jpeg, t_ns, pose, intrinsics)


def test_the_next_frame_is_analysed_while_the_last_one_is_reasoned_about_in_order(
    tmp_path: Path, analyzer, rendered
) -> None:
    jpeg, _ = rendered["housing"]
    consumed: list[int] = []

    class SlowConsumer:
        """Holds frame 1's reasoning until frame 2 has been analysed."""

        def __init__(self) -> None:
            self.second_analysed = asyncio.Event()

        async def process_evidence(self, evidence: Evidence, arrived_mono: float | None = None) -> None:
            if evidence.t_ns == 1_000:
                proc.offer(2_000, jpeg)  # the glasses send the next frame meanwhile
                await asyncio.wait_for(self.second_analysed.wait(), timeout=30)  # sequential: times out
            consumed.append(evidence.t_ns)
            if evidence.t_ns == 2_000:
                proc.stop()

    counting = _CountingAnalyzer(analyzer, consumed)
    consumer = SlowConsumer()

    async def scenario() -> Harness:
        nonlocal proc
        h = Harness(tmp_path)
        with ThreadPoolExecutor(1) as ex:
            proc = VisionProcessor("proc-2", counting, ex, consumer, h.output, h.output, h.metrics)
            original = counting.analyze

            def analyze(*args, **kwargs):
                out = original(*args, **kwargs)
                if args[2] == 2_000:
                    asyncio.run_coroutine_threadsafe(_set(consumer.second_analysed), loop)
                return out

            counting.analyze = analyze  # type: ignore[method-assign]
            loop = asyncio.get_running_loop()
            proc.offer(1_000, jpeg)
            await asyncio.wait_for(proc.run(), timeout=120)
        await h.finish()
        return h

    async def _set(event: asyncio.Event) -> None:
        event.set()

    proc: VisionProcessor | None = None
    asyncio.run(scenario())
    assert counting.seen_at_start[2_000] == []  # frame 2 began before frame 1's reasoning ended
    assert consumed == [1_000, 2_000]  # and the evidence was still consumed in frame order
