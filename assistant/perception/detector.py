"""Detector inference: boxes with full class distributions, identity margin and presence energy.

Wraps an ultralytics YOLO (YOLO26 family) checkpoint but runs the network directly, because the
stock predictor keeps only top-1 class and confidence, while the evidence object needs the whole
slot-local class response (paper: PI-TwinSwap Object-Evidence Calibration, "Boxes, confidence,
and identity margins enter z_t").

Choices (paper is silent):

* The one-to-many branch with class-agnostic NMS is used for inference (ultralytics 8.4's default
  ``nms=None``); this is also the branch PI-TwinSwap trains with full gradients (DESIGN.md §9).
  Agnostic NMS keeps one box per slot, so a gear that looks like its twin yields *one* detection
  whose class distribution carries the doubt, not two boxes.
* ``backend="onnxruntime"`` (default) runs the fused network in ONNX Runtime, exported from the
  loaded checkpoint and cached on disk (see :mod:`assistant.perception._onnx`): 17 ms instead of
  21 ms per 320 px frame on one thread, 13 ms instead of 44 ms on two, same outputs to float
  precision. ``backend="torch"`` keeps the network in torch (eager or traced, below), e.g. to
  compare against.
* ``precision="int8"`` (ONNX Runtime only) runs the checkpoint's statically quantized sidecar graph
  (``student.int8.onnx``, made by ``inspect-assist detector quantize``; see
  :mod:`assistant.perception._quantize`): about a third less CPU per frame, the same Detector
  Protocol scores on held-out seeds. The service uses it (``vision.precision``); the library default stays float32.
* With ``backend="torch"`` and ``jit`` the fused network is traced and frozen once per input
  shape (TorchScript) after ``jit_after`` eager calls of that shape; outputs match eager execution
  to float precision and one-off calls never pay for a trace. Frozen only, not
  ``optimize_for_inference``: with torch 2.14 on CPU its MKL-DNN conversion made a 480x360 frame slightly *slower* than eager (paired
  ratio 1.02-1.05), while the frozen trace takes 0.83-0.85 of eager time.
* ``confidence`` is the largest per-class sigmoid (the detector's own score), ``class_probs`` is the
  softmax of the slot's class logits (a normalised distribution over all classes),
  ``identity_margin`` = top-1 minus top-2 of that distribution and ``presence_energy`` =
  logsumexp of the logits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from assistant.perception._env import configure_ultralytics_env
from assistant.perception._errors import PerceptionError
from assistant.perception._onnx import OnnxNetwork, export_graph, scores_network
from assistant.perception._quantize import int8_graph_path, int8_graph_problem
from protocols import Detection

__all__ = ["DEFAULT_WEIGHTS", "Detector", "DetectorConfig", "RawDetections"]

DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "weights" / "student.pt"


class DetectorConfig(BaseModel):
    """Inference settings. Defaults: the paper's detector protocol (confidence 0.10) at 320 px."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    imgsz: int = Field(default=320, ge=32, le=2048)
    conf: float = Field(default=0.10, ge=0.0, le=1.0)
    nms_iou: float = Field(default=0.7, gt=0.0, le=1.0)
    max_det: int = Field(default=50, ge=1, le=1000)
    backend: Literal["onnxruntime", "torch"] = "onnxruntime"
    # float32: the checkpoint's own network; int8: its quantized sidecar graph (ONNX Runtime only)
    precision: Literal["float32", "int8"] = "float32"
    threads: int | None = Field(default=None, ge=1)  # intra-op threads; None keeps the runtime's choice
    jit: bool = True  # trace + freeze per input shape: ~15% less CPU time than eager, same outputs
    jit_after: int = Field(default=3, ge=0)  # eager calls of a shape before tracing it (short runs skip it)

    @model_validator(mode="after")
    def _int8_needs_onnxruntime(self) -> DetectorConfig:
        if self.precision == "int8" and self.backend != "onnxruntime":
            raise ValueError("precision 'int8' runs only on the 'onnxruntime' backend")
        return self


