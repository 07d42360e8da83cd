"""The simulated gearbox cell (DESIGN.md §7): a world file, a pybullet renderer and ground truth.

``load_world`` reads a world file (``clients/sim/worlds/*.yaml``) matched against its task KB;
``Renderer`` renders an ``AssemblyState`` from a ``CameraSpec`` with optional ``Nuisance`` into a
``RenderResult`` (RGB, depth, instance segmentation, boxes, pose, intrinsics and per-claim role
visibility); ``grade_claim`` turns role visibility into the 0/1/2 view grades of the paper.
"""

from clients.sim._world import (
    IN_HAND,
    SimWorld,
    WorldError,
    WorldValidationError,
    default_world_path,
    load_world,
)
from clients.sim.camera import CameraSpec, intrinsics_for, orbit_angles
from clients.sim.dataset import DatasetConfig, DatasetSummary, export_dataset
from clients.sim.grading import VISIBLE_AT, ClaimGrade, GradingConfig, grade_claim, observable_state
from clients.sim.lattice import LatticeConfig, LatticeResult, lattice_views, run_lattice
from clients.sim.renderer import FIXTURE_ID, PROP_ID_BASE, Renderer, RenderResult
from clients.sim.scenarios import Scenario, load_scenarios, random_scenario
from clients.sim.session import (
    SessionConfig,
    SessionSummary,
    UnknownScenarioError,
    ensure_session,
    export_session,
    render_session,
)
from clients.sim.state import (
    AssemblyState,
    Lighting,
    Nuisance,
    Placement,
    Prop,
    SimStateError,
    check_state,
)

__all__ = [
    "FIXTURE_ID",
    "IN_HAND",
    "PROP_ID_BASE",
    "VISIBLE_AT",
    "AssemblyState",
    "CameraSpec",
    "ClaimGrade",
    "DatasetConfig",
    "DatasetSummary",
    "GradingConfig",
    "LatticeConfig",
    "LatticeResult",
    "Lighting",
    "Nuisance",
    "Placement",
    "Prop",
    "RenderResult",
    "Renderer",
    "Scenario",
    "SessionConfig",
    "SessionSummary",
    "SimStateError",
    "SimWorld",
    "UnknownScenarioError",
    "WorldError",
    "WorldValidationError",
    "check_state",
    "default_world_path",
    "ensure_session",
    "export_dataset",
    "export_session",
    "grade_claim",
    "intrinsics_for",
    "lattice_views",
    "load_scenarios",
    "load_world",
    "observable_state",
    "orbit_angles",
    "random_scenario",
    "render_session",
    "run_lattice",
]
