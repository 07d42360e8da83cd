"""Robot lattice setups: random assembly states rendered from a fixed lattice of robot poses, graded.

Like the paper's gearbox inspection set (60 setups, 22 of them at steps 2-4), each setup is
assigned a step; ``eval_fraction`` of the setups (default 22/60) get one of the later steps in
round-robin order, the rest the first step, shuffled by the seed. The claim under inspection is the
assigned step's claim. Earlier steps are completed (their parts in a supported state), the step's
own part is drawn so that the claim is supported (``supported_prob``) or contradicted (a
contradicting state from the world file or, with ``twin_prob``, the confusable twin in the slot),
and later parts lie on the table or are absent. Whether the claim is *decidable* is left to the
views: that is what the grades measure.

Nuisance per setup: lighting, jitter, shade, distractors and 0..``max_occluders`` hand/tool shapes,
each placed on the line of sight between a reveal region of the inspected claim and a randomly
chosen lattice view, so the best view depends on the setup. For evaluated setups the nuisance is
re-drawn (``max_redraws`` times, then the state too) until at least one view is grade 2, as in the
paper where every evaluated setup has a grade-2 view; the number of re-draws is recorded.

Every view gets a grade per claim (``clients.sim.grading``) and the role visibility behind it.
The *best view* of a setup is the one with the highest grade for the inspected claim, ties broken
by the mean role strength (unclipped coverage / required, capped at 3: how comfortably the view
shows each role) and then by view order.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from clients.sim._scene import layout_scene
from clients.sim._world import SimWorld
from clients.sim.camera import CameraSpec, orbit_angles
from clients.sim.grading import GradingConfig, grade_claim
from clients.sim.nuisance import NuisanceConfig, occluder_between, sample_nuisance
from clients.sim.renderer import Renderer, RenderResult
from clients.sim.state import AssemblyState, Nuisance, SimStateError, check_state
from protocols.geometry import encode_depth

__all__ = [
    "LatticeConfig",
    "LatticeResult",
    "LatticeView",
    "SetupResult",
    "assign_steps",
    "depth_path",
    "draw_setup_state",
    "lattice_views",
    "run_lattice",
]


@dataclass(frozen=True)
class LatticeView:
    id: str
    yaw_deg: float
    elevation_deg: float
    distance_m: float


@dataclass(frozen=True)
class LatticeConfig:
    n_setups: int = 60
    seed: int = 0
    yaw_deg: tuple[float, ...] = (-45.0, 0.0, 45.0)
    elevation_deg: tuple[float, ...] = (30.0, 60.0)
    distance_m: float = 0.45
    width: int = 320
    height: int = 240
    eval_fraction: float = 22 / 60
    supported_prob: float = 0.5
    twin_prob: float = 0.25
    later_on_table_prob: float = 0.5
    twin_on_table_prob: float = 0.25
    max_occluders: int = 2
    min_occluders: int = 0
    occluder_fraction: tuple[float, float] = (0.12, 0.35)  # where on the region-to-camera segment
    required_scale: float = 1.0  # > 1 tightens every reveal region (the hard lattice)
    max_redraws: int = 30
    jpeg_quality: int = 92
    save_masks: bool = False
    grading: GradingConfig = field(default_factory=GradingConfig)

    def __post_init__(self) -> None:
        if self.n_setups < 1:
            raise ValueError("n_setups must be at least 1")
        if not self.yaw_deg or not self.elevation_deg:
            raise ValueError("the lattice needs at least one yaw and one elevation")
        if any(not -89.0 <= e <= 89.0 for e in self.elevation_deg):
            raise ValueError("lattice elevations must lie in [-89, 89] degrees")
        if self.distance_m <= 0:
            raise ValueError("distance_m must be positive")
        for name in (
            "eval_fraction",
            "supported_prob",
            "twin_prob",
            "later_on_table_prob",
            "twin_on_table_prob",
        ):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1]")
        if self.max_occluders < 0 or self.max_redraws < 0:
            raise ValueError("max_occluders and max_redraws must be non-negative")
        if not 0 <= self.min_occluders <= self.max_occluders:
            raise ValueError("need 0 <= min_occluders <= max_occluders")
        if not 0.0 < self.occluder_fraction[0] <= self.occluder_fraction[1] < 1.0:
            raise ValueError("occluder_fraction must be 0 < lo <= hi < 1")
        if self.required_scale < 1.0:
            raise ValueError("required_scale must be at least 1")

    @classmethod
    def hard(cls, world: SimWorld, **overrides: object) -> LatticeConfig:
        """The world file's hard-lattice setting (``lattice.hard``), with overrides on top."""
        hard = world.spec.lattice.hard
        base = {} if hard is None else hard.model_dump()
        if "occluder_fraction" in base:
            base["occluder_fraction"] = tuple(base["occluder_fraction"])
        return cls(**(base | overrides))  # type: ignore[arg-type]


