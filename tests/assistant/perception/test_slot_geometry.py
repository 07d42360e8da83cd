"""Which slot of its target a part sits in, from the camera pose (hand-computed cases)."""

from __future__ import annotations

import numpy as np
import pytest

from assistant.perception.geometry import project_point
from assistant.perception.slot_geometry import SlotPlaces, cast_to_height
from kb import load_kb, shipped_task
from protocols import CameraGeometry, CameraIntrinsics, Pose

KB = load_kb(shipped_task("gearbox"))
SMALL, LARGE = "small_gear_inserted", "large_gear_inserted"
# 0.5 m above the origin, looking straight down (camera x = world x, camera y = world -y)
DOWN = CameraGeometry(
    source="known",
    pose=Pose(position=(0.0, 0.0, 0.5), orientation=(1.0, 0.0, 0.0, 0.0)),
    intrinsics=CameraIntrinsics(fx=400.0, fy=400.0, cx=160.0, cy=120.0, width=320, height=240),
)


def _box_at(world: tuple[float, float, float], geometry: CameraGeometry = DOWN, half: float = 8.0):
    u, v = project_point(geometry, world)
    return (u - half, v - half, u + half, v + half)


def _turned(xy: tuple[float, float], yaw_deg: float, z: float) -> tuple[float, float, float]:
    a = np.radians(yaw_deg)
    return (xy[0] * np.cos(a) - xy[1] * np.sin(a), xy[0] * np.sin(a) + xy[1] * np.cos(a), z)


def test_a_pixel_cast_onto_a_height_lands_where_the_point_was_projected_from() -> None:
    point = (0.031, -0.012, 0.026)
    back = cast_to_height(DOWN, project_point(DOWN, point), 0.026)
    assert back is not None and np.allclose(back, point, atol=1e-9)
    assert cast_to_height(CameraGeometry(), (160.0, 120.0), 0.0) is None  # no pose
    assert cast_to_height(DOWN, (160.0, 120.0), 0.9) is None  # the plane is behind the camera


def test_only_claims_with_another_slot_on_their_target_can_be_misplaced() -> None:
    places = SlotPlaces(KB, (0.0, 0.0, 0.0))
    assert set(places.claims()) == {SMALL, LARGE, "small_gear_t8_inserted", "large_gear_t7_inserted"}
    assert not places.in_other_slot("cover_seated", (0, 0, 10, 10), DOWN)


@pytest.mark.parametrize("yaw", [0.0, 30.0, -30.0])
def test_a_gear_on_the_other_shaft_is_in_another_slot_and_on_its_own_is_not(yaw: float) -> None:
    """The small gear's slot is at x = -0.030, the large gear's at x = +0.027 (workpiece frame); the
    workpiece may be turned by up to the tolerance (45 degrees) without the glasses knowing it."""
    places = SlotPlaces(KB, (0.0, 0.0, 0.0))
    own, other = _turned((-0.030, 0.0), yaw, 0.026), _turned((0.027, 0.0), yaw, 0.026)
    assert not places.in_other_slot(SMALL, _box_at(own), DOWN)
    assert places.in_other_slot(SMALL, _box_at(other), DOWN)
    assert places.in_other_slot(LARGE, _box_at(_turned((-0.030, 0.0), yaw, 0.025)), DOWN)
    assert not places.in_other_slot(LARGE, _box_at(_turned((0.027, 0.0), yaw, 0.025)), DOWN)
    assert not places.in_other_slot(SMALL, _box_at(other), CameraGeometry())  # no pose: nothing said


def test_a_part_the_allowed_yaws_cannot_place_or_far_from_every_slot_is_not_misplaced() -> None:
    places = SlotPlaces(KB, (0.0, 0.0, 0.0))
    beside = _turned((0.027, 0.0), 90.0, 0.026)  # a quarter turn: either shaft for some allowed yaw
    assert not places.in_other_slot(SMALL, _box_at(beside), DOWN)
    assert not places.in_other_slot(SMALL, _box_at((0.20, 0.0, 0.026)), DOWN)  # off the housing
    strict = SlotPlaces(KB, (0.0, 0.0, 0.0), yaw_tolerance_deg=120.0)
    assert not strict.in_other_slot(SMALL, _box_at(_turned((0.027, 0.0), 0.0, 0.026)), DOWN)
    with pytest.raises(ValueError):
        SlotPlaces(KB, (0.0, 0.0, 0.0), reach_m=0.0)


@pytest.mark.parametrize("yaw", [0.0, 30.0, -30.0])
def test_a_gear_within_the_allowed_yaws_is_placed_on_its_own_shaft_or_the_other(yaw: float) -> None:
    places = SlotPlaces(KB, (0.0, 0.0, 0.0))
    own, other = _turned((-0.030, 0.0), yaw, 0.026), _turned((0.027, 0.0), yaw, 0.026)
    assert places.place(SMALL, _box_at(own), DOWN) == "own"
    assert places.place(SMALL, _box_at(other), DOWN) == "other"
    assert places.place(LARGE, _box_at(_turned((0.027, 0.0), yaw, 0.025)), DOWN) == "own"


@pytest.mark.parametrize("yaw", [60.0, -60.0, 90.0, 120.0])
def test_a_gear_on_a_workpiece_turned_beyond_the_tolerance_is_undecided_on_either_shaft(yaw: float) -> None:
    """Turned 60 degrees or more, either shaft is where the other one could be for some allowed yaw
    (within 45 degrees): neither own nor other, but near a slot - undecided, not "own"."""
    places = SlotPlaces(KB, (0.0, 0.0, 0.0))
    for xy in ((-0.030, 0.0), (0.027, 0.0)):
        assert places.place(SMALL, _box_at(_turned(xy, yaw, 0.026)), DOWN) == "undecided"
        assert not places.in_other_slot(SMALL, _box_at(_turned(xy, yaw, 0.026)), DOWN)
    assert places.place(SMALL, _box_at((0.20, 0.0, 0.026)), DOWN) is None  # off the housing
    assert places.place("cover_seated", (0, 0, 10, 10), DOWN) is None  # no other slot on its target
    assert places.judge(SMALL, CameraGeometry()) is None  # no pose: nothing said
