"""Cost of one view selection against the number of candidate views (Eqs. view_score, decidability),
and of the line-of-sight prediction that precedes it on a robot with a depth camera.

Candidates beyond the reference six-view lattice are drawn uniformly over yaw [-180, 180) and
elevation [5, 85] degrees (seeded); the preferences are the claim-conditioned prior of the shipped
KB (:class:`inspection.preferences.PriorPreferences`), so the figure is the selector's own cost, not
a learned policy's. The first calls per selector fill its per-claim cache and are not timed.

The line-of-sight figure renders the simulated cell from the robot's start view (its RGB-D camera,
a hand placed on the line of sight to another view, seeded) and times
:meth:`inspection.visibility.LineOfSightVisibility.predict` on that depth over the lattice.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from clients.bench.stats import Summary, summarize

__all__ = ["measure_line_of_sight", "measure_selection"]

_WARMUP = 3


def measure_selection(
    sizes: Sequence[int],
    runs: int,
    claim: str = "small_gear_inserted",
    task: str = "gearbox",
    seed: int = 0,
    line_of_sight: bool = False,
) -> dict[str, Summary]:
    """``{str(candidates): {p50, p95, n}}`` of ``ViewSelector.select`` in milliseconds; with
    ``line_of_sight`` each request carries a random visible share per candidate (the extension's
    readable share and geometry-conditioned policy run too)."""
    from inspection.preferences import PriorPreferences
    from inspection.selection import CandidateViews, SelectionRequest, ViewSelector
    from kb import load_kb, shipped_task
    from protocols import LatticeSpec

    kb = load_kb(shipped_task(task))
    rng = np.random.default_rng(seed)
    prefs = PriorPreferences(kb)
    roles = kb.claim(claim).roles()
    out: dict[str, Summary] = {}
    for size in sizes:
        if size == 6:
            candidates = LatticeSpec.grid()
            where: dict[str, object] = {"current_view": "V0"}
        else:
            candidates = CandidateViews(
                tuple(f"c{i}" for i in range(size)), rng.uniform(-180, 180, size), rng.uniform(5, 85, size)
            )
            where = {"current_yaw_deg": 0.0, "current_elevation_deg": 30.0}
        selector = ViewSelector(kb, prefs, candidates)
        times: list[float] = []
        for i in range(runs + _WARMUP):
            scores = {q: float(x) for q, x in zip(roles, rng.uniform(0, 0.6, len(roles)), strict=True)}
            sight: dict[str, object] = {}
            if line_of_sight:
                sight = {
                    "view_visibility": rng.uniform(0, 1, size),
                    "current_visibility": float(rng.uniform(0.3, 1)),
                }
            req = SelectionRequest(
                claim=claim, role_scores=scores, family="spatial_relation", **where, **sight
            )
            t0 = time.perf_counter()
            selector.select(req)
            if i >= _WARMUP:
                times.append((time.perf_counter() - t0) * 1000)
        out[str(size)] = summarize(times)
    return out


def measure_line_of_sight(runs: int, seed: int = 0, claim: str = "small_gear_inserted") -> Summary:
    """``{p50, p95, n}`` of one line-of-sight prediction (robot depth -> every lattice view), in ms."""
    from clients.sim import load_world
    from clients.sim.lattice import LatticeConfig, draw_setup_state
    from clients.sim.nuisance import occluder_between
    from clients.sim.robot import SimRobot, sim_lattice_spec
    from clients.sim.state import Nuisance
    from inspection.visibility import LineOfSightVisibility

    world = load_world()
    rng = np.random.default_rng(seed)
    step = world.kb.step_of_claim(claim)
    assert step is not None
    state, _ = draw_setup_state(world, step.id, claim, LatticeConfig(), rng)
    views = sim_lattice_spec(world).views
    blocked = views[int(rng.integers(1, len(views)))]
    assert blocked.pose is not None
    hand = occluder_between(world.spec.look_at, blocked.pose.position, rng, fraction=(0.3, 0.3))
    robot = SimRobot(world, state, Nuisance(props=[hand]))
    try:
        here = robot.observe()
    finally:
        robot.close()
    intr = here.camera.intrinsics
    assert here.depth is not None and intr is not None
    region = (intr.width * 0.35, intr.height * 0.35, intr.width * 0.65, intr.height * 0.65)
    los = LineOfSightVisibility(robot.lattice)
    times: list[float] = []
    for i in range(runs + _WARMUP):
        t0 = time.perf_counter()
        los.predict(here.depth, here.camera, region)
        if i >= _WARMUP:
            times.append((time.perf_counter() - t0) * 1000)
    return summarize(times)