def lattice_views(cfg: LatticeConfig) -> list[LatticeView]:
    """Views V0.. ordered elevation-major, yaw-minor (reference lattice: V0-V2 at 30 deg, V3-V5 at 60)."""
    out = []
    for el in cfg.elevation_deg:
        for yaw in cfg.yaw_deg:
            out.append(LatticeView(f"V{len(out)}", float(yaw), float(el), cfg.distance_m))
    return out


@dataclass
class SetupResult:
    index: int
    step: str
    claim: str
    outcome: str  # supported | contradicted (ground truth of the inspected claim)
    state: AssemblyState
    nuisance: Nuisance
    redraws: int
    grades: list[dict[str, int]]  # per view: claim -> grade
    visibility: list[dict[str, dict[str, float]]]  # per view: claim -> role -> visibility
    scores: list[float]  # per view: mean role strength of the inspected claim (tie-break)
    object_angles: list[tuple[float, float, float]]  # per view: object-relative azimuth, elevation, distance
    images: list[str]
    evaluated: bool

    @property
    def claim_grades(self) -> list[int]:
        return [g[self.claim] for g in self.grades]

    @property
    def best_view(self) -> int:
        grades = self.claim_grades
        return max(range(len(grades)), key=lambda k: (grades[k], self.scores[k], -k))


@dataclass
class LatticeResult:
    config: LatticeConfig
    views: list[LatticeView]
    setups: list[SetupResult]
    failed_grade2: list[int]  # evaluated setups that never reached a grade-2 view
    render_ms: list[float] = field(default_factory=list)  # wall time of every render (incl. visibility)


def assign_steps(world: SimWorld, cfg: LatticeConfig, rng: np.random.Generator) -> list[str]:
    order = world.kb.step_order()
    first, later = order[0], order[1:]
    n_eval = round(cfg.n_setups * cfg.eval_fraction) if later else 0
    steps = [later[i % len(later)] for i in range(n_eval)] + [first] * (cfg.n_setups - n_eval)
    return [steps[i] for i in rng.permutation(len(steps))]


def _step_claim(world: SimWorld, step: str, rng: np.random.Generator) -> str:
    claims = [c for c in world.kb.step(step).claims if c in world.spec.claims]
    return claims[int(rng.integers(len(claims)))]


def draw_setup_state(
    world: SimWorld, step: str, claim: str, cfg: LatticeConfig, rng: np.random.Generator
) -> tuple[AssemblyState, str]:
    """An assembly state at ``step`` with the inspected claim supported or contradicted."""
    order = world.kb.step_order()
    idx = order.index(step)
    state = AssemblyState()
    for prev in order[:idx]:
        for cid in world.kb.step(prev).claims:
            if cid not in world.spec.claims:
                continue
            part = world.claim_part(cid)
            assert part is not None
            state = state.with_part(part, world.spec.claims[cid].sample.supported[0])
    part = world.claim_part(claim)
    assert part is not None
    sample = world.spec.claims[claim].sample
    supported = rng.random() < cfg.supported_prob
    outcome = "supported"
    if supported:
        state = state.with_part(part, sample.supported[int(rng.integers(len(sample.supported)))])
    else:
        outcome = "contradicted"
        options: list[AssemblyState] = []
        twins = world.twins(part)
        if sample.twin_state is not None and twins and rng.random() < cfg.twin_prob:
            options = [state.with_part(twins[int(rng.integers(len(twins)))], sample.twin_state)]
        for st in [sample.contradicted[i] for i in rng.permutation(len(sample.contradicted))]:
            options.append(state.with_part(part, st))
        state = next((s for s in options if _feasible(world, s)), state)
    # later steps' parts: on the table or absent; unused twins sometimes lie on the table
    for later in order[idx + 1 :]:
        for cid in world.kb.step(later).claims:
            lp = world.claim_part(cid)
            if lp is not None and "on_table" in world.states(lp) and rng.random() < cfg.later_on_table_prob:
                trial = state.with_part(lp, "on_table")
                if _feasible(world, trial):
                    state = trial
    for pid in world.part_ids:
        if pid in state.present() or "on_table" not in world.states(pid):
            continue
        if any(t in state.present() for t in world.twins(pid)) and rng.random() < cfg.twin_on_table_prob:
            trial = state.with_part(pid, "on_table")
            if _feasible(world, trial):
                state = trial
    if outcome == "supported" and not _holds(world, claim, state):  # pragma: no cover - world file error
        raise SimStateError(f"supported sample of {claim!r} does not satisfy its 'holds' condition")
    return state, ("supported" if _holds(world, claim, state) else "contradicted")


