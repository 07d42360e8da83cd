"""Detector cost per image against batch size: what batching frames of several sessions buys.

The shipped detector runs on rendered 320x240 frames of the simulated session, batch sizes 1, 2, 4,
8 (the power-of-two sizes :mod:`assistant.vision` forms); each size is warmed (past the TorchScript
trace for the torch backend) before timing. Reported: milliseconds per image (batch time / batch
size). The suite measures ONNX Runtime's float32 graph, its int8 graph (the service's default) and
the torch backend in one run, all on one thread as the service runs the detector, so their ratios
are read on the same load.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from clients.bench.stats import Summary, summarize

__all__ = ["measure_batching"]


def measure_batching(
    session_folder: Path,
    sizes: Sequence[int] = (1, 2, 4, 8),
    runs: int = 10,
    backend: Literal["onnxruntime", "torch"] = "onnxruntime",
    precision: Literal["float32", "int8"] = "float32",
) -> dict[str, Summary]:
    from assistant.perception import Detector, DetectorConfig
    from assistant.vision import decode_jpeg
    from clients.glasses import SimSessionSource

    images = [
        decode_jpeg(it.payload) for it in SimSessionSource(session_folder).items() if it.kind == "frame"
    ]
    if not images:
        raise ValueError(f"{session_folder}: no frames")
    config = DetectorConfig(backend=backend, threads=1, precision=precision)  # the service's thread count
    detector = Detector(None, config)
    out: dict[str, Summary] = {}
    for size in sizes:
        batch = [images[i % len(images)] for i in range(size)]
        for _ in range(detector.config.jit_after + 2):
            detector.detect_many(batch)
        per_image: list[float] = []
        for _ in range(runs):
            t0 = time.perf_counter()
            detector.detect_many(batch)
            per_image.append((time.perf_counter() - t0) * 1000 / size)
        out[str(size)] = summarize(per_image)
    return out
