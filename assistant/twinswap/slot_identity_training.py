"""Training and scoring the slot-identity crop classifier (``assistant.perception.slot_identity``).

Data: crops of look-alike parts at the resolution the glasses stream, from two sources that need no
service - rendered operator sessions (``inspect-assist sim session``: ``truth.jsonl`` gives every
frame's visible-pixel box and state of each part; this is the live distribution: egocentric
motion, hands, parts in their slots) and detector dataset exports (``inspect-assist sim dataset
--pairs-frac 1``: each PI-TwinSwap pair shows both twins in the same scene, so the two classes are
balanced and differ only in the part). The families are the KB's ``confusable_with`` groups.

Training boxes are jittered (centre +-``jitter`` of the box size, sides x [0.9, 1.15]) because at
run time the crop is taken around the detector's box, not the truth; photometric augmentation
(gain, per-channel colour, offset, noise) and flips. The loss is cross-entropy over the true part's
family only, weighted by inverse class frequency (a twin that is rarely placed in the sessions
still counts as much as the part that is). AdamW with a one-cycle schedule; seeded.

The state head learns, per family, whether the part is in the state its claims assert: that state
is read off the sessions' truth (the part's state on the frames where its claim is true), and each
crop's label is whether its part is in it (binary cross-entropy, the two outcomes weighted alike
per family, added to the identity loss).

Scoring (:func:`score_slot_identity`) takes the truth boxes of held-out sessions, un-jittered: per
family the accuracy of each member, their mean (balanced accuracy) over all crops and over crops in
a slot (any state but on the table, in a hand or absent) - the classifier's own identity accuracy;
and for the state head, per state seen in a slot, how often it reads right (>= 0.5 for the asserted
state, below for the others).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from assistant.perception.slot_identity import (
    FORMAT,
    SlotIdentityModel,
    build_network,
    crop_square,
    family_mask,
)
from kb import TaskKB

__all__ = [
    "CropSet",
    "SlotIdentityTrainConfig",
    "collect_crops",
    "families_of",
    "score_slot_identity",
    "train_slot_identity",
]

NOT_IN_SLOT = ("on_table", "in_hand", "absent")


@dataclass(frozen=True)
class SlotIdentityTrainConfig:
    crop: int = 64
    margin: float = 0.15
    jitter: float = 0.08
    frame_step: int = 1  # every k-th session frame
    min_side_px: float = 10.0
    min_pixels: int = 60  # export instances with fewer visible pixels are skipped
    epochs: int = 12
    batch: int = 128
    lr: float = 3e-3
    weight_decay: float = 1e-4
    seed: int = 0
    threads: int = 2

    def __post_init__(self) -> None:
        if self.crop < 16 or self.epochs < 1 or self.batch < 2 or self.frame_step < 1:
            raise ValueError("crop >= 16, epochs >= 1, batch >= 2 and frame_step >= 1 are required")


@dataclass
class CropSet:
    images: np.ndarray  # (N, crop, crop, 3) uint8 RGB
    labels: np.ndarray  # (N,) index into parts
    in_slot: np.ndarray  # (N,) bool
    parts: tuple[str, ...]
    states: np.ndarray | None = None  # (N,) the part's state (str); None: not known
    asserted: tuple[str | None, ...] = ()  # per family (families_of order): the state its claims assert

    def __len__(self) -> int:
        return int(self.labels.size)


def families_of(kb: TaskKB) -> tuple[tuple[str, ...], ...]:
    """The KB's look-alike families (``confusable_with`` closed into groups), in KB part order."""
    seen: set[str] = set()
    out = []
    for part in kb.parts:
        if part.id in seen or not part.confusable_with:
            continue
        fam = [part.id, *(p for p in part.confusable_with if p not in (part.id,))]
        fam = [p.id for p in kb.parts if p.id in fam]
        seen.update(fam)
        out.append(tuple(fam))
    return tuple(out)


def _session_dirs(paths: Iterable[Path]) -> list[Path]:
    out = []
    for p in paths:
        p = Path(p)
        if (p / "truth.jsonl").is_file():
            out.append(p)
        elif p.is_dir():
            out.extend(sorted(q.parent for q in p.glob("*/truth.jsonl")))
        else:
            raise ValueError(f"{p}: not a rendered session folder (no truth.jsonl) nor a folder of them")
    return out


def _jittered(box: Sequence[float], rng: np.random.Generator | None, jitter: float) -> tuple[float, ...]:
    x1, y1, x2, y2 = box
    if rng is None:
        return (x1, y1, x2, y2)
    w, h = x2 - x1, y2 - y1
    cx = (x1 + x2) / 2 + rng.uniform(-jitter, jitter) * w
    cy = (y1 + y2) / 2 + rng.uniform(-jitter, jitter) * h
    w *= rng.uniform(0.9, 1.15)
    h *= rng.uniform(0.9, 1.15)
    return (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)