def _feasible(world: SimWorld, state: AssemblyState) -> bool:
    try:
        check_state(world, state)
    except SimStateError:
        return False
    return True


def _holds(world: SimWorld, claim: str, state: AssemblyState) -> bool:
    return world.claim_holds(claim, state.parts)


def _occluders(
    world: SimWorld, renderer: Renderer, claim: str, state: AssemblyState, nz: Nuisance,
    cams: Sequence[CameraSpec], cfg: LatticeConfig, rng: np.random.Generator,
) -> Nuisance:  # fmt: skip
    k = int(rng.integers(cfg.min_occluders, cfg.max_occluders + 1))
    if k == 0:
        return nz
    layout = layout_scene(world, state, nz)
    regions = renderer.scorer.active_regions(claim, layout)
    if not regions:
        return nz
    props = list(nz.props)
    for _ in range(k):
        _, owner, name = regions[int(rng.integers(len(regions)))]
        pts = renderer.scorer.world_points(owner, name, layout)
        centre = pts.mean(axis=0)
        cam = cams[int(rng.integers(len(cams)))]
        kind = "hand" if rng.random() < 0.65 else "tool"
        props.append(occluder_between(centre, cam.eye, rng, kind=kind, fraction=cfg.occluder_fraction))
    return nz.model_copy(update={"props": props})


def run_lattice(
    world: SimWorld,
    out: Path | None,
    cfg: LatticeConfig = LatticeConfig(),
    progress: Callable[[int], None] | None = None,
) -> LatticeResult:
    """Render and grade every setup; with ``out`` write images and ``lattice.json``.

    The human summary (``summary.md``) is :func:`clients.sim.lattice_report.write_summary`'s job:
    the report reads results, so the renderer must not import it back."""
    views = lattice_views(cfg)
    look = world.spec.look_at
    fov = world.spec.camera.fov_deg
    cams = [
        CameraSpec.orbit(v.yaw_deg, v.elevation_deg, v.distance_m, target=look, fov_deg=fov) for v in views
    ]
    steps = assign_steps(world, cfg, np.random.default_rng([cfg.seed, 1 << 20]))
    first_step = world.kb.step_order()[0]
    setups: list[SetupResult] = []
    failed: list[int] = []
    render_ms: list[float] = []
    if out is not None:
        (out / "images").mkdir(parents=True, exist_ok=True)
    with Renderer(world, cfg.width, cfg.height) as renderer:
        for i, step in enumerate(steps):
            rng = np.random.default_rng([cfg.seed, i])
            claim = _step_claim(world, step, rng)
            evaluated = step != first_step
            redraws = 0
            while True:
                if redraws == 0 or redraws % max(1, cfg.max_redraws // 3) == 0:
                    state, outcome = draw_setup_state(world, step, claim, cfg, rng)
                nz = sample_nuisance(world, state, rng, NuisanceConfig())
                nz = _occluders(world, renderer, claim, state, nz, cams, cfg, rng)
                results = []
                for cam in cams:
                    t0 = time.perf_counter()
                    results.append(renderer.render(state, cam, nz))
                    render_ms.append(1000 * (time.perf_counter() - t0))
                visibility = [_tightened(r, cfg.required_scale) for r in results]
                grades = [{c: grade_claim(world.kb.claim(c), vis[c], cfg.grading).grade
                           for c in vis} for vis in visibility]  # fmt: skip
                if not evaluated or any(g[claim] == 2 for g in grades) or redraws >= cfg.max_redraws:
                    break
                redraws += 1
            if evaluated and not any(g[claim] == 2 for g in grades):
                failed.append(i)
            images = _save(out, i, views, results, cfg)
            inv = np.linalg.inv(results[0].layout.workpiece)
            centre = results[0].layout.look_at_world(look)
            setups.append(
                SetupResult(
                    index=i, step=step, claim=claim, outcome=outcome, state=state, nuisance=nz, redraws=redraws,
                    grades=grades, visibility=visibility,
                    scores=[view_score(world, claim, r) for r in results],
                    object_angles=[orbit_angles(c.eye, centre, inv) for c in cams], images=images, evaluated=evaluated,
                )
            )  # fmt: skip
            if progress:
                progress(1)
    result = LatticeResult(config=cfg, views=views, setups=setups, failed_grade2=failed, render_ms=render_ms)
    if out is not None:
        (out / "lattice.json").write_text(
            json.dumps(lattice_json(world, result, cams, renderer_size=(cfg.width, cfg.height)), indent=1)
        )
    return result


def _tightened(res: RenderResult, scale: float) -> dict[str, dict[str, float]]:
    """Role visibility with every region's required fraction multiplied by ``scale`` (clipped to 1)."""
    if scale == 1.0:
        return res.role_visibility
    return {c: {r: min(1.0, v / scale) for r, v in rs.items()} for c, rs in res.role_strength.items()}


def _save(
    out: Path | None, i: int, views: list[LatticeView], results: list[RenderResult], cfg: LatticeConfig
) -> list[str]:
    names = []
    for v, r in zip(views, results, strict=True):
        rel = f"images/setup_{i:03d}/{v.id}.jpg"
        names.append(rel)
        if out is None:
            continue
        (out / "images" / f"setup_{i:03d}").mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(out / rel), r.rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, cfg.jpeg_quality])
        # the robot camera's depth (uint16 mm, 0 = no return): the current view's geometry for the
        # selector's line-of-sight prediction; never read for a candidate view
        cv2.imwrite(str(out / depth_path(rel)), encode_depth(r.depth, max_depth_m=0.99 * r.camera.far_m))
        if cfg.save_masks:
            cv2.imwrite(str(out / rel.replace(".jpg", "_seg.png")), r.seg.astype(np.uint16))
    return names


