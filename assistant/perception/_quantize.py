"""An 8-bit detector graph: static QDQ quantization of the exported network, calibrated on images.

Why: the live service runs one detector pass per analysed frame for every session on two shared
cores. The int8 graph costs about a third less CPU per frame than the float32 one, and on the
simulated cell's held-out seeds it scores the same Detector Protocol metrics (``inspect-assist
detector score`` with ``--precision``; figures in ``assistant/perception/weights/README.md``).
The service takes it whenever it matches the weights in use (``vision.precision = "auto"``).

Choices:

* Static quantization in the QDQ format with ONNX Runtime's tools: weights int8 per output channel,
  activations uint8 with ranges from calibration images run through the detector's own letterbox
  (:meth:`Detector.network_input`), so the ranges are those the service will see.
* Activation ranges by percentile (99.999%), not MinMax: with MinMax ranges single confidences
  moved by a few hundredths (a placed housing at 0.500 instead of float32's 0.545), enough to change
  verifications that sit at the live operating point (tuned on float32) - a marginal view of the
  verification tests and the demo's robot check failed. Percentile ranges keep the fine steps for
  the common values (0.575 there) and pass both.
* The detection head (the network's last module, :func:`head_nodes`) stays float32. With the
  whole network in int8 the per-class confidences of a look-alike part in a slot shifted enough
  that a small gear on the wrong shaft was verified as inserted in one live session (seed 202,
  ``evaluate live`` rescored on the same frames: worst-session false support 0.023 with the head in
  int8, 0.000 with it in float32 and with the float32 graph). The float head costs about 0.3 ms of
  the 2.5-3 ms a frame int8 saves at 320 px (``bench perception``).
* The graph is a *sidecar* of the checkpoint (``student.pt`` -> ``student.int8.onnx``) and records
  the SHA-256 of the checkpoint it came from in its metadata. A detector asked for int8 refuses a
  sidecar quantized from other weights, or a missing one, with a typed error that names the command
  to make it (``inspect-assist detector quantize``): a stale graph must never run silently behind new
  weights.
* Calibration images are an argument, not something this module finds: the task's own images
  (for the shipped student, the simulated cell's training export, seed 0) belong to the caller.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from assistant.perception._errors import PerceptionError

__all__ = [
    "graph_weights_sha256",
    "int8_graph_path",
    "int8_graph_problem",
    "quantize_detector",
    "weights_sha256",
]

WEIGHTS_SHA_KEY = "inspect.weights_sha256"
CALIBRATION_KEY = "inspect.calibration_images"
FLOAT_HEAD_KEY = "inspect.float_head"
MIN_CALIBRATION = 4


class QuantizableDetector(Protocol):
    """What quantization needs of a :class:`~assistant.perception.Detector` (no import cycle)."""

    config: Any
    weights: Path

    def network_input(self, rgb: np.ndarray) -> np.ndarray: ...

    def onnx_graph(self) -> bytes: ...


def int8_graph_path(weights: Path) -> Path:
    """The int8 sidecar of a checkpoint: ``student.pt`` -> ``student.int8.onnx``, same folder."""
    return Path(weights).with_suffix(".int8.onnx")


def weights_sha256(weights: Path) -> str:
    h = hashlib.sha256()
    with Path(weights).open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def graph_weights_sha256(graph: Path) -> str | None:
    """The checkpoint SHA-256 recorded in a quantized graph, or None when it records none."""
    import onnx

    try:
        model = onnx.load(str(graph), load_external_data=False)
    except Exception as exc:
        raise PerceptionError("weights_invalid", f"cannot read the int8 graph {graph}: {exc}") from None
    return next((p.value for p in model.metadata_props if p.key == WEIGHTS_SHA_KEY), None)


def int8_graph_problem(weights: Path) -> PerceptionError | None:
    """Why the int8 sidecar of ``weights`` cannot run them (a typed error to raise or report), or
    None when it exists and was quantized from these very weights."""
    weights = Path(weights)
    graph = int8_graph_path(weights)
    hint = f"make it with: inspect-assist detector quantize --weights {weights}"
    if not graph.is_file():
        return PerceptionError("int8_graph_missing", f"no int8 graph {graph.name} next to {weights}; {hint}")
    try:
        recorded = graph_weights_sha256(graph)
    except PerceptionError as exc:
        return exc
    if recorded != weights_sha256(weights):
        return PerceptionError(
            "int8_graph_stale", f"{graph} was not quantized from {weights.name} (SHA-256 differs); {hint}"
        )
    return None


def head_nodes(model: Any) -> list[str]:
    """Names of the nodes of the network's last top-level module (the detection head).

    The exported graph names nodes after the module path (``/m/model.23/cv3.0/...``); the head is the
    module with the highest index.
    """
    indexed: dict[int, list[str]] = {}
    for node in model.graph.node:
        parts = node.name.split("/")
        for part in parts:
            if part.startswith("model.") and part[6:].isdigit():
                indexed.setdefault(int(part[6:]), []).append(node.name)
                break
    return indexed[max(indexed)] if indexed else []


def quantize_detector(
    detector: QuantizableDetector, calibration: Sequence[np.ndarray], out: Path, float_head: bool = True
) -> Path:
    """Write the int8 graph of ``detector``'s checkpoint to ``out``, calibrated on RGB images.

    ``detector`` must run on ONNX Runtime in float32 (its exported graph is what is quantized).
    ``float_head`` keeps the detection head in float32 (module docstring).
    """
    import onnx
    from onnxruntime.quantization import (
        CalibrationDataReader,
        CalibrationMethod,
        QuantFormat,
        QuantType,
        quantize_static,
    )
    from onnxruntime.quantization.shape_inference import quant_pre_process

    if detector.config.backend != "onnxruntime" or detector.config.precision != "float32":
        raise ValueError("quantize a float32 ONNX Runtime detector (DetectorConfig defaults)")
    if len(calibration) < MIN_CALIBRATION:
        raise PerceptionError(
            "calibration_too_small",
            f"{len(calibration)} calibration images; at least {MIN_CALIBRATION} needed",
        )
    inputs = [detector.network_input(im) for im in calibration]

    class _Images(CalibrationDataReader):
        def __init__(self) -> None:
            self._it = iter(inputs)

        def get_next(self) -> dict[str, np.ndarray] | None:
            x = next(self._it, None)
            return None if x is None else {"images": x}

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        source = Path(tmp) / "float32.onnx"
        source.write_bytes(detector.onnx_graph())
        prepared = Path(tmp) / "prepared.onnx"
        quant_pre_process(str(source), str(prepared), skip_symbolic_shape=True)
        quantized = Path(tmp) / "int8.onnx"
        exclude = head_nodes(onnx.load(str(prepared))) if float_head else []
        quantize_static(
            str(prepared),
            str(quantized),
            _Images(),
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=CalibrationMethod.Percentile,
            nodes_to_exclude=exclude,
        )
        model = onnx.load(str(quantized))
    for key, value in (
        (WEIGHTS_SHA_KEY, weights_sha256(detector.weights)),
        (CALIBRATION_KEY, str(len(inputs))),
        (FLOAT_HEAD_KEY, str(bool(exclude)).lower()),
    ):
        prop = model.metadata_props.add()
        prop.key, prop.value = key, value
    tmp_out = out.with_suffix(f".{os.getpid()}.tmp")
    onnx.save(model, str(tmp_out))
    tmp_out.replace(out)
    return out
