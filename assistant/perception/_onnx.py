"""ONNX Runtime execution of the fused detector network.

Why: on the 2-core CPUs this service targets, ONNX Runtime (already installed for faster-whisper's
voice-activity model) runs the YOLO26n student faster than torch at the same input, with outputs
equal to float precision. ``inspect-assist bench perception`` (320 px, detector alone, p50): ONNX
Runtime 12.8 ms with two threads and 17.1 ms with one; torch (frozen trace) 43.7 ms with two threads
and 21.1 ms with one - torch's two-thread pool under ``OMP_WAIT_POLICY=PASSIVE`` costs more than it
parallelises. The service runs it with one thread (``VisionSettings.threads``).

Choices:

* The network is exported from the checkpoint the :class:`~assistant.perception.Detector` loaded
  (fused, one-to-many branch), with the TorchScript-based exporter of ``torch.onnx`` (opset 17) and
  dynamic batch, height and width, so every weights file and letterbox shape works, not only the
  shipped student.
* The export (~2 s) is cached on disk under a key made of the checkpoint's SHA-256, the torch
  version and this module's export format; a restart loads the cached graph in milliseconds. The
  cache folder is ``$INSPECT_CACHE_DIR/detector`` (default ``~/.cache/inspect-assist/detector``).
  A cache that cannot be written or holds a file ONNX Runtime rejects is not an error: the graph is
  exported again and used from memory.
* Worker threads do not spin-wait between runs (``allow_spinning`` off by default): the detector
  shares the cores with speech recognition, and a spinning pool takes CPU that Whisper needs.
"""

from __future__ import annotations

import hashlib
import io
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from assistant.perception._quantize import weights_sha256

__all__ = ["OnnxNetwork", "detector_cache_dir", "export_graph", "scores_network"]

_FORMAT = "yolo-one2many-scores-v1"  # what the exported graph returns; part of the cache key
_OPSET = 17


def detector_cache_dir() -> Path:
    """Where exported detector graphs are kept (``$INSPECT_CACHE_DIR/detector``)."""
    root = os.environ.get("INSPECT_CACHE_DIR")
    base = Path(root) if root else Path.home() / ".cache" / "inspect-assist"
    return base / "detector"


def _cache_key(weights: Path, torch_version: str) -> str:
    key = f"{weights_sha256(weights)}|{torch_version}|{_FORMAT}|{_OPSET}"
    return hashlib.sha256(key.encode()).hexdigest()[:32]


def scores_network(model: Any) -> Any:
    """``model`` as a module returning (decoded boxes+scores, one-to-many class logits): the two
    outputs the detector reads, in the form both the ONNX export and the torch trace take."""
    import torch

    class _Scores(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.m = model

        def forward(self, inp):
            y, raw = self.m(inp)
            return y, raw.get("one2many", raw)["scores"]

    return _Scores().eval()


def export_graph(model: Any, sample_hw: tuple[int, int]) -> bytes:
    """ONNX bytes of :func:`scores_network` of ``model``."""
    import torch

    buf = io.BytesIO()
    x = torch.zeros(1, 3, *sample_hw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            scores_network(model),
            (x,),
            buf,
            input_names=["images"],
            output_names=["decoded", "scores"],
            dynamic_axes={"images": {0: "batch", 2: "height", 3: "width"}},
            opset_version=_OPSET,
            dynamo=False,
        )
    return buf.getvalue()


class OnnxNetwork:
    """The detector network as an ONNX Runtime session: ``(B,3,H,W) float32 -> (decoded, scores)``."""

    def __init__(
        self,
        model: Any,
        weights: Path,
        sample_hw: tuple[int, int],
        threads: int | None = None,
        spin: bool = False,
        graph: Path | None = None,
    ) -> None:
        """``graph``: run this ONNX file (e.g. the int8 sidecar) instead of exporting ``model``."""
        import onnxruntime as ort
        import torch

        options = ort.SessionOptions()
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        options.intra_op_num_threads = int(threads or 0)  # 0: ONNX Runtime's default (physical cores)
        options.inter_op_num_threads = 1
        options.add_session_config_entry("session.intra_op.allow_spinning", "1" if spin else "0")
        options.log_severity_level = 3  # errors only: no per-node warnings on the service log

        self.cached = False  # True when the graph came from the disk cache
        self.session = None
        if graph is not None:
            self.session = ort.InferenceSession(str(graph), options, providers=["CPUExecutionProvider"])
            self.cache_path = Path(graph)
            return
        path = detector_cache_dir() / f"{_cache_key(weights, torch.__version__)}.onnx"
        if path.is_file():
            try:
                self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
                self.cached = True
            except Exception:  # truncated or foreign file: export again below
                self.session = None
        if self.session is None:
            graph = export_graph(model, sample_hw)
            self.session = ort.InferenceSession(graph, options, providers=["CPUExecutionProvider"])
            self._store(path, graph)
        self.cache_path = path

    @staticmethod
    def _store(path: Path, graph: bytes) -> None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_bytes(graph)
            tmp.replace(path)  # atomic: a concurrent reader sees the old file or the whole new one
        except OSError:
            pass  # read-only or full disk: the session runs from memory

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``x``: a contiguous (B,3,H,W) float32 array (``Detector._network_input``)."""
        decoded, scores = self.session.run(None, {"images": x})
        return decoded, scores