def collect_crops(
    kb: TaskKB,
    sessions: Iterable[Path] = (),
    exports: Iterable[Path] = (),
    cfg: SlotIdentityTrainConfig | None = None,
    jitter: bool = True,
) -> CropSet:
    """Crops of every look-alike part seen in the sessions' frames and the exports' images."""
    cfg = cfg or SlotIdentityTrainConfig()
    parts = tuple(p for fam in families_of(kb) for p in fam)
    index = {p: i for i, p in enumerate(parts)}
    rng = np.random.default_rng(cfg.seed) if jitter else None
    images: list[np.ndarray] = []
    labels: list[int] = []
    slot: list[bool] = []
    states: list[str] = []
    claim_part = {c.id: c.entities["part"] for c in kb.claims if c.entities.get("part") in index}
    asserted: dict[str, dict[str, int]] = {}  # part -> state -> frames on which its claim was true

    def add(rgb: np.ndarray, part: str, box: Sequence[float], state: str) -> None:
        if min(box[2] - box[0], box[3] - box[1]) < cfg.min_side_px:
            return
        images.append(crop_square(rgb, _jittered(box, rng, cfg.jitter), cfg.crop, cfg.margin))
        labels.append(index[part])
        slot.append(state not in NOT_IN_SLOT)
        states.append(state)

    for folder in _session_dirs(sessions):
        with (folder / "truth.jsonl").open() as fh:
            for i, line in enumerate(fh):
                if i % cfg.frame_step:
                    continue
                frame = json.loads(line)
                for cid, part in claim_part.items():
                    if frame.get("claims", {}).get(cid, {}).get("truth") == "supported":
                        st = frame.get("parts", {}).get(part, "absent")
                        asserted.setdefault(part, {})[st] = asserted.setdefault(part, {}).get(st, 0) + 1
                wanted = [(p, b) for p, b in frame.get("boxes", {}).items() if p in index and b]
                if not wanted:
                    continue
                rgb = _read_rgb(folder / "frames" / f"{int(frame['index']):06d}.jpg")
                for part, box in wanted:
                    add(rgb, part, box, frame.get("parts", {}).get(part, "absent"))
    for export in exports:
        metas = sorted(Path(export).glob("meta/*/*.json"))
        if not metas:
            raise ValueError(f"{export}: not a dataset export (no meta/<split>/*.json)")
        for meta in metas:
            doc = json.loads(meta.read_text())
            wanted = [
                inst for inst in doc.get("instances", [])
                if inst.get("label") in index and inst.get("box") and inst.get("pixels", 0) >= cfg.min_pixels
            ]  # fmt: skip
            if not wanted:
                continue
            rgb = _read_rgb(meta.parent.parent.parent / "images" / meta.parent.name / f"{meta.stem}.jpg")
            placed = doc.get("state", {}).get("parts", {})
            for inst in wanted:
                add(rgb, inst["label"], inst["box"], placed.get(inst["label"], "absent"))
    if not labels:
        raise ValueError("no crops of look-alike parts in the given sessions and exports")
    per_family = []
    for fam in families_of(kb):
        seen: dict[str, int] = {}
        for part in fam:
            for st, n in asserted.get(part, {}).items():
                seen[st] = seen.get(st, 0) + n
        per_family.append(max(seen, key=lambda k: seen[k]) if seen else None)
    return CropSet(np.stack(images), np.asarray(labels), np.asarray(slot), parts, np.asarray(states),
                   tuple(per_family))  # fmt: skip


def _read_rgb(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"{path}: missing or unreadable image")
    return img[:, :, ::-1]


def _augment(x, gen):  # (B, 3, H, W) float in [0, 1] -> same
    import torch

    b = x.shape[0]
    gain = 1 + 0.25 * (torch.rand(b, 1, 1, 1, generator=gen) * 2 - 1)
    colour = 1 + 0.06 * (torch.rand(b, 3, 1, 1, generator=gen) * 2 - 1)
    offset = 0.06 * (torch.rand(b, 1, 1, 1, generator=gen) * 2 - 1)
    x = x * gain * colour + offset
    for dim in (3, 2):
        flip = torch.rand(b, generator=gen) < 0.5
        x[flip] = x[flip].flip(dim)
    return (x + 0.02 * torch.randn(x.shape, generator=gen)).clamp(0, 1)


