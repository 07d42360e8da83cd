"""Geometry providers: where the camera is relative to the workpiece (DESIGN.md §6).

A provider turns a frame (and whatever else it knows) into :class:`protocols.CameraGeometry`:

* :class:`KnownPoseProvider` - the pose is given (robot kinematics or the simulator), source ``known``.
* :class:`ArucoPoseProvider` - pose from fiducial markers with known world poses, OpenCV ArUco +
  ``solvePnP``, source ``fiducial``.
* :class:`DepthProvider` - a depth image (metres) gives the distance to the workpiece and 3-D
  points for relations, source ``depth``; it wraps another provider for the pose when one is given.

Object-centred angles and rotations come from :mod:`protocols.geometry` (one formula shared with the
simulator and the robot side): azimuth = atan2(d_y, d_x) - azimuth_offset_deg, elevation =
asin(d_z / |d|) with d = camera centre minus workpiece origin; the default offset of -90 degrees puts
azimuth 0 on the -y side, the convention of the simulated cell's orbit cameras and lattice.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from assistant.perception._errors import PerceptionError
from protocols import CameraGeometry, CameraIntrinsics, Pose
from protocols.geometry import DEFAULT_AZIMUTH_OFFSET_DEG, matrix_to_quat, quat_to_matrix
from protocols.geometry import object_angles as angles_around

__all__ = [
    "ArucoMarker",
    "ArucoPoseProvider",
    "DepthProvider",
    "GeometryProvider",
    "KnownPoseProvider",
    "ObjectFrame",
    "box_depth",
    "object_angles",
]


class ObjectFrame(BaseModel):
    """The workpiece origin in world coordinates and the azimuth convention."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    azimuth_offset_deg: float = DEFAULT_AZIMUTH_OFFSET_DEG


@runtime_checkable
class GeometryProvider(Protocol):
    def estimate(self, rgb: np.ndarray, t_ns: int, depth: np.ndarray | None = None) -> CameraGeometry: ...


def object_angles(pose: Pose, frame: ObjectFrame) -> tuple[float, float, float]:
    """(azimuth_deg, elevation_deg, distance_m) of the camera centre around the workpiece origin."""
    return angles_around(pose.position, frame.origin, azimuth_offset_deg=frame.azimuth_offset_deg)


def project_point(geometry: CameraGeometry, point: tuple[float, float, float]) -> tuple[float, float] | None:
    """Pixel (u, v) of a world point seen by a posed camera (OpenCV axes: z forward, y down); None
    without pose or intrinsics, or when the point is behind the camera."""
    if geometry.pose is None or geometry.intrinsics is None:
        return None
    rot = quat_to_matrix(geometry.pose.orientation)
    c = (np.asarray(point, dtype=float) - np.asarray(geometry.pose.position, dtype=float)) @ rot
    if c[2] <= 1e-6:
        return None
    k = geometry.intrinsics
    return float(k.fx * c[0] / c[2] + k.cx), float(k.fy * c[1] / c[2] + k.cy)


class KnownPoseProvider:
    """The pose comes from outside (robot or simulator); call :meth:`set_pose` before each frame."""

    def __init__(self, frame: ObjectFrame | None = None, intrinsics: CameraIntrinsics | None = None) -> None:
        self.frame = frame or ObjectFrame()
        self.intrinsics = intrinsics
        self._pose: Pose | None = None

    def set_pose(self, pose: Pose | None, intrinsics: CameraIntrinsics | None = None) -> None:
        self._pose = pose
        if intrinsics is not None:
            self.intrinsics = intrinsics

    def estimate(self, rgb: np.ndarray, t_ns: int, depth: np.ndarray | None = None) -> CameraGeometry:
        if self._pose is None:
            return CameraGeometry(source="none", intrinsics=self.intrinsics)
        az, el, dist = object_angles(self._pose, self.frame)
        return CameraGeometry(
            source="known",
            pose=self._pose,
            intrinsics=self.intrinsics,
            azimuth_deg=az,
            elevation_deg=el,
            distance_m=dist,
            quality=1.0,
        )


