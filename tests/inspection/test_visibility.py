"""Line-of-sight visibility from the current view's depth (inspection.visibility).

A small ray caster draws the current view's depth of a box-shaped workpiece on a table, with an
optional ball (a hand) on the line of sight from the workpiece to one lattice view.
"""

from __future__ import annotations

import numpy as np
import pytest

from clients.sim.camera import CameraSpec
from inspection.visibility import LineOfSightConfig, LineOfSightVisibility
from protocols import CameraGeometry, LatticeSpec, LatticeViewSpec

TARGET = (0.0, 0.0, 0.03)
BOX = (np.array([-0.05, -0.05, 0.0]), np.array([0.05, 0.05, 0.06]))  # the workpiece
W, H = 160, 120
VIEWS = {"V0": (0.0, 30.0), "V1": (45.0, 30.0), "V2": (-45.0, 30.0), "V3": (0.0, 60.0)}
CAMS = {k: CameraSpec.orbit(y, e, 0.45, target=TARGET) for k, (y, e) in VIEWS.items()}
LATTICE = LatticeSpec(
    views=[
        LatticeViewSpec(id=k, yaw_deg=y, elevation_deg=e, pose=CAMS[k].pose()) for k, (y, e) in VIEWS.items()
    ],
    radius_m=0.45,
    intrinsics=CAMS["V0"].intrinsics(W, H),
)


