"""The evidence object z_t = phi(o_t) (paper: Egocentric Assistant; DESIGN.md §6).

Perception produces it, reasoning consumes it, traces store it on ``/perception/evidence`` and
learning reads it back, so its schema is part of the protocol and versioned with it.

Role evidence is two numbers per (claim, role):

* ``score`` is e_tq in [0, 1]: how strongly the role's cue is *observed* in this frame (visibility
  and decidability). Missing-role weights are M_t(c,q) = clip(1 - e_tq / 0.65) (Eq. view_score).
* ``support`` in [0, 1]: given the cue is observed, how much it favours the claim (1) or its
  negation (0). A visible gap band under a cover has a high score and a low support for "seated".
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from protocols._base import Message

__all__ = [
    "CameraGeometry",
    "CameraIntrinsics",
    "ClaimEvidence",
    "Detection",
    "Evidence",
    "Pose",
    "Relation",
    "RelationPredicate",
    "RoleEvidence",
    "TrackState",
]

Unit = Field(ge=0.0, le=1.0)
RelationPredicate = Literal["inside", "aligned_with", "contacting", "near", "gap"]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Pose(_Frozen):
    """World-from-camera pose: position in metres, orientation as a unit quaternion (x, y, z, w)."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


class CameraIntrinsics(_Frozen):
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float
    width: int = Field(gt=0)
    height: int = Field(gt=0)


class CameraGeometry(_Frozen):
    """Where the camera is relative to the workpiece, and who said so."""

    source: Literal["known", "fiducial", "depth", "none"] = "none"
    pose: Pose | None = None
    intrinsics: CameraIntrinsics | None = None
    # Object-centred viewing direction (degrees), used by the robot's lattice reasoning.
    azimuth_deg: float | None = None
    elevation_deg: float | None = None
    distance_m: float | None = None
    quality: float = Field(default=0.0, ge=0.0, le=1.0)


class Detection(_Frozen):
    label: str
    class_id: int = Field(ge=0)
    box: tuple[float, float, float, float]  # x1, y1, x2, y2 in pixels
    confidence: float = Unit
    class_probs: dict[str, float] = Field(default_factory=dict)  # full distribution, not only top-1
    identity_margin: float = 0.0  # top-1 minus top-2 class probability
    presence_energy: float = 0.0  # log-sum-exp of the slot's class logits
    track_id: int | None = None
    identity_safe: bool = True  # False when the box was bridged by flow, not seen by the detector
    # belief that the part is in the state its claims assert, read from a crop of the frame
    # (assistant.perception.slot_identity); None: not read
    slot_state: float | None = Field(default=None, ge=0.0, le=1.0)


class TrackState(_Frozen):
    track_id: int
    label: str
    box: tuple[float, float, float, float]
    age: int = Field(ge=0)
    hits: int = Field(ge=0)
    lost: int = Field(default=0, ge=0)


class Relation(_Frozen):
    subject: str
    predicate: RelationPredicate
    object: str
    score: float = Unit  # belief that the relation holds
    value: float | None = None  # e.g. gap width or insertion depth in metres, when measured


class RoleEvidence(_Frozen):
    score: float = Unit  # e_tq: how strongly the cue is observed
    support: float = Field(default=0.5, ge=0.0, le=1.0)  # how much the observed cue favours the claim


class ClaimEvidence(_Frozen):
    roles: dict[str, RoleEvidence] = Field(default_factory=dict)
    # a part of the claim's family (or its track, hidden a moment ago) near the target on this
    # frame; None: the claim has no target or the target is not seen
    slot_occupied: bool | None = None


class Evidence(Message):
    t_ns: int = Field(ge=0)
    frame_index: int = Field(default=0, ge=0)
    image_size: tuple[int, int] = (0, 0)  # width, height
    detections: list[Detection] = Field(default_factory=list)
    tracks: list[TrackState] = Field(default_factory=list)
    geometry: CameraGeometry = Field(default_factory=CameraGeometry)
    relations: list[Relation] = Field(default_factory=list)
    claims: dict[str, ClaimEvidence] = Field(default_factory=dict)
    embedding: list[float] = Field(default_factory=list)  # for the visual-retrieval expert
    occlusion: float = Field(default=0.0, ge=0.0, le=1.0)
    latency_ms: float = Field(default=0.0, ge=0.0)

    def role(self, claim: str, role: str) -> RoleEvidence:
        """Role evidence of a claim, or an unobserved role (score 0) when absent."""
        ce = self.claims.get(claim)
        if ce is None or role not in ce.roles:
            return RoleEvidence(score=0.0, support=0.5)
        return ce.roles[role]
