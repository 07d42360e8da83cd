"""Pydantic schema of a simulated-cell world file (``clients/sim/worlds/*.yaml``).

A world file is the data half of the simulator: the code knows how to draw boxes, cylinders, gear
teeth and hole discs, how to project sample points and how to grade a view, but *which* parts exist,
what they look like in each assembly state and which scene regions reveal each claim role lives in
the file. A second assembly therefore needs a new world file and KB, no code.

Shape checks only live here; cross-references (every KB part has geometry, every step claim role has
reveal regions, region and state names resolve, ...) are checked in ``clients.sim._world`` so that all
problems of a file are reported at once, each with its field path.

Frames. Every part has a *part frame* (its shapes and regions are written in it). Each assembly state
places the part frame either in the *workpiece frame* (the housing's frame, which handling moves) or
in the *table frame* (the world: parts lying on the table stay put when the workpiece is handled).
Units are metres and degrees.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field

__all__ = [
    "ABSENT",
    "AnnulusRegion",
    "BoxShape",
    "CameraDefaults",
    "ClaimReveal",
    "ClaimSampling",
    "CylinderShape",
    "FeatureRegion",
    "HolesShape",
    "LatticeDefaults",
    "MeshShape",
    "PartSpec",
    "PartState",
    "PerimeterRegion",
    "PointsRegion",
    "RectRegion",
    "RegionSpec",
    "RevealRef",
    "RingRegion",
    "Shape",
    "TableSpec",
    "TeethShape",
    "WorldFile",
]

ABSENT = "absent"  # the implicit state of a part that is not in the scene

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]
Pos = Annotated[float, Field(gt=0.0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _check_rgb(value: tuple[float, float, float]) -> tuple[float, float, float]:
    if not all(0.0 <= c <= 1.0 for c in value):
        raise ValueError("colour components must lie in [0, 1]")
    return value


Rgb = Annotated[tuple[float, float, float], AfterValidator(_check_rgb)]


# -- geometry ------------------------------------------------------------------------------------
class _ShapeBase(_Model):
    name: str | None = None  # lets regions of type ``features`` refer to this shape
    at: Vec3 = (0.0, 0.0, 0.0)  # shape centre in the part frame
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)
    color: Rgb | None = None  # default: the part's colour
    shade: float = Field(default=1.0, gt=0.0, le=2.0)  # multiplies the colour (details a bit darker)


class BoxShape(_ShapeBase):
    type: Literal["box"]
    size: tuple[Pos, Pos, Pos]  # full extents


class CylinderShape(_ShapeBase):
    """A cylinder whose axis is the local z axis (rotate it with ``rpy_deg``)."""

    type: Literal["cylinder"]
    radius: Pos
    length: Pos


class TeethShape(_ShapeBase):
    """``count`` box teeth around the local z axis, centred at ``radius`` (the identity detail)."""

    type: Literal["teeth"]
    count: int = Field(ge=3, le=128)
    radius: Pos
    size: tuple[Pos, Pos, Pos]  # radial, tangential, height
    phase_deg: float = 0.0


class HolesShape(_ShapeBase):
    """Dark discs standing for holes, their top faces at height ``at[2]`` of the part frame."""

    type: Literal["holes"]
    positions: list[Vec2] = Field(min_length=1)  # (x, y) offsets from ``at``
    radius: Pos
    depth: Pos = 0.001


class MeshShape(_ShapeBase):
    type: Literal["mesh"]
    file: str = Field(min_length=1)  # relative to the world file
    scale: Vec3 = (1.0, 1.0, 1.0)


Shape = Annotated[BoxShape | CylinderShape | TeethShape | HolesShape | MeshShape, Field(discriminator="type")]


# -- reveal regions (sample points in the part frame) --------------------------------------------
NormalSpec = Literal["up", "down", "radial", "none"] | Vec3


class _RegionBase(_Model):
    """Common fields of a reveal region.

    ``required`` is the fraction of the region's points that must be seen for the region to reveal
    its role. ``detail_m``/``min_px``: the identifying detail has this size; a point seen with the
    detail smaller than ``min_px`` pixels (after foreshortening by the surface normal) counts only
    partly, so that far or grazing views cannot decide fine details.
    """

    normal: NormalSpec = "up"
    required: float = Field(default=0.5, gt=0.0, le=1.0)
    detail_m: float | None = Field(default=None, gt=0.0)
    min_px: float = Field(default=2.0, gt=0.0)


class RingRegion(_RegionBase):
    type: Literal["ring"]
    center: Vec3
    radius: Pos
    count: int = Field(default=24, ge=1, le=4096)
    normal: NormalSpec = "radial"


class AnnulusRegion(_RegionBase):
    type: Literal["annulus"]
    center: Vec3
    r_in: float = Field(ge=0.0)
    r_out: Pos
    rings: int = Field(default=3, ge=1, le=64)
    count: int = Field(default=16, ge=1, le=4096)  # points per ring


class RectRegion(_RegionBase):
    """A grid on an axis-aligned rectangle; ``plane`` names the two axes it spans."""

    type: Literal["rect"]
    center: Vec3
    size: Vec2
    plane: Literal["xy", "xz", "yz"] = "xy"
    grid: tuple[int, int] = (5, 5)


class PerimeterRegion(_RegionBase):
    """Points along the outline of an axis-aligned rectangle at height ``center[2]``.

    ``normal: radial`` gives each point its side's outward normal (a band on the outer walls);
    ``sides`` restricts the outline, e.g. ``[front, left]`` (front = -y, back = +y, left = -x, right = +x).
    """

    type: Literal["perimeter"]
    center: Vec3
    size: Vec2
    count: int = Field(default=40, ge=4, le=4096)
    normal: NormalSpec = "radial"
    sides: list[Literal["front", "back", "left", "right"]] = ["front", "back", "left", "right"]
    corners_only: float | None = Field(default=None, gt=0.0)  # keep points within this of a corner


class PointsRegion(_RegionBase):
    type: Literal["points"]
    points: list[Vec3] = Field(min_length=1)


class FeatureRegion(_RegionBase):
    """The centres of the top faces of a named ``teeth`` or ``holes`` shape of the same part."""

    type: Literal["features"]
    shape: str = Field(min_length=1)


RegionSpec = Annotated[
    RingRegion | AnnulusRegion | RectRegion | PerimeterRegion | PointsRegion | FeatureRegion,
    Field(discriminator="type"),
]


def _flatten(value: object) -> object:
    """Flatten nested lists, so a YAML alias of a shared shape list can be spliced into another."""
    if not isinstance(value, list):
        return value
    out: list[object] = []
    for item in value:
        out.extend(_flatten(item) if isinstance(item, list) else [item])  # type: ignore[arg-type]
    return out


# -- parts ---------------------------------------------------------------------------------------
class PartState(_Model):
    """Where the part frame sits in one assembly state. ``occupies`` names an exclusive slot."""

    frame: Literal["workpiece", "table"] = "workpiece"
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)
    occupies: str | None = None
    jitter_m: float = Field(default=0.001, ge=0.0, le=0.05)  # nuisance: xy jitter of this state
    spin: bool = False  # nuisance may rotate the part freely about its z axis (gears)


class PartSpec(_Model):
    color: Rgb
    shapes: Annotated[list[Shape], BeforeValidator(_flatten)] = Field(min_length=1)
    regions: dict[str, RegionSpec] = Field(default_factory=dict)
    states: dict[str, PartState] = Field(min_length=1)


# -- claims --------------------------------------------------------------------------------------
class RevealRef(_Model):
    """One region that reveals a role.

    ``attach``: ``part`` / ``target`` (the claim's KB entities; if that part is not in the scene but a
    confusable twin is, the twin is used: seeing the twin's detail decides the identity clause) or a
    literal part id, or ``world`` (regions listed under ``world_regions``). ``when`` limits the region
    to states of the claim's ``part`` entity (resolved the same way; ``absent`` when neither the part
    nor a twin is in the scene).
    """

    attach: str = Field(min_length=1)
    region: str = Field(min_length=1)
    when: list[str] | None = None


class ClaimSampling(_Model):
    """How the lattice and dataset generators draw states for a claim's part."""

    supported: list[str] = Field(min_length=1)
    contradicted: list[str] = Field(default_factory=list)
    twin_state: str | None = None  # identity counterfactual: the twin in this state instead


