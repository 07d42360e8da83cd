"""Rotations and object-centred viewing angles: one implementation for perception, simulator and robot.

Rotations are scipy's :class:`~scipy.spatial.transform.Rotation`; this module fixes the conventions
every process shares, so a pose means the same everywhere:

* quaternions are ``(x, y, z, w)`` (scalar last), like ``protocols.Pose`` and pybullet;
* roll/pitch/yaw are about x, y, z applied in that order to the body, R = Rz(yaw) Ry(pitch) Rx(roll)
  (scipy's extrinsic ``"xyz"``), which is ``pybullet.getQuaternionFromEuler``'s convention.

Object-centred angles (paper Sec. object-centred calibration: camera centres in the reference frame,
"viewing rays give azimuth and elevation changes"): with d = c - o, the camera centre minus the
workpiece origin, both in the workpiece frame (z up),

    azimuth = atan2(d_y, d_x) - azimuth_offset,    elevation = asin(d_z / |d|),

in degrees, azimuth wrapped to [-180, 180). The paper does not fix the zero of azimuth; we choose
``azimuth_offset = -90`` degrees: azimuth 0 is a camera on the -y side looking along +y (where the
operator stands in the simulated cell), positive azimuth towards +x. The lattice's yaw is this
azimuth, so Δψ of Eq. view_score is a difference of two values of this function.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

__all__ = [
    "DEFAULT_AZIMUTH_OFFSET_DEG",
    "DEPTH_SCALE",
    "Quaternion",
    "decode_depth",
    "encode_depth",
    "matrix_to_quat",
    "matrix_to_rpy_deg",
    "object_angles",
    "quat_to_matrix",
    "rpy_deg_to_matrix",
    "slerp",
]

DEFAULT_AZIMUTH_OFFSET_DEG = -90.0
Quaternion = tuple[float, float, float, float]  # (x, y, z, w)
DEPTH_SCALE = 1000.0  # a depth image on disk or the wire: uint16 millimetres, 0 = no return


def encode_depth(depth_m: np.ndarray, max_depth_m: float = 60.0) -> np.ndarray:
    """Depth in metres -> uint16 millimetres (0 where there is no return or beyond ``max_depth_m``)."""
    d = np.asarray(depth_m, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(d) & (d > 0) & (d < max_depth_m)
    return np.where(ok, np.round(np.nan_to_num(d) * DEPTH_SCALE), 0).astype(np.uint16)


def decode_depth(depth_mm: np.ndarray) -> np.ndarray:
    """uint16 millimetres -> float32 metres (NaN where there is no return)."""
    raw = np.asarray(depth_mm)
    d = raw.astype(np.float32) / DEPTH_SCALE
    d[raw == 0] = np.nan
    return d


def quat_to_matrix(q: Sequence[float]) -> np.ndarray:
    """3x3 rotation of an ``(x, y, z, w)`` quaternion (normalised first; a zero quaternion is identity)."""
    q = np.asarray(q, dtype=np.float64)
    if not np.any(q):
        return np.eye(3)
    return Rotation.from_quat(q).as_matrix()


def matrix_to_quat(r: np.ndarray) -> Quaternion:
    """``(x, y, z, w)`` unit quaternion of a 3x3 rotation, with w >= 0."""
    x, y, z, w = Rotation.from_matrix(np.asarray(r, dtype=np.float64)).as_quat(canonical=True)
    return (float(x), float(y), float(z), float(w))


def rpy_deg_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """3x3 rotation R = Rz(yaw) Ry(pitch) Rx(roll) from angles in degrees."""
    return Rotation.from_euler("xyz", [roll, pitch, yaw], degrees=True).as_matrix()


def matrix_to_rpy_deg(r: np.ndarray) -> tuple[float, float, float]:
    """Roll/pitch/yaw in degrees (inverse of :func:`rpy_deg_to_matrix`); at gimbal lock yaw is 0."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # scipy warns at gimbal lock, then sets yaw 0
        roll, pitch, yaw = Rotation.from_matrix(np.asarray(r, dtype=np.float64)).as_euler("xyz", degrees=True)
    return (float(roll), float(pitch), float(yaw))


def slerp(q0: Sequence[float], q1: Sequence[float], s: float) -> Quaternion:
    """Spherical interpolation from ``q0`` (s = 0) to ``q1`` (s = 1) along the shorter arc."""
    key = Rotation.from_quat(np.stack([np.asarray(q0, float), np.asarray(q1, float)]))
    x, y, z, w = Slerp([0.0, 1.0], key)(float(min(1.0, max(0.0, s)))).as_quat(canonical=True)
    return (float(x), float(y), float(z), float(w))


def object_angles(
    camera: Sequence[float],
    origin: Sequence[float] = (0.0, 0.0, 0.0),
    object_from_world: np.ndarray | None = None,
    azimuth_offset_deg: float = DEFAULT_AZIMUTH_OFFSET_DEG,
) -> tuple[float, float, float]:
    """(azimuth_deg, elevation_deg, distance_m) of a camera centre around the workpiece origin.

    Both points are in world coordinates; with ``object_from_world`` (4x4, the inverse of the
    workpiece pose) they are first moved into the workpiece frame, so turning the workpiece in front
    of a still camera changes the angles, as object-centred view reasoning needs."""
    c = np.asarray(camera, dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)
    if object_from_world is not None:
        rot, shift = object_from_world[:3, :3], object_from_world[:3, 3]
        c, o = rot @ c + shift, rot @ o + shift
    d = c - o
    dist = float(np.linalg.norm(d))
    if dist < 1e-9:
        return 0.0, 0.0, 0.0
    az = math.degrees(math.atan2(d[1], d[0])) - azimuth_offset_deg
    az = (az + 180.0) % 360.0 - 180.0
    el = math.degrees(math.asin(max(-1.0, min(1.0, d[2] / dist))))
    return az, el, dist
