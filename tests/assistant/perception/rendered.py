"""Rendered frames of the simulated cell for perception tests (real pybullet renders)."""

from __future__ import annotations

from functools import lru_cache

from clients.sim import AssemblyState, CameraSpec, Renderer, RenderResult, default_world_path, load_world
from clients.sim.state import Placement


@lru_cache(maxsize=2)
def renderer(width: int = 320, height: int = 240) -> Renderer:
    return Renderer(load_world(default_world_path()), width, height)


def render(
    parts: dict[str, str],
    yaw: float = 0.0,
    elevation: float = 45.0,
    distance: float = 0.40,
    size: tuple[int, int] = (320, 240),
    workpiece_yaw: float = 0.0,
) -> RenderResult:
    """One view; ``size`` (width, height): 320x240 as the detector's training images, 480x360 as
    the simulated glasses stream; ``workpiece_yaw`` turns the workpiece on its fixture (degrees)."""
    cam = CameraSpec.orbit(yaw_deg=yaw, elevation_deg=elevation, distance_m=distance)
    workpiece = Placement(rpy_deg=(0.0, 0.0, workpiece_yaw))
    return renderer(*size).render(AssemblyState(parts=parts, workpiece=workpiece), cam)
