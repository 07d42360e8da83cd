"""Geometry providers: known pose angles, ArUco pose from a synthesised image, depth."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from assistant.perception import (
    ArucoMarker,
    ArucoPoseProvider,
    DepthProvider,
    KnownPoseProvider,
    PerceptionError,
)
from assistant.perception.geometry import ObjectFrame
from clients.sim import CameraSpec
from protocols import CameraIntrinsics, Pose
from protocols.geometry import matrix_to_quat as quat_from_matrix
from protocols.geometry import quat_to_matrix

K = CameraIntrinsics(fx=400.0, fy=400.0, cx=160.0, cy=120.0, width=320, height=240)


@pytest.mark.parametrize(("yaw", "el"), [(0.0, 30.0), (45.0, 60.0), (-45.0, 30.0), (120.0, 15.0)])
def test_known_pose_angles_follow_the_orbit_convention(yaw: float, el: float) -> None:
    cam = CameraSpec.orbit(yaw_deg=yaw, elevation_deg=el, distance_m=0.45)
    provider = KnownPoseProvider(ObjectFrame(origin=cam.target))
    provider.set_pose(Pose(position=cam.eye))
    g = provider.estimate(np.zeros((8, 8, 3), np.uint8), 0)
    assert g.source == "known"
    assert g.azimuth_deg == pytest.approx(yaw, abs=1e-6)
    assert g.elevation_deg == pytest.approx(el, abs=1e-6)
    assert g.distance_m == pytest.approx(0.45)


def test_no_pose_means_no_geometry() -> None:
    assert KnownPoseProvider().estimate(np.zeros((8, 8, 3), np.uint8), 0).source == "none"


def test_quaternion_round_trip() -> None:
    r = cv2.Rodrigues(np.array([0.3, -0.5, 1.1]))[0]
    assert np.allclose(quat_to_matrix(quat_from_matrix(r)), r, atol=1e-9)


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """OpenCV camera-from-world rotation for a camera at eye looking at target (z up world)."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.array([0.0, 0.0, 1.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z])


def test_aruco_pose_recovers_the_camera_centre() -> None:
    marker = ArucoMarker(marker_id=7, size_m=0.08)
    eye = np.array([0.05, -0.30, 0.25])
    r_cw = _look_at(eye, np.zeros(3))
    t = -r_cw @ eye
    kmat = np.array([[K.fx, 0, K.cx], [0, K.fy, K.cy], [0, 0, 1]])
    img_pts, _ = cv2.projectPoints(marker.corners_world(), cv2.Rodrigues(r_cw)[0], t, kmat, None)
    side = 200
    tag = cv2.aruco.generateImageMarker(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), 7, side)
    tag = cv2.copyMakeBorder(tag, 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=255)
    e0, e1 = 40 - 0.5, 40 + side - 0.5  # outer pixel edges in pixel-centre coordinates
    src = np.array([[e0, e0], [e1, e0], [e1, e1], [e0, e1]], np.float32)
    # the tag's own corners (inside its white border) map exactly onto the projected marker corners
    h = cv2.getPerspectiveTransform(src, img_pts.reshape(4, 2).astype(np.float32))
    warped = cv2.warpPerspective(tag, h, (K.width, K.height), flags=cv2.INTER_LINEAR, borderValue=128)
    rgb = cv2.cvtColor(warped, cv2.COLOR_GRAY2RGB)
    g = ArucoPoseProvider([marker], K).estimate(rgb, 0)
    assert g.source == "fiducial"
    assert np.linalg.norm(np.array(g.pose.position) - eye) < 0.01
    assert g.elevation_deg == pytest.approx(math.degrees(math.asin(eye[2] / np.linalg.norm(eye))), abs=1.5)
    # an image without the marker gives no pose
    assert ArucoPoseProvider([marker], K).estimate(np.full((240, 320, 3), 128, np.uint8), 0).source == "none"


def test_aruco_needs_markers() -> None:
    with pytest.raises(PerceptionError):
        ArucoPoseProvider([], K)


def test_depth_provider_distance_and_shape_check() -> None:
    depth = np.full((24, 32), 0.5, np.float32)
    g = DepthProvider(intrinsics=K).estimate(np.zeros((24, 32, 3), np.uint8), 0, depth)
    assert g.source == "depth" and g.distance_m == pytest.approx(0.5)
    with pytest.raises(PerceptionError):
        DepthProvider().estimate(np.zeros((24, 32, 3), np.uint8), 0, np.ones((10, 10), np.float32))


def test_project_point_uses_the_camera_pose_and_intrinsics() -> None:
    import numpy as np

    from assistant.perception.geometry import project_point
    from protocols import CameraGeometry, CameraIntrinsics, Pose
    from protocols.geometry import matrix_to_quat

    # a camera 0.5 m in front of the origin (-y), looking along +y, image y down = world -z
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # columns: camera x, y, z in world
    pose = Pose(position=(0.0, -0.5, 0.0), orientation=matrix_to_quat(rot))
    k = CameraIntrinsics(fx=400.0, fy=400.0, cx=240.0, cy=180.0, width=480, height=360)
    geo = CameraGeometry(source="known", pose=pose, intrinsics=k)
    assert project_point(geo, (0.0, 0.0, 0.0)) == (240.0, 180.0)
    u, v = project_point(geo, (0.05, 0.0, 0.05))  # right of and above the origin
    assert abs(u - 280.0) < 1e-9 and abs(v - 140.0) < 1e-9
    assert project_point(geo, (0.0, -1.0, 0.0)) is None  # behind the camera
    assert project_point(CameraGeometry(), (0.0, 0.0, 0.0)) is None  # no pose