def depth_path(image: str) -> str:
    """Where a lattice image's depth map lies (beside the JPEG)."""
    return image.replace(".jpg", "_depth.png")


def lattice_json(
    world: SimWorld, result: LatticeResult, cams: list[CameraSpec], renderer_size: tuple[int, int]
) -> dict:
    cfg = result.config
    w, h = renderer_size
    views = []
    for v, cam in zip(result.views, cams, strict=True):
        views.append({**asdict(v), "pose": cam.pose().model_dump(), "eye": list(cam.eye), "target": list(cam.target),
                      "intrinsics": cam.intrinsics(w, h).model_dump(), "fov_deg": cam.fov_deg})  # fmt: skip
    setups = []
    for s in result.setups:
        setups.append({
            "index": s.index, "id": f"setup_{s.index:03d}", "step": s.step, "claim": s.claim, "outcome": s.outcome,
            "evaluated": s.evaluated, "state": s.state.model_dump(), "nuisance": s.nuisance.model_dump(),
            "redraws": s.redraws, "best_view": result.views[s.best_view].id,
            "grade2_views": [result.views[k].id for k, g in enumerate(s.claim_grades) if g == 2],
            "views": [
                {"view": v.id, "image": s.images[k], "grades": s.grades[k], "grade": s.claim_grades[k],
                 "score": round(s.scores[k], 4),
                 "role_visibility": {c: {r: round(x, 4) for r, x in rv.items()} for c, rv in s.visibility[k].items()},
                 "object_azimuth_deg": round(s.object_angles[k][0], 3),
                 "object_elevation_deg": round(s.object_angles[k][1], 3),
                 "object_distance_m": round(s.object_angles[k][2], 4)}
                for k, v in enumerate(result.views)
            ],
        })  # fmt: skip
    return {
        "world": world.name,
        "task": world.kb.task,
        "seed": cfg.seed,
        "n_setups": cfg.n_setups,
        "config": {k: v for k, v in asdict(cfg).items() if k != "grading"},
        "grading": {
            "visible_at": cfg.grading.visible_at,
            "rule": "grade 2: every clause has a visible role; 1: some role visible; 0: none",
        },
        "views": views,
        "failed_grade2": result.failed_grade2,
        "setups": setups,
    }


def view_score(world: SimWorld, claim: str, res: RenderResult, cap: float = 3.0) -> float:
    """Tie-break between views of equal grade: mean unclipped role strength, capped at ``cap``."""
    roles = world.kb.claim(claim).roles()
    strength = res.role_strength[claim]
    return sum(min(cap, strength.get(r, 0.0)) for r in roles) / max(1, len(roles))


def mean(values: Sequence[float]) -> float:
    return float(sum(values) / len(values)) if values else math.nan