def _rays(cam: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """World ray directions with camera-z = 1 (so the ray parameter is the depth), (H*W, 3)."""
    intr = cam.intrinsics(W, H)
    v, u = np.mgrid[0:H, 0:W]
    d = np.stack([(u + 0.5 - intr.cx) / intr.fx, (v + 0.5 - intr.cy) / intr.fy, np.ones_like(u, float)], -1)
    return np.asarray(cam.eye), d.reshape(-1, 3) @ cam.rotation().T


def _depth(cam: CameraSpec, ball: tuple[np.ndarray, float] | None) -> np.ndarray:
    o, d = _rays(cam)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (BOX[0] - o) / d, (BOX[1] - o) / d
        near = np.nanmax(np.minimum(t1, t2), axis=1)
        far = np.nanmin(np.maximum(t1, t2), axis=1)
    t = np.where((far >= near) & (near > 0), near, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        tz = -o[2] / d[:, 2]  # the table plane z = 0
    hit = o + tz[:, None] * d
    on_table = (tz > 0) & (np.abs(hit[:, 0]) < 0.3) & (np.abs(hit[:, 1]) < 0.25)
    t = np.minimum(t, np.where(on_table, tz, np.inf))
    if ball is not None:
        c, r = ball
        oc = o - c
        b = d @ oc
        a = np.einsum("ij,ij->i", d, d)
        disc = b * b - a * (oc @ oc - r * r)
        tb = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / a, np.inf)
        t = np.minimum(t, np.where(tb > 0, tb, np.inf))
    return np.where(np.isfinite(t), t, np.nan).reshape(H, W).astype(np.float32)


def _region(cam: CameraSpec) -> tuple[float, float, float, float]:
    corners = np.array([[x, y, z] for x in BOX[0][:1].tolist() + BOX[1][:1].tolist()
                        for y in (BOX[0][1], BOX[1][1]) for z in (BOX[0][2], BOX[1][2])])  # fmt: skip
    c = (corners - np.asarray(cam.eye)) @ cam.rotation()
    intr = cam.intrinsics(W, H)
    u, v = intr.fx * c[:, 0] / c[:, 2] + intr.cx, intr.fy * c[:, 1] / c[:, 2] + intr.cy
    return float(u.min()), float(v.min()), float(u.max()), float(v.max())


def _ball_towards(view: str, fraction: float = 0.3, radius: float = 0.035) -> tuple[np.ndarray, float]:
    top = np.array([0.0, 0.0, 0.06])
    return top + fraction * (np.asarray(CAMS[view].eye) - top), radius


def _geometry(cam: CameraSpec) -> CameraGeometry:
    return CameraGeometry(source="known", pose=cam.pose(), intrinsics=cam.intrinsics(W, H), quality=1.0)


def _predict(ball: tuple[np.ndarray, float] | None, current: str = "V0"):
    cam = CAMS[current]
    return LineOfSightVisibility(LATTICE).predict(_depth(cam, ball), _geometry(cam), _region(cam))


def test_a_clear_scene_is_visible_from_every_view_and_the_table_hides_nothing() -> None:
    vis = _predict(None)
    assert vis is not None
    assert vis.current == pytest.approx(1.0, abs=0.02)
    assert vis.candidates.min() > 0.9, vis.candidates


def test_a_hand_on_one_views_line_of_sight_blocks_that_view_only() -> None:
    vis = _predict(_ball_towards("V1"))
    assert vis is not None
    by_view = dict(zip(VIEWS, vis.candidates, strict=True))
    assert by_view["V1"] < 0.6, by_view
    assert by_view["V2"] > 0.9 and by_view["V3"] > 0.85 and by_view["V0"] > 0.9, by_view
    assert vis.current > 0.95  # the ball is beside the current line of sight, not in front of it
    again = _predict(_ball_towards("V2"))
    assert again is not None
    assert again.candidates[2] < 0.6 and again.candidates[1] > 0.9


def test_a_hand_in_front_of_the_current_view_lowers_its_visibility_and_raises_the_ratio() -> None:
    vis = _predict(_ball_towards("V0", fraction=0.4, radius=0.03))
    assert vis is not None
    assert vis.current < 0.85
    ratio = vis.ratio()
    assert ratio[1] > 1.0 and ratio[2] > 1.0  # the views beside it see more of the region than now
    assert ratio.max() <= 4.0 and ratio.min() >= 0.25


def test_a_hand_hovering_over_the_part_inside_its_box_is_in_front_not_part_of_it() -> None:
    """A ball 0.10 m from the workpiece centre - inside ``workpiece_radius_m`` - floating over the
    part on the current camera's line of sight. Above ``workpiece_height_m`` it is something in
    front (now drops, the view up behind it loses most); with no height bound it was read as the
    part itself: seen now, hiding nothing."""
    hand = _ball_towards("V0", fraction=0.2, radius=0.03)
    assert np.linalg.norm(hand[0] - np.array(TARGET)) < LineOfSightConfig().workpiece_radius_m
    vis = _predict(hand)
    assert vis is not None
    assert vis.current < 0.75, vis.current
    by_view = dict(zip(VIEWS, vis.candidates, strict=True))
    assert by_view["V3"] < 0.5 and by_view["V1"] > 0.85 and by_view["V2"] > 0.85, by_view
    cam = CAMS["V0"]
    unbounded = LineOfSightVisibility(LATTICE, LineOfSightConfig(workpiece_height_m=10.0))
    old = unbounded.predict(_depth(cam, hand), _geometry(cam), _region(cam))
    assert old is not None and old.current > 0.95


def test_no_prediction_without_pose_or_depth_returns() -> None:
    cam = CAMS["V0"]
    los = LineOfSightVisibility(LATTICE)
    assert los.predict(_depth(cam, None), CameraGeometry(), _region(cam)) is None
    empty = np.full((H, W), np.nan, dtype=np.float32)
    assert los.predict(empty, _geometry(cam), _region(cam)) is None
    assert los.predict(_depth(cam, None), _geometry(cam), (0.0, 0.0, 1.0, 1.0)) is None  # too few points
    with pytest.raises(ValueError, match="poses and intrinsics"):
        LineOfSightVisibility(LatticeSpec(views=[LatticeViewSpec(id="V0", yaw_deg=0.0, elevation_deg=30.0)]))
    assert LineOfSightConfig().workpiece_radius_m == 0.14


def test_a_region_drawn_by_another_camera_uses_the_robots_depth_for_the_scene() -> None:
    """The deficit's box comes from the operator's camera (V0); the depth from the robot's (V3).
    The robot sees a hand in front of the operator's line of sight: "now" drops, the views beside
    it gain; without the hand both agree with the single-camera prediction."""
    robot, glasses = CAMS["V3"], CAMS["V0"]
    los = LineOfSightVisibility(LATTICE)
    clear = los.predict(_depth(robot, None), _geometry(robot), _region(glasses), _geometry(glasses))
    same = los.predict(_depth(glasses, None), _geometry(glasses), _region(glasses))
    assert clear is not None and same is not None
    assert clear.current == pytest.approx(1.0, abs=0.02) and clear.candidates.min() > 0.9
    hand = _ball_towards("V0", fraction=0.4, radius=0.03)
    blocked = los.predict(_depth(robot, hand), _geometry(robot), _region(glasses), _geometry(glasses))
    assert blocked is not None
    assert blocked.current < 0.85, blocked.current
    assert blocked.ratio()[1] > 1.0 and blocked.ratio()[2] > 1.0
    # the region camera defaults to the depth's own
    again = los.predict(_depth(glasses, None), _geometry(glasses), _region(glasses), _geometry(glasses))
    assert again is not None and again.current == same.current
    np.testing.assert_allclose(again.candidates, same.candidates)
    assert los.predict(_depth(robot, None), _geometry(robot), _region(glasses), CameraGeometry()) is None