class ClaimReveal(_Model):
    """``refuted_by`` names, per KB clause, the part states in which that clause is false: a list of
    conditions (any one suffices), each ``entity -> states`` with every entity matching (as
    ``holds``). Entities are the claim's (``part``, ``target``) and ``twin`` (some confusable twin of
    the claim's part is in one of the states). A false claim whose false clause the frame decides is
    observably contradicted (``clients.sim.grading.observable_state``); without ``refuted_by`` only
    a frame that decides every clause shows a claim's falsity."""

    holds: dict[str, list[str]] = Field(min_length=1)  # entity -> states in which the claim is true
    sample: ClaimSampling
    reveal: dict[str, list[RevealRef]] = Field(min_length=1)  # role -> regions
    refuted_by: dict[str, list[dict[str, list[str]]]] = Field(default_factory=dict)


# -- world ---------------------------------------------------------------------------------------
class TableSpec(_Model):
    size: tuple[Pos, Pos, Pos] = (0.6, 0.45, 0.02)
    color: Rgb = (0.36, 0.33, 0.3)


class CameraDefaults(_Model):
    fov_deg: float = Field(default=40.0, gt=5.0, lt=150.0)  # vertical field of view
    distance_m: Pos = 0.45
    near_m: Pos = 0.02
    far_m: Pos = 3.0


class HardLattice(_Model):
    """A harder lattice setting: start views that show less (``inspect-assist evaluate inspection``).

    ``required_scale`` multiplies every reveal region's required fraction (tighter reveal regions);
    ``min_occluders``..``max_occluders`` hand/tool occluders are placed on the line of sight from the
    inspected claim's deciding regions towards lattice views, at ``occluder_fraction`` of the way.
    """

    required_scale: float = Field(default=1.0, ge=1.0)
    min_occluders: int = Field(default=0, ge=0)
    max_occluders: int = Field(default=2, ge=0)
    occluder_fraction: tuple[float, float] = (0.12, 0.35)


class LatticeDefaults(_Model):
    yaw_deg: list[float] = Field(default=[-45.0, 0.0, 45.0], min_length=1)
    elevation_deg: list[float] = Field(default=[30.0, 60.0], min_length=1)
    distance_m: Pos = 0.45
    hard: HardLattice | None = None


class WorldFile(_Model):
    world: str = Field(min_length=1)
    kb: str = Field(min_length=1)  # shipped task name (``gearbox``) or a path relative to this file
    version: int = 1
    description: str = ""
    look_at: Vec3 = (0.0, 0.0, 0.03)  # workpiece centre in the workpiece frame
    table: TableSpec = TableSpec()
    camera: CameraDefaults = CameraDefaults()
    lattice: LatticeDefaults = LatticeDefaults()
    world_regions: dict[str, RegionSpec] = Field(default_factory=dict)
    parts: dict[str, PartSpec] = Field(min_length=1)
    claims: dict[str, ClaimReveal] = Field(min_length=1)
