"""Detector training data in ultralytics YOLO format, with paired identity-swapped renders.

Layout (the shared contract): ``data.yaml``, ``images/{split}/NAME.jpg``, ``labels/{split}/NAME.txt``
(``cls cx cy w h`` normalised), ``masks/{split}/NAME.png`` (uint16 instance ids), ``meta/{split}/NAME.json``
and ``pairs.jsonl``. Unpaired renders are ``sNNNNNN``; the two members of a PI-TwinSwap pair are
``pNNNNNN_a`` / ``pNNNNNN_b``: the same scene (nuisance, camera, occluders, jitter, shade) rendered
twice with one part replaced by its confusable twin, so the images differ only where that part is.

Scenes: 1-8 parts drawn from the world; the base part (the first step's part or its twin) is
usually placed on the fixture, and parts in workpiece-frame states (in the housing) appear only
when a base part is placed; other parts lie on the table or are held in a hand in front of the
camera. Cameras alternate between lattice-like orbits and egocentric look-at poses with a random
field of view. Labels come from the rendered segmentation: one box per part with at least
``min_pixels`` visible pixels (``cfg.min_pixels``, default 30), the visible-pixel box.

Splits are drawn per scene (``split_fracs``); the fraction of scenes rendered as swap pairs is
``pairs_frac`` in train/val and ``test_confusable_frac`` in test, so the test split is rich in
confusable pairs.

``domain="shifted"`` renders the same scenes (same seed: same parts, cameras, pairs and labels) under
the shifted test domain of :mod:`clients.sim.domain_shift` (lighting, table, backdrop and camera
degradations no ``domain="same"`` image uses); each image's draw is stored as ``domain_shift`` in
its metadata. The images, labels, masks and metadata of ``domain="same"`` do not change with the option.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from clients.sim._scene import layout_scene
from clients.sim._world import IN_HAND, SimWorld
from clients.sim.camera import CameraSpec
from clients.sim.domain_shift import SHIFT_STREAM, DomainShiftConfig, ShiftParams, apply_shift, sample_shift
from clients.sim.nuisance import NuisanceConfig, occluder_between, sample_nuisance, swap_nuisance
from clients.sim.renderer import Renderer, RenderResult
from clients.sim.state import AssemblyState, Nuisance, Placement, Prop, SimStateError, check_state

__all__ = ["DatasetConfig", "DatasetSummary", "base_family", "export_dataset", "random_scene"]

SPLITS = ("train", "val", "test")
DOMAINS = ("same", "shifted")


@dataclass(frozen=True)
class DatasetConfig:
    n_images: int = 200
    seed: int = 0
    width: int = 320
    height: int = 240
    split_fracs: tuple[float, float, float] = (0.8, 0.1, 0.1)
    pairs_frac: float = 0.3
    test_confusable_frac: float = 0.7
    min_pixels: int = 30
    max_parts: int = 8
    in_hand_prob: float = 0.2
    occluder_prob: float = 0.3
    jpeg_quality: int = 92
    domain: str = "same"  # "same" (the training renderer settings) or "shifted" (clients.sim.domain_shift)
    shift: DomainShiftConfig = field(default_factory=DomainShiftConfig)

    def __post_init__(self) -> None:
        if self.domain not in DOMAINS:
            raise ValueError(f"domain must be one of {', '.join(DOMAINS)}, not {self.domain!r}")
        if self.shift.jpeg_quality[1] >= self.jpeg_quality:
            raise ValueError("the shifted JPEG quality must stay below the training quality")
        if self.n_images < 1:
            raise ValueError("n_images must be at least 1")
        if any(f < 0 for f in self.split_fracs) or not math.isclose(sum(self.split_fracs), 1.0, abs_tol=1e-6):
            raise ValueError("split_fracs must be non-negative and sum to 1")
        for name in ("pairs_frac", "test_confusable_frac", "in_hand_prob", "occluder_prob"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1]")
        if not self.max_parts >= 1:
            raise ValueError("max_parts must be at least 1")


@dataclass(frozen=True)
class DatasetSummary:
    out: Path
    images: dict[str, int]
    pairs: dict[str, int]
    labels: int
    class_counts: dict[str, int]


def base_family(world: SimWorld) -> list[str]:
    """The part everything else is assembled into (first step's part) and its twins."""
    first = world.kb.step_order()[0]
    base: str | None = None
    for cid in world.kb.step(first).claims:
        base = world.kb.claim(cid).entities.get("part")
        if base is not None:
            break
    if base is None:
        return []
    return [base, *world.twins(base)]


def _random_camera(world: SimWorld, rng: np.random.Generator) -> CameraSpec:
    look = np.asarray(world.spec.look_at, dtype=float)
    fov = float(rng.uniform(34.0, 50.0))
    if rng.random() < 0.5:
        return CameraSpec.orbit(
            float(rng.uniform(-75, 75)), float(rng.uniform(22, 72)), float(rng.uniform(0.28, 0.62)),
            target=tuple(look + rng.uniform(-0.03, 0.03, size=3) * (1, 1, 0.3)), fov_deg=fov,
        )  # fmt: skip
    eye = (float(rng.uniform(-0.22, 0.22)), float(rng.uniform(-0.5, -0.22)), float(rng.uniform(0.28, 0.55)))
    target = look + rng.uniform(-0.09, 0.09, size=3) * (1, 1, 0.2)
    roll = math.radians(float(rng.uniform(-8, 8)))
    up = (math.sin(roll), 0.0, math.cos(roll))
    return CameraSpec.look_at(eye, tuple(target), up=up, fov_deg=fov)


def _held_placement(camera: CameraSpec, rng: np.random.Generator) -> tuple[Placement, Prop]:
    """A pose in front of the camera for a held part, and the hand holding it from below."""
    r = camera.rotation()
    eye = np.asarray(camera.eye, dtype=float)
    at = (
        eye
        + r[:, 2] * rng.uniform(0.2, 0.3)
        + r[:, 0] * rng.uniform(-0.05, 0.05)
        + r[:, 1] * rng.uniform(0.0, 0.05)
    )
    rpy = (float(rng.uniform(-60, 60)), float(rng.uniform(-60, 60)), float(rng.uniform(0, 360)))
    hand_at = at - np.array([0.0, 0.0, 0.03]) + r[:, 0] * 0.01
    hand = Prop(kind="hand", variant=int(rng.integers(3)), xyz=tuple(float(v) for v in hand_at),
                rpy_deg=(0.0, 0.0, float(rng.uniform(0, 360))))  # fmt: skip
    return Placement(xyz=tuple(float(v) for v in at), rpy_deg=rpy), hand  # type: ignore[arg-type]


def random_scene(
    world: SimWorld, rng: np.random.Generator, cfg: DatasetConfig = DatasetConfig()
) -> tuple[AssemblyState, CameraSpec, Nuisance]:
    """A random detector scene: state, camera and nuisance (occluders included)."""
    ids = list(world.part_ids)
    k = int(rng.integers(1, min(cfg.max_parts, len(ids)) + 1))
    chosen = [ids[i] for i in rng.permutation(len(ids))[:k]]
    base = set(base_family(world))
    state = AssemblyState()
    camera = _random_camera(world, rng)
    extra_props: list[Prop] = []
    base_placed = False
    for part in sorted(chosen, key=lambda p: (p not in base, ids.index(p))):
        states = world.states(part)
        if part in base and not base_placed and rng.random() < 0.85:
            options = [s for s in states if world.spec.parts[part].states[s].frame == "workpiece"]
        else:
            options = [s for s in states if world.spec.parts[part].states[s].frame == "table" or base_placed]
            options = [options[i] for i in rng.permutation(len(options))] if options else []
        if not extra_props and part not in base and rng.random() < cfg.in_hand_prob:
            placement, hand = _held_placement(camera, rng)
            state = state.with_part(part, IN_HAND, held=placement)
            extra_props.append(hand)
            continue
        for st in options:
            trial = state.with_part(part, st)
            try:
                check_state(world, trial)
            except SimStateError:
                continue
            state = trial
            if part in base and world.spec.parts[part].states[st].frame == "workpiece":
                base_placed = True
            break
    if not state.present():  # always show something
        part = chosen[0]
        st = world.states(part)[0]
        state = state.with_part(part, st)
    nz = sample_nuisance(world, state, rng, NuisanceConfig(), props=extra_props)
    if rng.random() < cfg.occluder_prob:
        layout = layout_scene(world, state, nz)
        parts = sorted(layout.parts)
        centre = layout.parts[parts[int(rng.integers(len(parts)))]][:3, 3]
        kind = "hand" if rng.random() < 0.6 else "tool"
        occ = occluder_between(centre, camera.eye, rng, kind=kind, fraction=(0.3, 0.6))
        nz = nz.model_copy(update={"props": [*nz.props, occ]})
    return state, camera, nz


def _labels(
    world: SimWorld, res: RenderResult, min_pixels: int
) -> list[tuple[int, str, tuple[int, int, int, int]]]:
    out = []
    for label, box in res.boxes.items():
        if label in world.spec.parts and res.pixel_counts.get(label, 0) >= min_pixels:
            out.append((world.part_ids.index(label), label, box))
    return sorted(out)


def _write(
    out: Path,
    split: str,
    name: str,
    world: SimWorld,
    res: RenderResult,
    cfg: DatasetConfig,
    pair: dict | None,
    shift: ShiftParams | None = None,
) -> int:
    rgb, quality = res.rgb, cfg.jpeg_quality
    if shift is not None:  # pixels only: the labels below still come from res.seg
        rgb = apply_shift(res.rgb, res.seg, shift, world.spec.table.color, cfg.shift.backdrop_value[1])
        quality = shift.jpeg_quality
    cv2.imwrite(str(out / "images" / split / f"{name}.jpg"), rgb[:, :, ::-1],
                [cv2.IMWRITE_JPEG_QUALITY, quality])  # fmt: skip
    cv2.imwrite(str(out / "masks" / split / f"{name}.png"), res.seg.astype(np.uint16))
    labels = _labels(world, res, cfg.min_pixels)
    w, h = res.rgb.shape[1], res.rgb.shape[0]
    lines = [
        f"{cls} {(b[0] + b[2]) / 2 / w:.6f} {(b[1] + b[3]) / 2 / h:.6f} {(b[2] - b[0]) / w:.6f} {(b[3] - b[1]) / h:.6f}"
        for cls, _, b in labels
    ]
    (out / "labels" / split / f"{name}.txt").write_text("\n".join(lines) + ("\n" if lines else ""))
    instances = []
    for inst, label in sorted(res.instances.items()):
        box = res.boxes.get(label) if res.pixel_counts.get(label, 0) > 0 else None
        class_id = world.part_ids.index(label) if label in world.spec.parts else None
        instances.append({"id": inst, "label": label, "class_id": class_id, "box": list(box) if box else None,
                          "pixels": res.pixel_counts.get(label, 0)})  # fmt: skip
    cam = res.camera
    meta = {
        "instances": instances,
        "camera": {"pose": res.pose.model_dump(), "intrinsics": res.intrinsics.model_dump(), "eye": list(cam.eye),
                   "target": list(cam.target), "fov_deg": cam.fov_deg},
        "state": res.state.model_dump(),
        "nuisance": res.nuisance.model_dump(),
        "pair": pair,
    }  # fmt: skip
    if shift is not None:
        meta["domain_shift"] = shift.model_dump(mode="json")
    (out / "meta" / split / f"{name}.json").write_text(json.dumps(meta))
    return len(labels)


def export_dataset(
    world: SimWorld,
    out: Path,
    cfg: DatasetConfig = DatasetConfig(),
    progress: Callable[[int], None] | None = None,
) -> DatasetSummary:
    """Render ``cfg.n_images`` images into ``out`` (created; existing files are overwritten)."""
    out = Path(out)
    for sub in ("images", "labels", "masks", "meta"):
        for split in SPLITS:
            (out / sub / split).mkdir(parents=True, exist_ok=True)
    counts = dict.fromkeys(SPLITS, 0)
    pair_counts = dict.fromkeys(SPLITS, 0)
    class_counts = dict.fromkeys(world.part_ids, 0)
    n_labels = 0
    pairs_lines: list[str] = []
    made = 0
    scene = 0
    with Renderer(world, cfg.width, cfg.height) as renderer:
        while made < cfg.n_images:
            rng = np.random.default_rng([cfg.seed, scene])
            split = SPLITS[
                int(np.searchsorted(np.cumsum(cfg.split_fracs), rng.random(), side="right").clip(0, 2))
            ]
            state, camera, nz = random_scene(world, rng, cfg)
            shift = None
            if cfg.domain == "shifted":  # own generator: the scene stream stays that of domain "same"
                shift_rng = np.random.default_rng([cfg.seed, scene, SHIFT_STREAM])
                shift = sample_shift(shift_rng, cfg.shift, world.spec.table.color, cfg.width)
                nz = nz.model_copy(update={"light": shift.light})
            want_pair = made + 2 <= cfg.n_images and rng.random() < (
                cfg.test_confusable_frac if split == "test" else cfg.pairs_frac
            )
            res_a = renderer.render(state, camera, nz, claims=())
            pair_part = _pick_pair_part(world, state, res_a, cfg.min_pixels, rng) if want_pair else None
            if pair_part is not None:
                part, twin = pair_part
                state_b = state.swapped(part, twin)
                res_b = renderer.render(state_b, camera, swap_nuisance(nz, part, twin), claims=())
                if res_b.pixel_counts.get(twin, 0) >= cfg.min_pixels:
                    pid = f"p{scene:06d}"
                    slot = _union(res_a.boxes[part], res_b.boxes[twin])
                    for member, res, label, other in (("a", res_a, part, twin), ("b", res_b, twin, part)):
                        info = {"pair_id": pid, "member": member, "slot_label": label,
                                "swapped_from": other, "swapped_to": label}  # fmt: skip
                        n = _write(out, split, f"{pid}_{member}", world, res, cfg, info, shift)
                        n_labels += n
                        for _, lab, _ in _labels(world, res, cfg.min_pixels):
                            class_counts[lab] += 1
                    pairs_lines.append(json.dumps({"pair_id": pid, "split": split, "a": f"{pid}_a", "b": f"{pid}_b",
                                                   "label_a": part, "label_b": twin, "slot_box": list(slot)}))  # fmt: skip
                    counts[split] += 2
                    pair_counts[split] += 1
                    made += 2
                    scene += 1
                    if progress:
                        progress(2)
                    continue
            name = f"s{scene:06d}"
            n_labels += _write(out, split, name, world, res_a, cfg, None, shift)
            for _, lab, _ in _labels(world, res_a, cfg.min_pixels):
                class_counts[lab] += 1
            counts[split] += 1
            made += 1
            scene += 1
            if progress:
                progress(1)
    (out / "pairs.jsonl").write_text("".join(line + "\n" for line in pairs_lines))
    names = "\n".join(f"  {i}: {pid}" for i, pid in enumerate(world.part_ids))
    (out / "data.yaml").write_text(
        f"# {world.name} detector data, rendered by the simulated cell (seed {cfg.seed}, domain {cfg.domain})\n"
        f"path: {out.resolve()}\ntrain: images/train\nval: images/val\ntest: images/test\n"
        f"nc: {len(world.part_ids)}\nnames:\n{names}\n"
    )
    config = {"world": world.name, "task": world.kb.task, **asdict(cfg)}
    if cfg.domain == "same":
        config.pop("shift")
    (out / "config.json").write_text(json.dumps(config, indent=1))
    return DatasetSummary(
        out=out, images=counts, pairs=pair_counts, labels=n_labels, class_counts=class_counts
    )


def _pick_pair_part(
    world: SimWorld, state: AssemblyState, res: RenderResult, min_pixels: int, rng: np.random.Generator
) -> tuple[str, str] | None:
    present = state.present()
    options = []
    for part, st in present.items():
        if res.pixel_counts.get(part, 0) < max(min_pixels, 60):
            continue
        for twin in world.twins(part):
            if twin in present:
                continue
            if st != IN_HAND and st not in world.spec.parts[twin].states:
                continue
            trial = state.swapped(part, twin)
            try:
                check_state(world, trial)
            except SimStateError:
                continue
            options.append((part, twin))
    if not options:
        return None
    return options[int(rng.integers(len(options)))]


def _union(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