def train_slot_identity(
    kb: TaskKB,
    data: CropSet,
    out: Path,
    cfg: SlotIdentityTrainConfig | None = None,
    source: str = "",
    log: Callable[[str], None] = lambda _: None,
) -> SlotIdentityModel:
    """Train the crop classifier on ``data`` and write the slot-identity file to ``out``."""
    import torch
    from torch import nn

    cfg = cfg or SlotIdentityTrainConfig()
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    families = families_of(kb)
    asserted = data.asserted or (None,) * len(families)
    model = SlotIdentityModel(data.parts, families, cfg.crop, cfg.margin, source, tuple(asserted))
    mask = torch.from_numpy(family_mask(model))
    n_parts = len(data.parts)
    fam_of = np.array([next(i for i, f in enumerate(families) if p in f) for p in data.parts])
    crop_family = torch.from_numpy(fam_of[data.labels])
    if data.states is not None:
        ok = np.array(
            [
                asserted[f] is not None and st == asserted[f]
                for f, st in zip(fam_of[data.labels], data.states, strict=True)
            ]
        )
        known = np.array([asserted[f] is not None for f in fam_of[data.labels]])
    else:
        ok = known = np.zeros(len(data), bool)
    state_ok = torch.from_numpy(ok.astype(np.float32))
    # balance the state head per family: the asserted state and the others weigh alike
    sw = np.zeros(len(data), np.float32)
    for f in range(len(families)):
        for v in (True, False):
            sel = known & (fam_of[data.labels] == f) & (ok == v)
            if sel.any():
                sw[sel] = 0.5 / sel.sum()
    sw = sw / max(sw[known].mean(), 1e-12) if known.any() else sw
    state_weight = torch.from_numpy(sw)
    counts = np.bincount(data.labels, minlength=len(data.parts)).astype(float)
    weight = np.where(counts > 0, 1.0 / np.maximum(counts, 1.0), 0.0)
    weight = torch.tensor(weight / weight[counts > 0].mean(), dtype=torch.float32)
    net = build_network(model.outputs)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    n = len(data)
    steps_per_epoch = max(1, n // cfg.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, cfg.lr, total_steps=cfg.epochs * steps_per_epoch)
    gen = torch.Generator().manual_seed(cfg.seed)
    images = torch.from_numpy(data.images)
    labels = torch.from_numpy(data.labels)
    t0 = time.perf_counter()
    for epoch in range(cfg.epochs):
        net.train()
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for s in range(steps_per_epoch):
            idx = perm[s * cfg.batch : (s + 1) * cfg.batch]
            x = _augment(images[idx].permute(0, 3, 1, 2).float() / 255.0, gen)
            y = labels[idx]
            out_all = net(x)
            logits = out_all[:, :n_parts].masked_fill(~mask[y], -1e9)  # the true part's family only
            loss = nn.functional.cross_entropy(logits, y, weight=weight)
            state_logit = out_all[torch.arange(len(idx)), n_parts + crop_family[idx]]
            bce = nn.functional.binary_cross_entropy_with_logits(state_logit, state_ok[idx], reduction="none")
            loss = loss + (bce * state_weight[idx]).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += loss.item()
        log(
            f"epoch {epoch + 1}/{cfg.epochs}: loss {total / steps_per_epoch:.3f} ({time.perf_counter() - t0:.0f} s)"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    blob = {
        "format": FORMAT, "version": 1, "parts": list(model.parts),
        "families": [list(f) for f in model.families], "states": list(model.states),
        "crop": cfg.crop, "margin": cfg.margin,
        "source": source, "train_crops": n, "seed": cfg.seed, "epochs": cfg.epochs,
        "state_dict": net.state_dict(),
    }  # fmt: skip
    torch.save(blob, out)
    return model


def score_slot_identity(weights: Path, data: CropSet) -> dict[str, dict]:
    """Per family (key: members joined by '/'): accuracy per member and balanced accuracy, over all
    crops and over crops in a slot (module docstring)."""
    from assistant.perception.slot_identity import SlotIdentityClassifier, SlotIdentityConfig

    clf = SlotIdentityClassifier(SlotIdentityConfig(weights=weights, threads=2))
    parts = [data.parts[i] for i in data.labels]
    reads = [clf.read(data.images[i : i + 512], parts[i : i + 512]) for i in range(0, len(data), 512)]
    probs = np.concatenate([r[0] for r in reads])
    state = np.concatenate([r[1] for r in reads])
    predicted = [clf.model.parts[j] for j in probs.argmax(axis=1)]
    right = np.array([p == t for p, t in zip(predicted, parts, strict=True)])
    truth = np.array(parts)
    out: dict[str, dict] = {}
    for fam in clf.model.families:
        row: dict[str, dict] = {}
        for where, sel in (("all", np.ones(len(data), bool)), ("slot", data.in_slot)):
            acc = {p: float(right[sel & (truth == p)].mean()) for p in fam if (sel & (truth == p)).any()}
            n = {p: int((sel & (truth == p)).sum()) for p in fam}
            row[where] = {
                "accuracy": acc, "crops": n,
                "balanced_accuracy": float(np.mean(list(acc.values()))) if len(acc) == len(fam) else None,
            }  # fmt: skip
        asserted = clf.model.states[clf.model.families.index(fam)]
        if asserted is not None and data.states is not None:
            sel = np.isin(truth, fam) & data.in_slot
            by_state = {}
            for st in sorted(set(data.states[sel])):
                m = sel & (data.states == st)
                hit = state[m] >= 0.5 if st == asserted else state[m] < 0.5
                by_state[str(st)] = {"crops": int(m.sum()), "accuracy": float(hit.mean())}
            row["state"] = {"asserted": asserted, "in_slot": by_state}
        out["/".join(fam)] = row
    return out
