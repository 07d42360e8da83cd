"""The worker feeds the selector each view's line of sight from the robot's depth (simulated cell).

The deficit says where the claim sits in its camera's frame; the simulated robot is an RGB-D
camera. Without depth, region or posed camera the worker selects as before (F_kq = 1).
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np
import pytest

from clients.sim import load_world
from clients.sim.lattice import LatticeConfig, draw_setup_state
from clients.sim.nuisance import occluder_between
from clients.sim.robot import SimRobot
from clients.sim.state import Nuisance
from inspection.preferences import PriorPreferences
from inspection.worker import InspectionWorker, WorkerConfig
from protocols import ClaimDeficit, EvidenceSummary
from protocols.transport import Endpoint, MemoryNetwork

CLAIM = "small_gear_inserted"


@pytest.fixture(scope="module")
def cell():
    world = load_world()
    step = world.kb.step_of_claim(CLAIM)
    assert step is not None
    state, _ = draw_setup_state(world, step.id, CLAIM, LatticeConfig(), np.random.default_rng(3))
    robot = SimRobot(world, state, robot_id="arm1", start_view="V0")
    worker = InspectionWorker(
        world.kb, PriorPreferences(world.kb), robot, Endpoint(MemoryNetwork().transport(), service_id="arm1"),
        WorkerConfig(site="cell3", robot_id="arm1"),
    )  # fmt: skip
    yield world, robot, worker, state
    worker.close()
    robot.close()


def _deficit(camera, region) -> ClaimDeficit:
    return ClaimDeficit(
        task="gearbox", session="s1", claim=CLAIM, missing_roles={"insertion": 0.7, "slot_relation": 0.9},
        role_scores={"insertion": 0.2, "slot_relation": 0.06}, counterfactual_family="spatial_relation",
        camera=camera, prerequisites_verified=True, evidence=EvidenceSummary(region=region),
        created_ns=time.time_ns(),
    )  # fmt: skip


def test_the_robots_depth_gives_each_view_a_line_of_sight(cell) -> None:
    _, robot, worker, _ = cell
    here = robot.observe()
    assert here.depth is not None and here.depth.shape == (LatticeConfig().height, LatticeConfig().width)
    assert np.isnan(here.depth).any() and np.nanmin(here.depth) > 0.1  # background: no return
    intr = here.camera.intrinsics
    assert intr is not None
    middle = (intr.width * 0.35, intr.height * 0.35, intr.width * 0.65, intr.height * 0.65)  # the workpiece
    req = worker.request_for(_deficit(here.camera, middle), here)
    assert req.view_visibility is not None and req.view_visibility.shape == (len(robot.lattice.views),)
    assert req.view_visibility.min() >= 0.0 and req.view_visibility.max() <= 1.0
    assert req.current_visibility is not None and req.current_visibility > 0.5


class TowardsRight(PriorPreferences):
    """A learned 'move right' for every role: from V0 that is V1."""

    def action_policy(self, claim: str, role: str) -> Mapping[str, float]:
        return {"right": 1.0}


def test_a_hand_on_the_preferred_views_line_of_sight_sends_the_robot_elsewhere(cell) -> None:
    world, robot, _, state = cell
    look, eye = world.spec.look_at, robot.lattice.view("V1").pose.position
    hand = Nuisance(props=[occluder_between(look, eye, np.random.default_rng(0), fraction=(0.3, 0.3))])
    hidden = SimRobot(world, state, hand, robot_id="arm2", start_view="V0")
    worker = InspectionWorker(
        world.kb, TowardsRight(world.kb), hidden, Endpoint(MemoryNetwork().transport(), service_id="arm2"),
        WorkerConfig(site="cell3", robot_id="arm2"),
    )  # fmt: skip
    try:
        here = hidden.observe()
        intr = here.camera.intrinsics
        assert intr is not None
        middle = (intr.width * 0.35, intr.height * 0.35, intr.width * 0.65, intr.height * 0.65)
        deficit = _deficit(here.camera, middle)
        req = worker.request_for(deficit, here)
        assert req.view_visibility is not None
        sight = dict(zip(hidden.lattice.ids, req.view_visibility, strict=True))
        assert sight["V1"] < 0.6 and sight["V0"] > 0.8 and sight["V3"] > 0.8, sight
        blind = worker.request_for(deficit.model_copy(update={"evidence": EvidenceSummary()}), here)
        assert worker.selector.select(blind).view_id == "V1"  # the learned direction alone
        chosen = worker.selector.select(req)
        assert chosen.action == "acquire" and chosen.view_id not in ("V1", "V4"), chosen  # both blocked
    finally:
        worker.close()
        hidden.close()


def test_without_depth_region_or_posed_camera_the_worker_selects_blind(cell) -> None:
    _, robot, worker, _ = cell
    here = robot.observe()
    intr = here.camera.intrinsics
    assert intr is not None
    middle = (intr.width * 0.35, intr.height * 0.35, intr.width * 0.65, intr.height * 0.65)
    blind = [
        (_deficit(here.camera, None), here),  # the deficit says nothing of where the claim sits
        (_deficit(here.camera, middle), type(here)(jpeg=here.jpeg, camera=here.camera)),  # no depth
        (_deficit(here.camera.model_copy(update={"pose": None}), middle), here),  # region camera unposed
    ]
    for deficit, obs in blind:
        req = worker.request_for(deficit, obs)
        assert req.view_visibility is None and req.current_visibility is None
