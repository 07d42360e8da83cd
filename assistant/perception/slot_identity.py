"""Which of two look-alike parts a detection is, read from a crop of the full-resolution frame.

Why: the shipped detector runs at 320 px and cannot tell some look-alikes apart in their slots (on
the simulated cell its balanced accuracy between the two small gears is 0.54 and between the two
covers 0.36, ``identity_reliability.py``): the detail that separates them (a tooth count, a hole
pattern, a shade) is a few pixels at its input. A second stage looks again at each detection of a
look-alike family in the frame as streamed (480x360 on the simulated glasses): a small CNN on a
square crop around the box (``crop_square``) scores the family's members, and the detection's
within-family class shares are replaced by those scores; the family's total share (how surely the
box is one of them at all), the box and the confidence stay the detector's. The detection's label
and identity margin follow the new shares, so tracks, part queries and the claims' identity roles
all read them.

A second head reads the part's state: per family, the belief that the part in the crop is in the
state its claims assert (an inserted gear, not one sitting high on its shaft; a seated cover, not one
resting on the rim with a gap). Image-plane boxes cannot tell those apart - the raised gear's box
lies inside the housing's just as the inserted one's - so once the identity is trusted, a raised gear
of the right type read as inserted. ``Detection.slot_state`` carries the belief; ``roles.py`` caps
the support of the claim's relation roles by it when it is trusted and withholds that support when
it is not (it never contradicts a claim on its own).

The network, its part list and families, crop size and margin ship together in one file
(``weights/slot_identity.pt``; trained by ``inspect-assist detector identity train``,
``assistant.twinswap.slot_identity_training``). Nothing here names a part: the file says which
families it knows, and a detection of any other family is left as it is. It is the paper's
"identity uses confidence and margin" cue with a better eye, and it can serve as the slot-level
identity teacher of PI-TwinSwap (issue: a teacher that knows more).

Choices: a square crop (side = the box's longer side x (1 + margin)), zero-padded at the image
border, resized to ``crop`` pixels; scores are the softmax over the family's members only; boxes
smaller than ``min_side_px`` keep the detector's shares (too few pixels to say anything).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from protocols import Detection

if TYPE_CHECKING:
    import torch

__all__ = [
    "SHIPPED_SLOT_IDENTITY",
    "SlotIdentityClassifier",
    "SlotIdentityConfig",
    "SlotIdentityError",
    "SlotIdentityModel",
    "build_network",
    "crop_square",
]

SHIPPED_SLOT_IDENTITY = Path(__file__).resolve().parent / "weights" / "slot_identity.pt"
FORMAT = "inspect.slot_identity"


class SlotIdentityError(ValueError):
    """A slot-identity file that is missing or not one (one line, with the path)."""


class SlotIdentityConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    weights: Path | None = None  # None: the shipped file
    min_side_px: float = Field(default=10.0, ge=1.0)
    threads: int = Field(default=1, ge=1, le=64)


@dataclass(frozen=True)
class SlotIdentityModel:
    """What a slot-identity file holds besides the network: parts, families, crop geometry."""

    parts: tuple[str, ...]
    families: tuple[tuple[str, ...], ...]
    crop: int
    margin: float
    source: str = ""
    # per family, the state its claims assert (e.g. the slot state of an inserted part), read by the
    # state head; None: no state head for that family
    states: tuple[str | None, ...] = ()

    @property
    def outputs(self) -> int:
        """Network outputs: one identity logit per part, then one state logit per family."""
        return len(self.parts) + len(self.families)


def crop_square(
    rgb: np.ndarray, box: tuple[float, float, float, float], size: int, margin: float
) -> np.ndarray:
    """A ``size`` x ``size`` RGB crop centred on the box, side = longer box side x (1 + margin)."""
    x1, y1, x2, y2 = box
    side = max(x2 - x1, y2 - y1, 1.0) * (1.0 + margin)
    s = max(2, round(side))
    left = round((x1 + x2) / 2 - s / 2)
    top = round((y1 + y2) / 2 - s / 2)
    h, w = rgb.shape[:2]
    out = np.zeros((s, s, 3), dtype=np.uint8)
    sx0, sy0 = max(0, left), max(0, top)
    sx1, sy1 = min(w, left + s), min(h, top + s)
    if sx1 > sx0 and sy1 > sy0:
        out[sy0 - top : sy1 - top, sx0 - left : sx1 - left] = rgb[sy0:sy1, sx0:sx1]
    interp = cv2.INTER_AREA if s > size else cv2.INTER_LINEAR
    return cv2.resize(out, (size, size), interpolation=interp)


def build_network(n_parts: int) -> torch.nn.Module:
    """The crop classifier: seven 3x3 conv-BN-ReLU layers, three 2x2 poolings, a linear head."""
    from torch import nn

    def block(i: int, o: int) -> nn.Module:
        return nn.Sequential(
            nn.Conv2d(i, o, 3, padding=1, bias=False), nn.BatchNorm2d(o), nn.ReLU(inplace=True)
        )

    return nn.Sequential(
        block(3, 16), block(16, 16), nn.MaxPool2d(2),
        block(16, 32), block(32, 32), nn.MaxPool2d(2),
        block(32, 64), block(64, 64), nn.MaxPool2d(2),
        block(64, 96), nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Linear(96, n_parts),
    )  # fmt: skip


def family_mask(model: SlotIdentityModel) -> np.ndarray:
    """(n_parts, n_parts) bool: entry (i, j) when part j is in part i's family."""
    n = len(model.parts)
    mask = np.zeros((n, n), dtype=bool)
    index = {p: i for i, p in enumerate(model.parts)}
    for fam in model.families:
        ids = [index[p] for p in fam]
        for i in ids:
            mask[i, ids] = True
    return mask


