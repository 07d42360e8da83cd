"""Random nuisance for lattice setups, detector data and sessions, drawn from a seeded generator.

Everything here changes the image but never the assembly state: lighting (TinyRenderer light
direction, colour, ambient/diffuse/specular coefficients, shadows on/off), pose jitter (workpiece
xy +-5 mm and yaw +-6 deg; each part's xy within its state's ``jitter_m``; gears spin freely about
their axis when the state says ``spin``), shade jitter (+-3 %, well below the 5-15 % shade gap
between confusable twins), distractor objects on the table away from the workpiece, and occluding
hand/tool shapes. ``occluder_between`` puts an occluder on the line of sight from a reveal region
to a camera, which is how lattice setups make the best view genuinely depend on the setup.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from clients.sim._props import prop_variants
from clients.sim._schema import ABSENT
from clients.sim._transforms import matrix_to_rpy_deg
from clients.sim._world import IN_HAND, SimWorld
from clients.sim.state import AssemblyState, Lighting, Nuisance, Placement, Prop

__all__ = [
    "TRAINING_LIGHTING",
    "LightingRanges",
    "NuisanceConfig",
    "cast_color",
    "frame_facing",
    "occluder_between",
    "sample_distractors",
    "sample_lighting",
    "sample_nuisance",
    "swap_nuisance",
]


@dataclass(frozen=True)
class NuisanceConfig:
    workpiece_xy_m: float = 0.005
    workpiece_yaw_deg: float = 6.0
    shade: float = 0.03
    max_distractors: int = 4
    shadows_prob: float = 0.7
    keep_out_xy: tuple[float, float] = (0.11, 0.08)  # distractors stay outside this half-extent box

    def __post_init__(self) -> None:
        if self.max_distractors < 0 or self.shade < 0 or self.workpiece_xy_m < 0:
            raise ValueError("nuisance magnitudes must be non-negative")


@dataclass(frozen=True)
class LightingRanges:
    """Uniform ranges of the lighting draw; the defaults are every image's range outside a domain shift.

    ``cast`` is the warm (+) / cool (-) colour cast: the light colour is ``(1, 1, 1 - c)`` for
    ``c >= 0`` and ``(1 + c, 1, 1)`` for ``c < 0``, so ``|c|`` is the drop of one channel.
    """

    elevation_deg: tuple[float, float] = (25.0, 85.0)
    cast: tuple[float, float] = (-0.08, 0.08)
    ambient: tuple[float, float] = (0.35, 0.6)
    diffuse: tuple[float, float] = (0.3, 0.6)
    specular: tuple[float, float] = (0.05, 0.45)

    def __post_init__(self) -> None:
        for name in ("elevation_deg", "cast", "ambient", "diffuse", "specular"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"lighting range {name} is empty: {lo} > {hi}")


TRAINING_LIGHTING = LightingRanges()


def cast_color(cast: float) -> tuple[float, float, float]:
    """The light colour of a colour cast (see :class:`LightingRanges`)."""
    return (min(1.0, 1.0 + cast), 1.0, min(1.0, 1.0 - cast))


def sample_lighting(
    rng: np.random.Generator, shadows_prob: float = 0.7, ranges: LightingRanges = TRAINING_LIGHTING
) -> Lighting:
    az = rng.uniform(0, 2 * math.pi)
    el = rng.uniform(math.radians(ranges.elevation_deg[0]), math.radians(ranges.elevation_deg[1]))
    warm = rng.uniform(*ranges.cast)
    return Lighting(
        direction=(math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)),
        color=cast_color(warm),
        ambient=float(rng.uniform(*ranges.ambient)),
        diffuse=float(rng.uniform(*ranges.diffuse)),
        specular=float(rng.uniform(*ranges.specular)),
        shadows=bool(rng.random() < shadows_prob),
    )


def _table_spots(world: SimWorld, state: AssemblyState) -> list[tuple[float, float]]:
    spots = []
    for part, st in state.parts.items():
        if st in (ABSENT, IN_HAND):
            continue
        ps = world.spec.parts[part].states[st]
        if ps.frame == "table":
            spots.append((ps.xyz[0], ps.xyz[1]))
    return spots


def sample_distractors(
    world: SimWorld,
    state: AssemblyState,
    rng: np.random.Generator,
    n: int,
    cfg: NuisanceConfig = NuisanceConfig(),
) -> list[Prop]:
    """Up to ``n`` distractors on the table, clear of the workpiece and of parts lying there."""
    half_x, half_y = (s / 2 - 0.03 for s in world.spec.table.size[:2])
    taken = _table_spots(world, state)
    out: list[Prop] = []
    for _ in range(n * 10):
        if len(out) >= n:
            break
        x, y = float(rng.uniform(-half_x, half_x)), float(rng.uniform(-half_y, half_y))
        if abs(x) < cfg.keep_out_xy[0] and abs(y) < cfg.keep_out_xy[1]:
            continue
        if any(math.hypot(x - a, y - b) < 0.07 for a, b in taken):
            continue
        taken.append((x, y))
        grey = float(rng.uniform(0.25, 0.85))
        tint = rng.uniform(-0.12, 0.12, size=3)
        out.append(
            Prop(
                kind="distractor",
                variant=int(rng.integers(prop_variants("distractor"))),
                xyz=(x, y, 0.0),
                rpy_deg=(0.0, 0.0, float(rng.uniform(0, 360))),
                color=tuple(float(np.clip(grey + t, 0.05, 1.0)) for t in tint),  # type: ignore[arg-type]
            )
        )
    return out


def sample_nuisance(
    world: SimWorld,
    state: AssemblyState,
    rng: np.random.Generator,
    cfg: NuisanceConfig = NuisanceConfig(),
    *,
    n_distractors: int | None = None,
    props: Sequence[Prop] = (),
) -> Nuisance:
    """Lighting, jitter, shade and distractors for a state (occluders are added by the caller)."""
    light = sample_lighting(rng, cfg.shadows_prob)
    wp = Placement(
        xyz=(
            float(rng.uniform(-1, 1) * cfg.workpiece_xy_m),
            float(rng.uniform(-1, 1) * cfg.workpiece_xy_m),
            0.0,
        ),
        rpy_deg=(0.0, 0.0, float(rng.uniform(-1, 1) * cfg.workpiece_yaw_deg)),
    )
    jitter: dict[str, Placement] = {}
    shade: dict[str, float] = {}
    for part in sorted(state.present()):
        st = state.parts[part]
        spec = world.spec.parts[part].states.get(st)
        j = spec.jitter_m if spec is not None else 0.0
        spin = spec.spin if spec is not None else False
        yaw = float(rng.uniform(0, 360)) if spin else float(rng.uniform(-2.0, 2.0))
        jitter[part] = Placement(
            xyz=(float(rng.uniform(-j, j)), float(rng.uniform(-j, j)), 0.0), rpy_deg=(0.0, 0.0, yaw)
        )
        shade[part] = float(1.0 + rng.uniform(-cfg.shade, cfg.shade))
    k = int(rng.integers(cfg.max_distractors + 1)) if n_distractors is None else n_distractors
    distractors = sample_distractors(world, state, rng, k, cfg)
    return Nuisance(
        light=light, workpiece_jitter=wp, part_jitter=jitter, shade=shade, props=[*props, *distractors]
    )


def frame_facing(direction: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A rotation whose z axis is ``direction`` and whose x axis is random around it."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x0 = np.cross(helper, z)
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(z, x0)
    a = rng.uniform(0, 2 * math.pi)
    x = math.cos(a) * x0 + math.sin(a) * y0
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def occluder_between(
    point: Sequence[float],
    eye: Sequence[float],
    rng: np.random.Generator,
    kind: str = "hand",
    fraction: tuple[float, float] = (0.25, 0.55),
) -> Prop:
    """An occluder on the segment from ``point`` towards ``eye``, facing the line of sight."""
    p = np.asarray(point, dtype=float)
    e = np.asarray(eye, dtype=float)
    t = float(rng.uniform(*fraction))
    at = p + t * (e - p)
    at[2] = max(at[2], 0.03)
    rot = frame_facing(e - p, rng)
    return Prop(
        kind=kind,
        variant=int(rng.integers(prop_variants(kind))),
        xyz=(float(at[0]), float(at[1]), float(at[2])),
        rpy_deg=matrix_to_rpy_deg(rot),
    )


def swap_nuisance(nuisance: Nuisance, part: str, twin: str) -> Nuisance:
    """The same nuisance with ``part``'s jitter and shade carried over to ``twin`` (for swap pairs)."""
    jitter = {(twin if k == part else k): v for k, v in nuisance.part_jitter.items()}
    shade = {(twin if k == part else k): v for k, v in nuisance.shade.items()}
    return nuisance.model_copy(update={"part_jitter": jitter, "shade": shade})