class ArucoMarker(BaseModel):
    """A square marker of side ``size_m`` whose centre and orientation in the world are known."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    marker_id: int = Field(ge=0)
    size_m: float = Field(gt=0)
    pose: Pose = Field(default_factory=lambda: Pose(position=(0.0, 0.0, 0.0)))  # world-from-marker

    def corners_world(self) -> np.ndarray:
        """Corners in ArUco order (top-left, top-right, bottom-right, bottom-left) in the world frame."""
        h = self.size_m / 2
        local = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        r = quat_to_matrix(self.pose.orientation)
        return local @ r.T + np.asarray(self.pose.position)


class ArucoPoseProvider:
    """Camera pose from ArUco markers (OpenCV ``aruco`` + ``solvePnP``), source ``fiducial``."""

    def __init__(
        self,
        markers: list[ArucoMarker],
        intrinsics: CameraIntrinsics,
        dictionary: str = "DICT_4X4_50",
        frame: ObjectFrame | None = None,
    ) -> None:
        import cv2

        if not markers:
            raise PerceptionError("no_markers", "ArucoPoseProvider needs at least one marker")
        if not hasattr(cv2.aruco, dictionary):
            raise PerceptionError("bad_dictionary", f"unknown ArUco dictionary {dictionary!r}")
        self.markers = {m.marker_id: m for m in markers}
        self.intrinsics = intrinsics
        self.frame = frame or ObjectFrame()
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX  # sub-pixel corners for PnP
        self._detector = cv2.aruco.ArucoDetector(
            cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary)), params
        )
        k = intrinsics
        self._k = np.array([[k.fx, 0, k.cx], [0, k.fy, k.cy], [0, 0, 1]], dtype=np.float64)

    def estimate(self, rgb: np.ndarray, t_ns: int, depth: np.ndarray | None = None) -> CameraGeometry:
        import cv2

        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return CameraGeometry(source="none", intrinsics=self.intrinsics)
        obj, img = [], []
        for c, i in zip(corners, ids.reshape(-1), strict=True):
            m = self.markers.get(int(i))
            if m is not None:
                obj.append(m.corners_world())
                img.append(c.reshape(4, 2))
        if not obj:
            return CameraGeometry(source="none", intrinsics=self.intrinsics)
        obj_pts = np.concatenate(obj).astype(np.float64)
        img_pts = np.concatenate(img).astype(np.float64)
        flag = cv2.SOLVEPNP_IPPE if len(obj) == 1 else cv2.SOLVEPNP_ITERATIVE
        ok, rvec, tvec = cv2.solvePnP(obj_pts, img_pts, self._k, None, flags=flag)
        if not ok:
            return CameraGeometry(source="none", intrinsics=self.intrinsics)
        r_cw, _ = cv2.Rodrigues(rvec)  # camera-from-world
        r_wc = r_cw.T
        centre = (-r_wc @ tvec).reshape(3)
        proj, _ = cv2.projectPoints(obj_pts, rvec, tvec, self._k, None)
        err = float(np.linalg.norm(proj.reshape(-1, 2) - img_pts, axis=1).mean())
        # OpenCV camera axes (x right, y down, z forward) are reported as they are: world-from-camera.
        pose = Pose(position=tuple(float(v) for v in centre), orientation=matrix_to_quat(r_wc))  # type: ignore[arg-type]
        az, el, dist = object_angles(pose, self.frame)
        return CameraGeometry(
            source="fiducial",
            pose=pose,
            intrinsics=self.intrinsics,
            azimuth_deg=az,
            elevation_deg=el,
            distance_m=dist,
            quality=float(max(0.0, min(1.0, 1.0 - err / 4.0))) * min(1.0, len(obj) / 2 + 0.5),
        )


def box_depth(depth: np.ndarray, box: tuple[float, float, float, float], inner: float = 0.6) -> float | None:
    """Median depth (m) over the central ``inner`` fraction of a box; None when nothing valid."""
    h, w = depth.shape[:2]
    x1, y1, x2, y2 = box
    cx, cy, bw, bh = (x1 + x2) / 2, (y1 + y2) / 2, (x2 - x1) * inner, (y2 - y1) * inner
    xa, xb = int(max(0, cx - bw / 2)), int(min(w, cx + bw / 2 + 1))
    ya, yb = int(max(0, cy - bh / 2)), int(min(h, cy + bh / 2 + 1))
    patch = depth[ya:yb, xa:xb]
    vals = patch[np.isfinite(patch) & (patch > 0)]
    return float(np.median(vals)) if vals.size else None


class DepthProvider:
    """Distance to the workpiece from a depth image; pose from an optional inner provider."""

    def __init__(
        self, inner: GeometryProvider | None = None, intrinsics: CameraIntrinsics | None = None
    ) -> None:
        self.inner = inner
        self.intrinsics = intrinsics

    def estimate(self, rgb: np.ndarray, t_ns: int, depth: np.ndarray | None = None) -> CameraGeometry:
        base = (
            self.inner.estimate(rgb, t_ns, depth)
            if self.inner is not None
            else CameraGeometry(intrinsics=self.intrinsics)
        )
        if depth is None:
            return base
        if depth.shape[:2] != rgb.shape[:2]:
            raise PerceptionError(
                "bad_depth", f"depth {depth.shape[:2]} does not match image {rgb.shape[:2]}"
            )
        h, w = depth.shape[:2]
        d = box_depth(depth, (0.0, 0.0, float(w), float(h)), inner=0.5)
        if d is None:
            return base
        update: dict = {"distance_m": base.distance_m if base.source in ("known", "fiducial") else d}
        if base.source in ("none",):
            update.update(source="depth", quality=0.5)
        if base.intrinsics is None and self.intrinsics is not None:
            update["intrinsics"] = self.intrinsics
        return base.model_copy(update=update)
