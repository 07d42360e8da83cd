"""The robot adapter interface the inspection worker drives, and an adapter that never moves.

A worker needs three things from a robot cell (DESIGN.md §11): ``observe()`` - the current camera
image (JPEG), where the camera is and, from a depth camera, its depth; ``move_to_view(view)`` - drive to a lattice pose and report
when it is there; ``ask_human(text)`` - hand a deferred check to a person. The simulated cell's
adapter lives in ``clients/sim`` (it renders the workpiece) and is passed in; a ROS 2 arm would
publish the view's target pose through zenoh-plugin-ros2dds and wait for the arm's state
(docs/robots.md).

:class:`NoMotionRobot` is a fixed camera: it serves one image source and refuses to move, which is
what a cell without an arm (or a dry run) can do; its ``move_to_view`` raises
:class:`RobotError`, so a worker with it stays or defers honestly instead of pretending to move.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from protocols import CameraGeometry, LatticeSpec, LatticeViewSpec

__all__ = ["NoMotionRobot", "Observation", "RobotAdapter", "RobotError"]

log = logging.getLogger(__name__)


class RobotError(RuntimeError):
    """The robot could not do what was asked (unreachable view, no image, hardware fault)."""


@dataclass(frozen=True)
class Observation:
    """One camera image and the geometry it was taken from."""

    jpeg: bytes
    camera: CameraGeometry
    view_id: str | None = None  # the lattice view the camera is at, when it is at one
    t_ns: int = 0
    # the camera's depth (metres along the optical axis, NaN = no return) when it has one: the
    # worker predicts each view's line of sight to the claim from it (inspection.visibility)
    depth: np.ndarray | None = None


@runtime_checkable
class RobotAdapter(Protocol):
    """What the worker drives. Implementations must be safe to call from one worker thread."""

    @property
    def robot_id(self) -> str: ...

    @property
    def lattice(self) -> LatticeSpec: ...

    def observe(self) -> Observation: ...

    def move_to_view(self, view: LatticeViewSpec) -> Observation:
        """Move to ``view`` and return the image taken there; RobotError when it cannot."""
        ...

    def ask_human(self, text: str) -> None: ...


class NoMotionRobot:
    """A camera that stays where it is: ``observe`` works, ``move_to_view`` raises RobotError."""

    def __init__(
        self,
        robot_id: str,
        lattice: LatticeSpec,
        capture: Callable[[], Observation] | None = None,
        on_ask: Callable[[str], None] | None = None,
    ) -> None:
        self._id = robot_id
        self._lattice = lattice
        self._capture = capture
        self._on_ask = on_ask
        self.asked: list[str] = []

    @property
    def robot_id(self) -> str:
        return self._id

    @property
    def lattice(self) -> LatticeSpec:
        return self._lattice

    def observe(self) -> Observation:
        if self._capture is None:
            raise RobotError(f"robot {self._id} has no camera")
        return self._capture()

    def move_to_view(self, view: LatticeViewSpec) -> Observation:
        raise RobotError(f"robot {self._id} cannot move (no-motion adapter), asked for {view.id}")

    def ask_human(self, text: str) -> None:
        self.asked.append(text)
        log.info("robot %s asks a person: %s", self._id, text)
        if self._on_ask is not None:
            self._on_ask(text)
