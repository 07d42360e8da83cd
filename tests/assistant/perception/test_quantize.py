"""The int8 detector graph: shipped for the shipped weights, agreeing with float32 on rendered
frames, refused when missing or stale, and made again by ``quantize_detector``."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import onnx
import pytest

from assistant.config import VisionSettings
from assistant.perception import (
    DEFAULT_WEIGHTS,
    Detector,
    DetectorConfig,
    PerceptionError,
    box_iou,
    int8_graph_path,
    int8_graph_problem,
    quantize_detector,
)
from assistant.perception._quantize import (
    FLOAT_HEAD_KEY,
    WEIGHTS_SHA_KEY,
    graph_weights_sha256,
    head_nodes,
    weights_sha256,
)
from assistant.vision import resolve_precision
from tests.assistant.perception.rendered import render

SCENES = [
    ({"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted"}, 45.0, 60.0),
    ({"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted"}, -30.0, 40.0),
    ({"housing_t6": "placed", "small_gear_t8": "inserted", "large_gear_t7": "inserted"}, 10.0, 50.0),
    ({"housing_t5": "placed", "cover_t5": "seated"}, 0.0, 45.0),
    ({"housing_t6": "placed"}, 120.0, 35.0),
    ({"housing_t5": "placed", "large_gear_t7": "inserted", "small_gear_t2": "inserted"}, 80.0, 55.0),
    ({"housing_t6": "placed", "small_gear_t8": "inserted", "cover_t6": "seated"}, -70.0, 45.0),
    ({"housing_t5": "placed", "large_gear_t3": "inserted"}, 170.0, 65.0),
    ({"housing_t6": "placed", "large_gear_t7": "inserted", "small_gear_t8": "inserted"}, -120.0, 30.0),
    ({"housing_t5": "placed", "small_gear_t2": "inserted"}, 30.0, 70.0),
]


@pytest.fixture(scope="module")
def frames() -> list[np.ndarray]:
    return [render(parts, yaw, el).rgb for parts, yaw, el in SCENES]


def _agreement(reference: Detector, other: Detector, frames: list[np.ndarray], conf: float = 0.3) -> float:
    """Share of the reference's confident detections that ``other`` finds with the same class."""
    hits = total = 0
    for ref, got in zip(reference.detect_raw(frames), other.detect_raw(frames), strict=True):
        for box, c, score in zip(ref.boxes, ref.cls, ref.conf, strict=True):
            if score < conf:
                continue
            total += 1
            same = got.cls == c
            if same.any() and box_iou(box[None], got.boxes[same]).max() >= 0.7:
                hits += 1
    assert total >= 10, total  # enough detections to mean something
    return hits / total


def test_the_shipped_int8_graph_was_quantized_from_the_shipped_weights() -> None:
    graph = int8_graph_path(DEFAULT_WEIGHTS)
    assert graph == DEFAULT_WEIGHTS.with_name("student.int8.onnx") and graph.is_file()
    assert graph_weights_sha256(graph) == weights_sha256(DEFAULT_WEIGHTS)  # re-quantize after retraining
    assert int8_graph_problem(DEFAULT_WEIGHTS) is None
    assert graph.stat().st_size < DEFAULT_WEIGHTS.stat().st_size


def test_the_shipped_graph_keeps_the_detection_head_in_float32() -> None:
    model = onnx.load(str(int8_graph_path(DEFAULT_WEIGHTS)))
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta[FLOAT_HEAD_KEY] == "true"
    dequantized = {n.output[0] for n in model.graph.node if n.op_type == "DequantizeLinear"}
    convs = [n for n in model.graph.node if n.op_type == "Conv"]
    head = set(head_nodes(model))
    assert head and all("/model.23/" in name for name in head)  # the last module only
    for conv in convs:  # a quantized conv reads a dequantized weight; a float one its initializer
        assert (conv.input[1] in dequantized) == (conv.name not in head), conv.name


def test_int8_detections_agree_with_float32(frames: list[np.ndarray]) -> None:
    float32 = Detector(config=DetectorConfig(threads=1))
    int8 = Detector(config=DetectorConfig(precision="int8", threads=1))
    assert int8._onnx is not None and int8._onnx.cache_path == int8_graph_path(DEFAULT_WEIGHTS)
    assert _agreement(float32, int8, frames) >= 0.85
    dets = int8.detect(frames[0])
    assert dets and all(sum(d.class_probs.values()) == pytest.approx(1.0, abs=1e-6) for d in dets)


def test_a_missing_or_stale_int8_graph_is_a_typed_error(tmp_path: Path) -> None:
    weights = tmp_path / "mine.pt"
    shutil.copy(DEFAULT_WEIGHTS, weights)
    with pytest.raises(PerceptionError) as missing:
        Detector(weights, DetectorConfig(precision="int8"))
    assert missing.value.code == "int8_graph_missing" and "detector quantize" in str(missing.value)

    shutil.copy(int8_graph_path(DEFAULT_WEIGHTS), int8_graph_path(weights))  # same bytes: accepted
    assert Detector(weights, DetectorConfig(precision="int8"))._onnx is not None

    model = onnx.load(str(int8_graph_path(weights)))
    for prop in model.metadata_props:
        if prop.key == WEIGHTS_SHA_KEY:
            prop.value = "0" * 64  # quantized from other weights
    onnx.save(model, str(int8_graph_path(weights)))
    with pytest.raises(PerceptionError) as stale:
        Detector(weights, DetectorConfig(precision="int8"))
    assert stale.value.code == "int8_graph_stale"

    int8_graph_path(weights).write_bytes(b"not onnx")
    with pytest.raises(PerceptionError) as broken:
        Detector(weights, DetectorConfig(precision="int8"))
    assert broken.value.code == "weights_invalid"


def test_int8_runs_on_onnxruntime_only() -> None:
    with pytest.raises(ValueError, match="onnxruntime"):
        DetectorConfig(precision="int8", backend="torch")


def test_the_service_picks_int8_when_it_can_and_says_why_not(tmp_path: Path) -> None:
    assert VisionSettings().precision == "auto"
    assert resolve_precision(None, "onnxruntime")[0] == "int8"
    precision, why = resolve_precision(None, "torch")
    assert precision == "float32" and "torch" in why
    custom = tmp_path / "custom.pt"
    shutil.copy(DEFAULT_WEIGHTS, custom)
    precision, why = resolve_precision(custom, "onnxruntime")
    assert precision == "float32" and "no int8 graph" in why


@pytest.mark.slow
def test_quantizing_writes_a_graph_that_records_its_weights_and_detects(
    tmp_path: Path, frames: list[np.ndarray]
) -> None:
    weights = tmp_path / "mine.pt"
    shutil.copy(DEFAULT_WEIGHTS, weights)
    with pytest.raises(PerceptionError) as few:
        quantize_detector(Detector(weights), frames[:2], int8_graph_path(weights))
    assert few.value.code == "calibration_too_small"
    with pytest.raises(ValueError, match="float32"):
        quantize_detector(
            Detector(weights, DetectorConfig(backend="torch")), frames, int8_graph_path(weights)
        )

    out = quantize_detector(Detector(weights), frames, int8_graph_path(weights))
    assert out == int8_graph_path(weights) and graph_weights_sha256(out) == weights_sha256(weights)
    assert not list(tmp_path.glob("*.tmp"))  # written atomically
    int8 = Detector(weights, DetectorConfig(precision="int8", threads=1))
    assert _agreement(Detector(weights, DetectorConfig(threads=1)), int8, frames) >= 0.8