@dataclass(frozen=True)
class RawDetections:
    """Detections of one image as arrays (used by evaluation and by :class:`Detector.detect`).

    ``boxes`` (N,4) xyxy pixels in the input image, ``logits`` (N,nc) slot class logits,
    ``conf`` (N,) top sigmoid score, ``cls`` (N,) argmax class.
    """

    boxes: np.ndarray
    logits: np.ndarray
    conf: np.ndarray
    cls: np.ndarray

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


def _softmax(x: np.ndarray) -> np.ndarray:
    z = x - x.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


def _logsumexp(x: np.ndarray) -> np.ndarray:
    m = x.max(axis=-1, keepdims=True)
    return (m + np.log(np.exp(x - m).sum(axis=-1, keepdims=True)))[..., 0]


class Detector:
    """A trained YOLO detector returning :class:`protocols.Detection` objects.

    ``Detector(weights=None)`` loads the shipped student (``assistant/perception/weights/student.pt``).
    """

    def __init__(self, weights: str | Path | None = None, config: DetectorConfig | None = None) -> None:
        configure_ultralytics_env()
        import torch
        from ultralytics.nn.tasks import load_checkpoint

        self.config = config or DetectorConfig()
        path = Path(weights) if weights is not None else DEFAULT_WEIGHTS
        if not path.is_file():
            raise PerceptionError("weights_missing", f"detector weights not found: {path}")
        if self.config.threads is not None and self.config.backend == "torch":
            torch.set_num_threads(self.config.threads)
        try:
            model, _ = load_checkpoint(str(path), device=torch.device("cpu"), fuse=False)
        except Exception as exc:  # corrupt or foreign file: one typed error at the boundary
            raise PerceptionError("weights_invalid", f"cannot load detector weights {path}: {exc}") from None
        head = model.model[-1]
        if not hasattr(head, "nc") or not hasattr(model, "names"):
            raise PerceptionError("weights_invalid", f"{path} is not a detection checkpoint")
        model.end2end = False  # one-to-many branch + NMS (see module docstring)
        model = model.fuse(verbose=False) if hasattr(model, "fuse") else model
        self._model = model.float().eval()
        self._torch = torch
        self.weights = path
        self.stride = int(max(int(s) for s in head.stride))
        self.names: dict[int, str] = {int(k): str(v) for k, v in dict(model.names).items()}
        self.nc = int(head.nc)
        self._traced: dict[tuple[int, ...], object] = {}
        self._calls: dict[tuple[int, ...], int] = {}
        self._onnx: OnnxNetwork | None = None
        if self.config.backend == "onnxruntime":
            side = math.ceil(self.config.imgsz / self.stride) * self.stride
            graph = self._int8_graph(path) if self.config.precision == "int8" else None
            try:
                self._onnx = OnnxNetwork(self._model, path, (side, side), self.config.threads, graph=graph)
            except Exception as exc:  # an architecture the exporter cannot express: one typed error
                raise PerceptionError(
                    "weights_invalid", f"cannot run {graph or path} in ONNX Runtime: {exc}"
                ) from None

    @staticmethod
    def _int8_graph(weights: Path) -> Path:
        """The checkpoint's int8 sidecar, checked to be quantized from these very weights."""
        problem = int8_graph_problem(weights)
        if problem is not None:
            raise problem
        return int8_graph_path(weights)

    @staticmethod
    def _network_input(batch: np.ndarray) -> np.ndarray:
        """(B,H,W,3) uint8 letterboxed images -> contiguous (B,3,H,W) float32 in [0, 1], built once
        for either backend (ONNX Runtime reads it as it is, torch wraps it without a copy)."""
        x = np.ascontiguousarray(batch.transpose(0, 3, 1, 2), dtype=np.float32)
        return np.divide(x, np.float32(255.0), out=x)

    def network_input(self, rgb: np.ndarray) -> np.ndarray:
        """The (1,3,H,W) float32 network input of one RGB image: letterboxed as for detection."""
        return self._network_input(self._letterbox(self._check_image(rgb))[0][None])

    def onnx_graph(self) -> bytes:
        """The float32 network as ONNX bytes (what ``precision="int8"`` is quantized from)."""
        side = math.ceil(self.config.imgsz / self.stride) * self.stride
        return export_graph(self._model, (side, side))

    def _forward(self, x_np: np.ndarray):  # -> (decoded (B, 4+nc, A), logits (B, nc, A))
        torch = self._torch
        if self._onnx is not None:
            decoded, scores = self._onnx(x_np)
            return torch.from_numpy(decoded), torch.from_numpy(scores)
        x = torch.from_numpy(x_np)
        key = tuple(x.shape)
        seen = self._calls.get(key, 0)
        self._calls[key] = seen + 1
        if not self.config.jit or (key not in self._traced and seen < self.config.jit_after):
            y, raw = self._model(x)
            return y, raw.get("one2many", raw)["scores"]
        fn = self._traced.get(key)
        if fn is None:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                traced = torch.jit.trace(scores_network(self._model), x, check_trace=False)
                fn = torch.jit.freeze(traced)  # not optimize_for_inference: its MKL-DNN layout is slower here
            self._traced[key] = fn
        return fn(x)

    def _anchor_points(self, shape: tuple[int, int]) -> np.ndarray:
        """Anchor centres (A, 2) in letterboxed pixels, level by level, row-major (as the head)."""
        pts = []
        for s in self._model.model[-1].stride.tolist():
            h, w = int(shape[0] // s), int(shape[1] // s)
            ys, xs = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
            pts.append(np.stack([xs.ravel(), ys.ravel()], 1) * s)
        return np.concatenate(pts)

    # -- preprocessing ---------------------------------------------------------------------------
    def _letterbox(self, rgb: np.ndarray) -> tuple[np.ndarray, float, tuple[int, int]]:
        import cv2

        h, w = rgb.shape[:2]
        r = self.config.imgsz / max(h, w)
        nw, nh = max(1, round(w * r)), max(1, round(h * r))
        img = cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_LINEAR) if (nw, nh) != (w, h) else rgb
        pw = math.ceil(nw / self.stride) * self.stride
        ph = math.ceil(nh / self.stride) * self.stride
        left, top = (pw - nw) // 2, (ph - nh) // 2
        out = np.full((ph, pw, 3), 114, dtype=np.uint8)
        out[top : top + nh, left : left + nw] = img
        return out, r, (left, top)

    @staticmethod
    def _check_image(rgb: object) -> np.ndarray:
        if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            shape = getattr(rgb, "shape", None)
            raise PerceptionError(
                "bad_image", f"expected an HxWx3 uint8 RGB array, got {type(rgb).__name__} {shape}"
            )
        if rgb.shape[0] < 8 or rgb.shape[1] < 8:
            raise PerceptionError("bad_image", f"image too small: {rgb.shape}")
        return rgb

    # -- inference -------------------------------------------------------------------------------
    def detect_raw(self, images: list[np.ndarray]) -> list[RawDetections]:
        """Run the network on RGB images (same size within one call is fastest) and decode them."""
        torch = self._torch
        from torchvision.ops import nms

        if not images:
            return []
        boxes_out: list[RawDetections] = []
        groups: dict[tuple[int, int], list[int]] = {}
        for i, im in enumerate(images):
            groups.setdefault(self._check_image(im).shape[:2], []).append(i)
        results: dict[int, RawDetections] = {}
        for idxs in groups.values():
            prepared = [self._letterbox(images[i]) for i in idxs]
            batch = np.stack([p[0] for p in prepared])
            with torch.inference_mode():
                y, logits_all = self._forward(self._network_input(batch))
            logits_all = logits_all.float()  # (B, nc, A) raw class logits
            xywh = y[:, :4]  # (B, 4, A) decoded boxes in letterboxed pixels
            for bi, i in enumerate(idxs):
                _, r, (left, top) = prepared[bi]
                lg = logits_all[bi].T  # (A, nc)
                conf, cls = lg.sigmoid().max(dim=1)
                keep = conf > self.config.conf
                if not bool(keep.any()):
                    results[i] = _empty(self.nc)
                    continue
                b = xywh[bi].T[keep]
                xyxy = torch.cat((b[:, :2] - b[:, 2:] / 2, b[:, :2] + b[:, 2:] / 2), dim=1)
                k = nms(xyxy, conf[keep], self.config.nms_iou)[: self.config.max_det]
                xyxy = xyxy[k].numpy().astype(np.float64)
                xyxy[:, [0, 2]] = (xyxy[:, [0, 2]] - left) / r
                xyxy[:, [1, 3]] = (xyxy[:, [1, 3]] - top) / r
                h, w = images[i].shape[:2]
                xyxy[:, [0, 2]] = xyxy[:, [0, 2]].clip(0, w)
                xyxy[:, [1, 3]] = xyxy[:, [1, 3]].clip(0, h)
                results[i] = RawDetections(
                    boxes=xyxy,
                    logits=lg[keep][k].numpy().astype(np.float64),
                    conf=conf[keep][k].numpy().astype(np.float64),
                    cls=cls[keep][k].numpy().astype(np.int64),
                )
        boxes_out = [results[i] for i in range(len(images))]
        return boxes_out

    def to_detections(self, raw: RawDetections) -> list[Detection]:
        """Turn arrays into evidence detections with full class distributions."""
        if len(raw) == 0:
            return []
        probs = _softmax(raw.logits)
        energy = _logsumexp(raw.logits)
        out: list[Detection] = []
        for n in range(len(raw)):
            p = probs[n]
            top2 = np.sort(p)[-2:] if p.size > 1 else np.array([0.0, p[0]])
            cid = int(raw.cls[n])
            out.append(
                Detection(
                    label=self.names.get(cid, str(cid)),
                    class_id=cid,
                    box=tuple(float(v) for v in raw.boxes[n]),  # type: ignore[arg-type]
                    confidence=float(np.clip(raw.conf[n], 0.0, 1.0)),
                    class_probs={self.names.get(c, str(c)): float(p[c]) for c in range(p.size)},
                    identity_margin=float(top2[-1] - top2[-2]),
                    presence_energy=float(energy[n]),
                )
            )
        return out

    def detect(self, rgb: np.ndarray) -> list[Detection]:
        """Detections of one RGB image (H, W, 3, uint8)."""
        return self.to_detections(self.detect_raw([rgb])[0])

    def detect_many(self, images: list[np.ndarray]) -> list[list[Detection]]:
        """Detections of several images in one network call per image size (frames of several
        sessions analysed together: one batched forward pass costs less than one pass per image)."""
        return [self.to_detections(raw) for raw in self.detect_raw(images)]

    def slot_logits(self, rgb: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
        """Class logits pooled over the anchors inside ``box`` (input pixels), independent of NMS.

        Used to compare an identity swap at a fixed slot: the same anchors are read in both images.
        """
        torch = self._torch
        self._check_image(rgb)
        lb, r, (left, top) = self._letterbox(rgb)
        with torch.inference_mode():
            _, scores = self._forward(self._network_input(lb[None]))
        pts = self._anchor_points(lb.shape[:2])
        x1, y1, x2, y2 = box
        bx = np.array([x1 * r + left, y1 * r + top, x2 * r + left, y2 * r + top])
        inside = (pts[:, 0] >= bx[0]) & (pts[:, 0] <= bx[2]) & (pts[:, 1] >= bx[1]) & (pts[:, 1] <= bx[3])
        if not inside.any():
            c = np.array([(bx[0] + bx[2]) / 2, (bx[1] + bx[3]) / 2])
            inside = np.zeros(len(pts), dtype=bool)
            inside[int(np.argmin(((pts - c) ** 2).sum(1)))] = True
        lg = scores[0].T.numpy()
        return lg[inside].mean(axis=0).astype(np.float64)


def _empty(nc: int) -> RawDetections:
    return RawDetections(
        boxes=np.zeros((0, 4)),
        logits=np.zeros((0, nc)),
        conf=np.zeros((0,)),
        cls=np.zeros((0,), dtype=np.int64),
    )