def load_slot_identity(path: Path) -> tuple[SlotIdentityModel, Any]:
    """(model description, network in eval mode) from a slot-identity file."""
    import torch

    try:
        blob = torch.load(path, map_location="cpu", weights_only=False)
    except FileNotFoundError:
        raise SlotIdentityError(f"{path}: no such slot-identity file") from None
    except Exception as exc:  # a pickle or zip error: not a torch file
        raise SlotIdentityError(f"{path}: not a slot-identity file ({type(exc).__name__})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise SlotIdentityError(f"{path}: not a slot-identity file (format is not {FORMAT!r})")
    try:
        families = tuple(tuple(f) for f in blob["families"])
        model = SlotIdentityModel(
            parts=tuple(blob["parts"]),
            families=families,
            crop=int(blob["crop"]),
            margin=float(blob["margin"]),
            source=str(blob.get("source", "")),
            states=tuple(blob.get("states") or (None,) * len(families)),
        )
        if len(model.states) != len(families):
            raise KeyError("states")
        net = build_network(model.outputs)
        net.load_state_dict(blob["state_dict"])
    except (KeyError, TypeError, RuntimeError) as exc:
        raise SlotIdentityError(
            f"{path}: damaged slot-identity file ({type(exc).__name__}: {exc})".splitlines()[0]
        ) from None
    unknown = {p for f in model.families for p in f} - set(model.parts)
    if unknown or any(len(f) < 2 for f in model.families):
        raise SlotIdentityError(f"{path}: families must list at least two of its parts")
    net.eval()
    return model, net


class SlotIdentityClassifier:
    """Re-reads the within-family identity of look-alike detections from frame crops (module doc)."""

    def __init__(self, config: SlotIdentityConfig | None = None) -> None:
        self.config = config or SlotIdentityConfig()
        self.path = self.config.weights or SHIPPED_SLOT_IDENTITY
        self.model, self._net = load_slot_identity(self.path)
        self._index = {p: i for i, p in enumerate(self.model.parts)}
        self._family = {p: fam for fam in self.model.families for p in fam}
        self._family_index = {p: i for i, fam in enumerate(self.model.families) for p in fam}
        self._mask = family_mask(self.model)
        import torch

        torch.set_num_threads(self.config.threads)  # once: torch's intra-op pool is per process

    @property
    def shipped(self) -> bool:
        return self.path.resolve() == SHIPPED_SLOT_IDENTITY.resolve()

    def read(self, crops: np.ndarray, parts: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """(identity (N, n_parts) within-family probabilities, state (N,) belief that the part is in
        its family's asserted state, NaN where the family has no state head) for ``parts``' crops."""
        import torch

        n_parts = len(self.model.parts)
        if len(crops) == 0:
            return np.zeros((0, n_parts)), np.zeros(0)
        x = torch.from_numpy(np.ascontiguousarray(crops)).permute(0, 3, 1, 2).float() / 255.0
        with torch.inference_mode():
            out = self._net(x).double().numpy()
        logits, state_logits = out[:, :n_parts], out[:, n_parts:]
        mask = self._mask[[self._index[p] for p in parts]]
        logits = np.where(mask, logits, -np.inf)
        logits -= logits.max(axis=1, keepdims=True)
        e = np.exp(logits)
        fam = [self._family_index[p] for p in parts]
        state = 1.0 / (1.0 + np.exp(-state_logits[np.arange(len(parts)), fam]))
        state = np.where([self.model.states[f] is not None for f in fam], state, np.nan)
        return e / e.sum(axis=1, keepdims=True), state

    def refine(self, rgb: np.ndarray, detections: list[Detection], names: dict[int, str]) -> list[Detection]:
        """The detections with the look-alikes' within-family shares replaced by the crop scores."""
        todo = [
            i for i, d in enumerate(detections)
            if d.label in self._family and d.identity_safe
            and min(d.box[2] - d.box[0], d.box[3] - d.box[1]) >= self.config.min_side_px
        ]  # fmt: skip
        if not todo:
            return detections
        m = self.model
        crops = np.stack([crop_square(rgb, detections[i].box, m.crop, m.margin) for i in todo])
        probs, state = self.read(crops, [detections[i].label for i in todo])
        ids = {label: cid for cid, label in names.items()}
        out = list(detections)
        for row, st, i in zip(probs, state, todo, strict=True):
            det = _with_family_shares(detections[i], self._family[detections[i].label], row, self._index, ids)
            out[i] = det if np.isnan(st) else det.model_copy(update={"slot_state": float(st)})
        return out


def _with_family_shares(
    det: Detection, family: tuple[str, ...], row: np.ndarray, index: dict[str, int], ids: dict[str, int]
) -> Detection:
    probs = dict(det.class_probs) or {det.label: 1.0}
    mass = sum(probs.get(p, 0.0) for p in family)
    for p in family:
        probs[p] = mass * float(row[index[p]])
    label = max(probs, key=lambda k: probs[k])
    top = sorted(probs.values())[-2:]
    margin = top[-1] - top[-2] if len(top) > 1 else top[-1]
    return det.model_copy(
        update={
            "class_probs": probs,
            "label": label,
            "class_id": ids.get(label, det.class_id),
            "identity_margin": float(margin),
        }
    )
