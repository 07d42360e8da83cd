"""The shipped student on rendered frames: parts are found, distributions are complete, and an
identity swap moves identity logits but not presence."""

from __future__ import annotations

import numpy as np
import pytest

from assistant.perception import DEFAULT_WEIGHTS, Detector, PerceptionError, box_iou
from tests.assistant.perception.rendered import render

GEARS_IN = {"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted"}


@pytest.fixture(scope="module")
def det() -> Detector:
    return Detector()


def _found(det: Detector, res, label: str) -> bool:
    truth = res.boxes[label]
    family = {label, *FAMILY[label]}
    for d in det.detect(res.rgb):
        if d.label in family and box_iou(np.array([d.box]), np.array([truth]))[0, 0] >= 0.5:
            return True
    return False


FAMILY = {
    "housing_t5": ["housing_t6"],
    "large_gear_t3": ["large_gear_t7"],
    "small_gear_t2": ["small_gear_t8"],
    "cover_t5": ["cover_t6"],
}


def test_shipped_weights_are_small() -> None:
    assert DEFAULT_WEIGHTS.is_file() and DEFAULT_WEIGHTS.stat().st_size < 10 * 1024 * 1024


def test_trained_parts_are_found(det: Detector) -> None:
    views = [(-45.0, 30.0), (0.0, 45.0), (45.0, 60.0)]
    found = {"housing_t5": 0, "large_gear_t3": 0}
    for yaw, el in views:
        res = render(GEARS_IN, yaw, el)
        for label in found:
            found[label] += _found(det, res, label)
    assert found["housing_t5"] == len(views)
    assert found["large_gear_t3"] >= 2
    covered = render({"housing_t5": "placed", "cover_t5": "seated"}, 0.0, 45.0)
    assert _found(det, covered, "cover_t5")


def test_detections_carry_full_distributions(det: Detector) -> None:
    dets = det.detect(render(GEARS_IN).rgb)
    assert dets
    for d in dets:
        probs = np.array(list(d.class_probs.values()))
        assert len(probs) == det.nc and probs.sum() == pytest.approx(1.0, abs=1e-6)
        top = np.sort(probs)
        assert d.identity_margin == pytest.approx(top[-1] - top[-2], abs=1e-6)
        assert d.class_probs[d.label] == pytest.approx(top[-1], abs=1e-6)
        assert d.confidence >= 0.10


def test_swap_changes_identity_logits_not_presence(det: Detector) -> None:
    ids = {v: k for k, v in det.names.items()}
    shifts, energies = [], []
    for yaw, el in [(0.0, 45.0), (45.0, 60.0), (-45.0, 60.0)]:
        a = render({"housing_t5": "placed", "large_gear_t3": "inserted"}, yaw, el)
        b = render({"housing_t5": "placed", "large_gear_t7": "inserted"}, yaw, el)
        ba, bb = a.boxes["large_gear_t3"], b.boxes["large_gear_t7"]
        slot = (min(ba[0], bb[0]), min(ba[1], bb[1]), max(ba[2], bb[2]), max(ba[3], bb[3]))
        ua, ub = det.slot_logits(a.rgb, slot), det.slot_logits(b.rgb, slot)
        t3, t7 = ids["large_gear_t3"], ids["large_gear_t7"]
        shifts.append((ua[t3] - ua[t7]) - (ub[t3] - ub[t7]))
        energies.append(abs(np.logaddexp.reduce(ua) - np.logaddexp.reduce(ub)))
    assert np.mean(shifts) > 0  # the identity logits move towards the part that is really there
    assert np.mean(energies) < np.mean(np.abs(shifts))  # presence moves less than identity


def test_bad_inputs_are_typed_errors(det: Detector, tmp_path) -> None:
    with pytest.raises(PerceptionError):
        det.detect(np.zeros((240, 320), np.uint8))
    with pytest.raises(PerceptionError):
        det.detect(np.zeros((240, 320, 3), np.float32))
    with pytest.raises(PerceptionError):
        Detector(tmp_path / "missing.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(PerceptionError):
        Detector(bad)


def test_traced_and_eager_inference_agree() -> None:
    from assistant.perception import DetectorConfig

    rgb = render(GEARS_IN, 45.0, 60.0).rgb
    eager = Detector(config=DetectorConfig(backend="torch", jit=False)).detect_raw([rgb])[0]
    traced_det = Detector(config=DetectorConfig(backend="torch", jit=True, jit_after=0))
    traced = traced_det.detect_raw([rgb])[0]
    assert traced_det._traced  # the trace was really used
    assert len(eager) == len(traced)
    assert np.allclose(eager.logits, traced.logits, atol=1e-3)
    assert np.allclose(eager.boxes, traced.boxes, atol=1e-2)


def test_onnxruntime_and_eager_inference_agree_and_the_export_is_cached(tmp_path, monkeypatch) -> None:
    from assistant.perception import DetectorConfig

    monkeypatch.setenv("INSPECT_CACHE_DIR", str(tmp_path))
    rgbs = [render(GEARS_IN, 45.0, 60.0).rgb, render(GEARS_IN, 135.0, 50.0).rgb]
    eager = Detector(config=DetectorConfig(backend="torch", jit=False)).detect_raw(rgbs)
    first = Detector(config=DetectorConfig(backend="onnxruntime"))
    assert first._onnx is not None and not first._onnx.cached
    assert first._onnx.cache_path.is_file() and first._onnx.cache_path.parent == tmp_path / "detector"
    again = Detector(config=DetectorConfig(backend="onnxruntime"))
    assert again._onnx is not None and again._onnx.cached  # no second export
    for det in (first, again):
        for e, o in zip(eager, det.detect_raw(rgbs), strict=True):
            assert len(e) == len(o) > 0
            assert np.allclose(e.logits, o.logits, atol=1e-3)
            assert np.allclose(e.boxes, o.boxes, atol=1e-2)
            assert (e.cls == o.cls).all()


def test_a_corrupt_or_unwritable_export_cache_is_not_an_error(tmp_path, monkeypatch) -> None:
    from assistant.perception import DetectorConfig

    monkeypatch.setenv("INSPECT_CACHE_DIR", str(tmp_path))
    rgb = render(GEARS_IN, 45.0, 60.0).rgb
    good = Detector(config=DetectorConfig(backend="onnxruntime"))
    expected = good.detect_raw([rgb])[0]
    good._onnx.cache_path.write_bytes(b"truncated")  # a half-written or foreign file
    redone = Detector(config=DetectorConfig(backend="onnxruntime"))
    assert not redone._onnx.cached and redone._onnx.cache_path.stat().st_size > 1000  # exported and rewritten
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("INSPECT_CACHE_DIR", str(blocked))  # the cache folder cannot be created
    from_memory = Detector(config=DetectorConfig(backend="onnxruntime"))
    for det in (redone, from_memory):
        got = det.detect_raw([rgb])[0]
        assert np.allclose(got.logits, expected.logits, atol=1e-5)
