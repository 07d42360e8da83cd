"""FrameAnalyzer batching: frames of several sessions in one detector call, each session's own result."""

from __future__ import annotations

import threading
import time

import cv2
import numpy as np
import pytest

from assistant.config import VisionSettings
from assistant.vision import FrameAnalyzer, batch_size_for, decode_jpeg
from clients.sim import AssemblyState, CameraSpec, Renderer, load_world
from kb import load_kb, shipped_task
from protocols import Evidence, Pose, ProtocolError


def _jpeg(rgb) -> bytes:
    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    return buf.tobytes()


@pytest.fixture(scope="module")
def frames() -> list[tuple[bytes, dict]]:
    renderer = Renderer(load_world(), width=320, height=240)
    state = AssemblyState(parts={"housing_t5": "placed", "small_gear_t2": "inserted"})
    out = []
    for yaw in (-40, -10, 20, 45):
        res = renderer.render(state, CameraSpec.orbit(yaw_deg=yaw, elevation_deg=45, distance_m=0.4))
        out.append((_jpeg(res.rgb), res.pose.model_dump()))
    return out


@pytest.fixture(scope="module")
def analyzer() -> FrameAnalyzer:
    return FrameAnalyzer.build(load_kb(shipped_task("gearbox")), VisionSettings(max_batch=4))


