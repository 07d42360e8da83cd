"""The simulated cell as a robot: renders the workpiece from the lattice pose it is driven to.

Implements :class:`inspection.robots.RobotAdapter`. The cell holds the assembly state (and the
nuisance: lighting, jitter, occluders) of the workpiece it inspects; ``set_scene`` changes it (the
operator kept working). ``observe`` renders the current view; ``move_to_view`` "moves" by switching
the camera to that lattice pose and rendering there. Requests for an unknown view raise
:class:`~inspection.robots.RobotError`. One renderer per adapter, guarded by a lock (pybullet
clients are not thread-safe).

The camera is an RGB-D camera: each observation carries the rendered depth (what the worker's
line-of-sight prediction reads). The camera geometry it reports is what a calibrated robot knows: source ``known``, the world pose,
intrinsics, the object-centred azimuth/elevation/distance and quality 1 (paper: "Calibrated robot
poses use Q = 1").
"""

from __future__ import annotations

import threading
import time

import cv2
import numpy as np

from clients.sim._world import SimWorld
from clients.sim.camera import CameraSpec, orbit_angles
from clients.sim.lattice import LatticeConfig, lattice_views
from clients.sim.renderer import Renderer
from clients.sim.state import AssemblyState, Nuisance
from inspection.robots import Observation, RobotError
from protocols import CameraGeometry, LatticeSpec, LatticeViewSpec

__all__ = ["SimRobot", "sim_lattice_spec"]


def _cameras(world: SimWorld, cfg: LatticeConfig) -> dict[str, CameraSpec]:
    look, fov = world.spec.look_at, world.spec.camera.fov_deg
    return {
        v.id: CameraSpec.orbit(v.yaw_deg, v.elevation_deg, v.distance_m, target=look, fov_deg=fov)
        for v in lattice_views(cfg)
    }


def sim_lattice_spec(world: SimWorld, cfg: LatticeConfig = LatticeConfig()) -> LatticeSpec:
    """The lattice of a simulated cell as the protocol's :class:`LatticeSpec` (poses, intrinsics)."""
    cams = _cameras(world, cfg)
    views = [
        LatticeViewSpec(id=v.id, yaw_deg=v.yaw_deg, elevation_deg=v.elevation_deg, pose=cams[v.id].pose())
        for v in lattice_views(cfg)
    ]
    intr = next(iter(cams.values())).intrinsics(cfg.width, cfg.height)
    return LatticeSpec(views=views, radius_m=cfg.distance_m, intrinsics=intr)


class SimRobot:
    """A robot arm in the simulated cell, starting at ``start_view``."""

    def __init__(
        self,
        world: SimWorld,
        state: AssemblyState,
        nuisance: Nuisance | None = None,
        *,
        robot_id: str = "sim-robot",
        lattice: LatticeConfig = LatticeConfig(),
        start_view: str = "V0",
        jpeg_quality: int = 92,
    ) -> None:
        self.world = world
        self._id = robot_id
        self._cfg = lattice
        self._spec = sim_lattice_spec(world, lattice)
        self._cams = _cameras(world, lattice)
        if start_view not in self._cams:
            raise RobotError(f"no view {start_view!r} in the lattice ({', '.join(self._cams)})")
        self._view = start_view
        self._state = state
        self._nuisance = nuisance
        self._jpeg_quality = jpeg_quality
        self._lock = threading.Lock()
        self._renderer = Renderer(world, lattice.width, lattice.height)
        self.moves: list[str] = []
        self.asked: list[str] = []

    @property
    def robot_id(self) -> str:
        return self._id

    @property
    def lattice(self) -> LatticeSpec:
        return self._spec

    @property
    def current_view(self) -> str:
        return self._view

    def set_scene(self, state: AssemblyState, nuisance: Nuisance | None = None) -> None:
        with self._lock:
            self._state, self._nuisance = state, nuisance

    def _render(self, view_id: str) -> Observation:
        cam = self._cams[view_id]
        res = self._renderer.render(self._state, cam, self._nuisance, claims=[])
        ok, buf = cv2.imencode(".jpg", res.rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, self._jpeg_quality])
        if not ok:  # pragma: no cover - encoder failure
            raise RobotError("JPEG encoding failed")
        inv = np.linalg.inv(res.layout.workpiece)
        az, el, dist = orbit_angles(cam.eye, res.layout.look_at_world(self.world.spec.look_at), inv)
        geometry = CameraGeometry(
            source="known",
            pose=res.pose,
            intrinsics=res.intrinsics,
            azimuth_deg=az,
            elevation_deg=el,
            distance_m=dist,
            quality=1.0,
        )
        depth = np.where(res.depth < 0.99 * cam.far_m, res.depth, np.nan).astype(np.float32)  # a depth camera
        return Observation(
            jpeg=buf.tobytes(), camera=geometry, view_id=view_id, t_ns=time.time_ns(), depth=depth
        )

    def observe(self) -> Observation:
        with self._lock:
            return self._render(self._view)

    def move_to_view(self, view: LatticeViewSpec) -> Observation:
        with self._lock:
            if view.id not in self._cams:
                raise RobotError(f"no view {view.id!r} in the lattice ({', '.join(self._cams)})")
            self._view = view.id
            self.moves.append(view.id)
            return self._render(view.id)

    def ask_human(self, text: str) -> None:
        self.asked.append(text)

    def close(self) -> None:
        with self._lock:
            self._renderer.close()
