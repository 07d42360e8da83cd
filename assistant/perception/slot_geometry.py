"""Which slot of its target a part sits in, read from the camera pose instead of image-plane boxes.

Why: the relation cues compare boxes, and a gear on the wrong shaft of the housing lies inside the
housing's box just like one on its own shaft; from above the crop of a flush gear looks inserted
either way. In the unseen stream random_1607 of the simulated cell the small gear went onto the
large gear's shaft and the operator heard "Step 2 (insert the small gear) is done ... (verified)".
A posed camera says more: cast the centre of the part's box onto the plane at its slot's height
(``Claim.slot``, the part's centre in the workpiece frame when the claim holds) and it lands on one
shaft or the other.

The rule: a part is *in another slot* when that point lies within ``reach_m`` of the slot of
another claim on the same target (a different position, not a look-alike's claim on the same slot)
and nearer that slot than its own for every workpiece yaw within ``yaw_tolerance_deg``. The fixture
holds the workpiece at the origin (``PerceptionConfig.workpiece_origin``) but the operator may
turn it: the yaw is not known to the glasses, so the decision must hold for every yaw the fixture
allows. Then ``roles.py`` observes the claim's relation roles against it (support 0): the part is
seen, on its target, and not where the claim puts it.

Choices: the workpiece frame's axes are the world's (z up), turned about the vertical through the
origin by the unknown yaw; the box centre stands for the part's centre (a cylinder seen obliquely
projects its centre near the middle of its box); without a pose, intrinsics, or a ray that meets
the plane in front of the camera nothing is decided. Measured on the recorded evidence of the
replayed streams of seeds 700-709, 1000-1009 and 1100-1109 and the stream of 1600-1609 (frames where
a gear family's detection stands on the housing; 45 degrees, 2 cm): 153 of the 192 frames with the
small gear on the wrong shaft were told to be in another slot, and 6 of 8,996 frames with it
inserted on its own (0 of 4,360 for the large gear). A rule by angle alone (more than 135 degrees
from its slot around the origin) caught the wrong-shaft frames too, but also 2-4 % of the inserted ones on 1600-1609 and
1000-1009: boxes that were not of the gear in the housing (they cast 16-26 cm from the origin),
hence the reach.

*Undecided* (``place``): the same rule the other way round says a part is in its *own* slot (within
reach of it, nearer it than every other slot for every allowed yaw); a part that neither rule
places but that lies within reach of a slot under some yaw, allowed or not (as far from the origin
as a slot, give or take ``reach_m``), is undecided - the frame cannot tell which shaft it is on - and
``roles.py`` leaves the claim's relation roles unobserved for that frame instead of reading them
from the boxes, which cannot tell either. Why: in the unseen stream random_2604 the operator had
turned the workpiece 57.5 degrees, beyond the tolerance; the small gear on the large gear's shaft
was undecided on 56 of its 63 wrong-shaft frames, read as inserted from its boxes, and the operator
heard "Step 2 (insert the small gear) is done (verified)". On the recorded detections of the
streams of seeds 2500-2509 and 2600-2609, 263 of 4,701 frames with the small gear inserted on its
own shaft are undecided and 11 of 2,214 for the large gear; a verified claim is held through such
frames (``VerdictHoldBack``). Replayed with perception re-run, 2600-2609 lost that false support
and changed nothing else; 1000, 2000, 2100, 2400, 2500 and 2700 changed by at most 0.0002.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import numpy as np

from assistant.perception.geometry import quat_to_matrix
from kb import TaskKB
from protocols import CameraGeometry

__all__ = ["SlotPlace", "SlotPlaces", "cast_to_height"]

Box = tuple[float, float, float, float]
# where a part on its target sits: its own slot, another one, or near a slot but not told which
SlotPlace = Literal["own", "other", "undecided"]


def cast_to_height(geometry: CameraGeometry, pixel: tuple[float, float], height: float) -> np.ndarray | None:
    """The world point where the ray through ``pixel`` meets the plane z = ``height``; None without
    pose or intrinsics, or when the plane is not in front of the camera (OpenCV axes, as
    ``geometry.project_point``)."""
    if geometry.pose is None or geometry.intrinsics is None:
        return None
    k = geometry.intrinsics
    rot = quat_to_matrix(geometry.pose.orientation)
    ray = rot @ np.array([(pixel[0] - k.cx) / k.fx, (pixel[1] - k.cy) / k.fy, 1.0])
    if abs(ray[2]) < 1e-9:
        return None
    origin = np.asarray(geometry.pose.position, dtype=float)
    s = (height - origin[2]) / ray[2]
    return None if s <= 0 else origin + s * ray


class SlotPlaces:
    """Per claim with a ``slot``: its slot and the other slots on the same target (module docstring)."""

    def __init__(
        self,
        kb: TaskKB,
        origin: tuple[float, float, float],
        *,
        yaw_tolerance_deg: float = 45.0,
        reach_m: float = 0.02,
        yaw_step_deg: float = 5.0,
    ) -> None:
        if yaw_tolerance_deg < 0 or reach_m <= 0 or yaw_step_deg <= 0:
            raise ValueError("yaw_tolerance_deg must be >= 0, reach_m and yaw_step_deg > 0")
        self.origin = np.asarray(origin, dtype=float)
        self.reach_m = reach_m
        n = math.ceil(yaw_tolerance_deg / yaw_step_deg)
        yaws = np.radians(np.linspace(-yaw_tolerance_deg, yaw_tolerance_deg, 2 * n + 1))
        # (Y, 2, 2) rotations about the vertical
        cos, sin = np.cos(yaws), np.sin(yaws)
        turns = np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], 1)
        # claim -> (its slot's height, its slot under every allowed yaw (Y, 2), the other slots so)
        self._slots: dict[str, tuple[float, np.ndarray, list[np.ndarray]]] = {}
        self._rings: dict[str, list[float]] = {}  # claim -> how far from the origin its target's slots lie
        slotted = [c for c in kb.claims if c.slot is not None and c.entities.get("target")]
        for c in slotted:
            own = np.asarray(c.slot, dtype=float)
            others = [
                np.asarray(o.slot, dtype=float)
                for o in slotted
                if o.entities["target"] == c.entities["target"]
                and np.linalg.norm(np.subtract(o.slot, c.slot)[:2]) > 2 * reach_m
            ]
            if others:
                others = _unique(others)
                self._slots[c.id] = (float(own[2]), turns @ own[:2], [turns @ o[:2] for o in others])
                self._rings[c.id] = [float(np.linalg.norm(xy[:2])) for xy in (own, *others)]

    def claims(self) -> tuple[str, ...]:
        """The claims whose part can be told to be in another slot."""
        return tuple(self._slots)

    def judge(self, claim_id: str, geometry: CameraGeometry) -> Callable[[Box], SlotPlace | None] | None:
        """The claim's slot test for one frame's camera, or None when nothing can be told (no other
        slot on its target, no pose): what ``roles.claim_role_evidence`` takes."""
        if claim_id not in self._slots or geometry.pose is None or geometry.intrinsics is None:
            return None
        return lambda box: self.place(claim_id, box, geometry)

    def in_other_slot(self, claim_id: str, box: Box, geometry: CameraGeometry) -> bool:
        """Whether the part whose box this is sits in another slot of its target (module docstring)."""
        return self.place(claim_id, box, geometry) == "other"

    def place(self, claim_id: str, box: Box, geometry: CameraGeometry) -> SlotPlace | None:
        """Where the part whose box this is sits on its target (module docstring: another slot,
        undecided); None when the box cannot be cast or lies beyond reach of every slot."""
        slots = self._slots.get(claim_id)
        if slots is None:
            return None
        height, own_at, others_at = slots
        centre = ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0)
        point = cast_to_height(geometry, centre, float(self.origin[2]) + height)
        if point is None:
            return None
        p = point[:2] - self.origin[:2]
        d_own = np.linalg.norm(own_at - p, axis=1)  # (Y,): under every allowed yaw
        d_others = [np.linalg.norm(other_at - p, axis=1) for other_at in others_at]
        for d_other in d_others:
            if d_other.min() <= self.reach_m and bool(np.all(d_other < d_own)):
                return "other"
        if d_own.min() <= self.reach_m and all(bool(np.all(d_own < d)) for d in d_others):
            return "own"
        # near a slot for some yaw, allowed or not: as far from the origin as a slot, within reach
        radius = float(np.linalg.norm(p))
        if min(abs(radius - r) for r in self._rings[claim_id]) <= self.reach_m:
            return "undecided"
        return None


def _unique(points: list[np.ndarray]) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for p in points:
        if not any(np.allclose(p, q) for q in out):
            out.append(p)
    return out