def _wait_for(predicate, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "condition not reached before the deadline"
        time.sleep(0.005)


def _analyze_together(
    analyzer: FrameAnalyzer, requests: list[tuple[str, bytes, dict]], queued: int | None = None
) -> list[object]:
    """Queue every request while the detector is held, then let them run: one batch.

    ``queued``: how many requests reach the queue (a frame that does not decode fails before it).
    """
    results: list[object] = [None] * len(requests)

    def call(i: int, session: str, jpeg: bytes, pose: dict) -> None:
        try:
            results[i] = analyzer.analyze(session, jpeg, 1_000 + i, Pose.model_validate(pose))
        except Exception as exc:
            results[i] = exc

    threads = [threading.Thread(target=call, args=(i, *r)) for i, r in enumerate(requests)]
    with analyzer.detector_lock:
        for t in threads:
            t.start()
        _wait_for(lambda: analyzer.waiting == (len(requests) if queued is None else queued))
    for t in threads:
        t.join(timeout=60)
        assert not t.is_alive()
    return results


def test_batch_sizes_are_powers_of_two_within_the_limit() -> None:
    assert [batch_size_for(n, 8) for n in (0, 1, 2, 3, 4, 5, 7, 8, 9, 20)] == [1, 1, 2, 2, 4, 4, 4, 8, 8, 8]
    assert batch_size_for(8, 6) == 4 and batch_size_for(3, 1) == 1
    assert [batch_size_for(n, 8, powers_of_two=False) for n in (0, 1, 3, 5, 7, 8, 20)] == [
        1,
        1,
        3,
        5,
        7,
        8,
        8,
    ]


def test_waiting_frames_of_four_sessions_run_in_one_detector_call(analyzer: FrameAnalyzer, frames) -> None:
    before = dict(analyzer.batches)
    requests = [(f"s{i}", jpeg, pose) for i, (jpeg, pose) in enumerate(frames)]
    results = _analyze_together(analyzer, requests)
    assert analyzer.batches.get(4, 0) == before.get(4, 0) + 1
    for (_session, jpeg, _pose), ev in zip(requests, results, strict=True):
        assert isinstance(ev, Evidence) and ev.geometry.source == "known"
        rgb = decode_jpeg(jpeg)
        assert analyzer.slot_identity is not None  # the service's default: crops re-read look-alikes
        alone = analyzer.slot_identity.refine(rgb, analyzer.detector.detect(rgb), analyzer.detector.names)
        assert [d.label for d in ev.detections] == [d.label for d in alone]
        for a, b in zip(ev.detections, alone, strict=True):
            assert a.box == pytest.approx(b.box, abs=1e-2)
    for s in ("s0", "s1", "s2", "s3"):
        analyzer.forget(s)


def test_onnxruntime_takes_every_waiting_frame_not_only_a_power_of_two(
    analyzer: FrameAnalyzer, frames
) -> None:
    assert analyzer.detector.config.backend == "onnxruntime"
    before = dict(analyzer.batches)
    requests = [(f"t{i}", jpeg, pose) for i, (jpeg, pose) in enumerate(frames[:3])]
    results = _analyze_together(analyzer, requests)
    assert analyzer.batches.get(3, 0) == before.get(3, 0) + 1  # one call of three, not two and one
    assert all(isinstance(ev, Evidence) for ev in results)
    for s, _, _ in requests:
        analyzer.forget(s)


def test_a_bad_frame_fails_only_its_own_request(analyzer: FrameAnalyzer, frames) -> None:
    jpeg, pose = frames[0]
    tiny = _jpeg(np.zeros((4, 6, 3), np.uint8))  # decodes, but too small for the detector
    before = dict(analyzer.batches)
    requests = [("good", jpeg, pose), ("bad", b"not a jpeg", pose), ("tiny", tiny, pose)]
    results = _analyze_together(analyzer, requests, queued=1)
    assert isinstance(results[0], Evidence) and results[0].detections
    assert isinstance(results[1], ProtocolError) and results[1].code == "bad_jpeg"
    assert isinstance(results[2], ProtocolError) and results[2].code == "bad_jpeg"
    assert "4 px" in results[2].message or "6x4" in results[2].message
    assert analyzer.batches.get(1, 0) == before.get(1, 0) + 1  # the good frame ran alone
    for s in ("good", "bad", "tiny"):
        analyzer.forget(s)


def test_each_session_keeps_its_own_tracker(analyzer: FrameAnalyzer, frames) -> None:
    jpeg, pose = frames[1]
    first = _analyze_together(analyzer, [("a", jpeg, pose), ("b", jpeg, pose)])
    second = _analyze_together(analyzer, [("a", jpeg, pose)])
    assert [e.frame_index for e in first] == [0, 0]  # type: ignore[union-attr]
    assert second[0].frame_index == 1  # type: ignore[union-attr]
    analyzer.forget("a")
    analyzer.forget("b")


def test_the_slot_identity_classifier_is_shared_by_sessions_and_a_bad_file_fails_at_start(tmp_path) -> None:
    kb = load_kb(shipped_task("gearbox"))
    on = FrameAnalyzer.build(kb, VisionSettings(slot_identity=True))
    assert on.slot_identity is not None and on.slot_identity.shipped
    first, _ = on._pipeline("a")
    second, _ = on._pipeline("b")
    assert first.slot_identity is second.slot_identity is on.slot_identity
    bad = tmp_path / "bad.pt"
    bad.write_text("not weights")
    with pytest.raises(RuntimeError, match="cannot load the slot-identity classifier") as err:
        FrameAnalyzer.build(kb, VisionSettings(slot_identity=True, slot_identity_weights=str(bad)))
    assert "\n" not in str(err.value)


def test_the_crops_bring_their_own_operating_point() -> None:
    from assistant.config import ServiceConfig
    from assistant.reasoning import ReasoningConfig
    from assistant.services import _reasoning_config

    kb = load_kb(shipped_task("gearbox"))
    on = FrameAnalyzer.build(kb, VisionSettings(slot_identity=True))
    off = FrameAnalyzer.build(kb, VisionSettings(slot_identity=False))
    assert on.config.tracker.identity_keep == 0.8 and off.config.tracker.identity_keep == 0.0
    assert VisionSettings().slot_identity  # the service's default
    crops = _reasoning_config(ServiceConfig())
    assert crops == ReasoningConfig.live_with_slot_identity() and crops.hysteresis.support_frames == 6
    assert crops.verifier == ReasoningConfig.live().verifier  # only the hysteresis differs
    plain = ServiceConfig(vision=VisionSettings(slot_identity=False))
    assert _reasoning_config(plain).hysteresis.support_frames == 3
    no_vision = ServiceConfig(vision=VisionSettings(enabled=False, slot_identity=True))
    assert _reasoning_config(no_vision) == ReasoningConfig.live()
    robot = ServiceConfig(reasoning_preset="robot_evaluation", vision=VisionSettings(slot_identity=True))
    assert _reasoning_config(robot) == ReasoningConfig.robot_evaluation()
