"""Line-of-sight visibility of the claim's region from every lattice view, predicted from the
current view's depth only (paper: F_kq of Eq. role_projection, "predicted from current geometry").

The paper leaves F_kq's estimator open (its replay uses MoGe-2 point maps); this module is ours.
From the current camera's depth image (a depth camera or a monocular point map) and its known pose:

1. every pixel (every ``stride``-th) is back-projected to a world point. The workpiece sits where
   every lattice view looks (the centre, ``radius_m`` along each view's axis); points within
   ``workpiece_radius_m`` of it are near the workpiece. The lowest of those (2 % quantile of height,
   plus ``support_margin_m``) is the support: the table under the workpiece, dropped - a surface
   below the part cannot hide it from a camera above it. Of the points near it, those higher than
   ``workpiece_height_m`` above the support are not the workpiece but something held over it (a
   hand, a tool): without that bound a hand hovering a few centimetres over the part, inside the
   claim's box, was read as the part itself, seen now and hiding nothing from any candidate. The
   hard lattice's occluders (dev seed 5) hover 4-18 cm over the table (median 10 cm), 2-16 cm from the
   centre; the bound changes the prediction (by more than 0.01) on 135 of 237 start views of dev
   seeds 0/5/6, and the selector's share of the utility gap there goes 25.2 -> 27.0 % at 0.075 m
   (27.5 % at 0.06 m; 24.9 % at 0.05 m, which cuts a seated cover's top);
2. the *region* is the claim's box in the current image (the part's or the target's detection, from
   the live path): its workpiece points. Its pixels that lie off the workpiece and nearer than the
   centre are something in front of it (a hand, a tool); the current visibility is the region's
   share of the two. The box may come from another camera than the depth - the operator's
   glasses, whose deficit the robot serves from its own view: the robot's points are projected into
   that camera's image to find the box's points, and "now" is that camera's view of them: the
   lower of the in-front share and the z-buffer test of step 3 from that camera (what the robot
   cannot see of the region stays unknown, as below);
3. for each candidate view every other point above the support (the rest of the workpiece
   included: a housing wall hides the slot behind it) is splatted into a coarse z-buffer
   (``cell_px`` cells, dilated by ``dilate_cells``) of the candidate camera; a region point is
   hidden from the candidate when such a point lies more than ``depth_margin_m`` in front of it on
   its cell. The candidate's visibility is the unhidden share of the region points. The region does
   not hide itself: its own points, sparse and splatted, would shadow each other on every slanted
   surface.

Only what the current view saw can hide the region (an occluder behind the workpiece from here is
unknown and assumed absent), and the region's far side, unseen from here, is not tested: the
estimate is optimistic where the current view knows nothing, which keeps the learned direction
preferences in charge there.

How the selector uses it (``inspection.selection``): F_kq = visibility_k / visibility_t, clipped to
[0.25, 4], enters the preservation loss exactly as the paper writes it. The paper's loss only
protects evidence that is already seen; on a start view that shows little (the hard lattice) it
cannot steer the robot away from a view whose line of sight a hand blocks. Our extension
(``SelectionConfig.line_of_sight``, ablated in the evaluation) also scales each candidate's predicted
reveal - G_{t,k}(q) in Eq. view_score and L_kq in Eq. role_projection - by its visibility.

No candidate image is used: the predictor sees the current depth, the current pose and the lattice's
poses and intrinsics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from protocols import CameraGeometry, CameraIntrinsics, LatticeSpec, Pose
from protocols.geometry import quat_to_matrix

__all__ = ["LineOfSightConfig", "LineOfSightVisibility", "ViewVisibility"]

Box = tuple[float, float, float, float]


class LineOfSightConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    stride: int = Field(default=2, ge=1)  # sample every stride-th pixel of the current depth
    max_depth_m: float = Field(default=2.5, gt=0.0)  # farther returns are background
    workpiece_radius_m: float = Field(default=0.14, gt=0.0)  # points this close to the centre: the workpiece
    # points higher than this above the support are held over the workpiece, not part of it (step 1)
    workpiece_height_m: float = Field(default=0.075, gt=0.0)
    support_margin_m: float = Field(default=0.005, ge=0.0)  # this close above the lowest point: the support
    cell_px: int = Field(default=4, ge=1)  # z-buffer cell of a candidate image
    # > 0 closes the gaps between splats; 0 (dev seed 0: 15.5 % of the gap with 1, 18.2 % with 0)
    dilate_cells: int = Field(default=0, ge=0)
    depth_margin_m: float = Field(default=0.02, gt=0.0)  # nearer than this in front hides a point
    min_region_points: int = Field(default=12, ge=1)  # fewer: no prediction


@dataclass(frozen=True)
class ViewVisibility:
    """Predicted visible share of the claim's region: now and from each candidate, shape (K,)."""

    current: float
    candidates: np.ndarray

    def ratio(self, clip: tuple[float, float] = (0.25, 4.0)) -> np.ndarray:
        """F_k = visibility_k / visibility_t, clipped (Eq. role_projection)."""
        return np.clip(self.candidates / max(self.current, 1e-6), *clip)


def _world_from_camera(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    return quat_to_matrix(pose.orientation), np.asarray(pose.position, dtype=float)


class LineOfSightVisibility:
    """Predicts, for one lattice, how much of a claim's region each view would see (module docstring)."""

    def __init__(self, lattice: LatticeSpec, config: LineOfSightConfig | None = None) -> None:
        if lattice.intrinsics is None or any(v.pose is None for v in lattice.views):
            raise ValueError("line-of-sight visibility needs the lattice's poses and intrinsics")
        self.config = config or LineOfSightConfig()
        self.intrinsics: CameraIntrinsics = lattice.intrinsics
        rots, eyes = zip(*(_world_from_camera(v.pose) for v in lattice.views if v.pose), strict=True)
        self._rot = np.stack(rots)  # (K, 3, 3) world-from-camera
        self._eye = np.stack(eyes)  # (K, 3)
        # every lattice view looks at the workpiece from radius_m: its centre, in world coordinates
        self.centre = (self._eye + lattice.radius_m * self._rot[:, :, 2]).mean(axis=0)

    def _points(self, depth: np.ndarray, camera: CameraGeometry) -> np.ndarray:
        """World points of the sampled pixels, (N, 3)."""
        intr, pose = camera.intrinsics, camera.pose
        assert intr is not None and pose is not None
        s = self.config.stride
        h, w = depth.shape
        vs, us = np.mgrid[0:h:s, 0:w:s]
        z = depth[vs, us].astype(float)
        sx, sy = intr.width / w, intr.height / h  # depth may come at another resolution than intrinsics
        ok = np.isfinite(z) & (z > 0) & (z < self.config.max_depth_m)
        u, v, z = us[ok] * sx, vs[ok] * sy, z[ok]
        cam = np.stack([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z], axis=1)
        rot, eye = _world_from_camera(pose)
        return cam @ rot.T + eye

    def predict(
        self,
        depth: np.ndarray,
        camera: CameraGeometry,
        region: Box,
        region_camera: CameraGeometry | None = None,
    ) -> ViewVisibility | None:
        """Visibility of ``region`` now and from every view; None when a camera has no pose or
        intrinsics or the box holds too few workpiece points.

        ``depth`` is the robot camera's (at ``camera``); ``region`` is a box in the pixels of
        ``region_camera`` (default: the same camera) - the camera the deficit was observed from, e.g.
        the operator's glasses, whose rays the robot's points are projected onto. "Now" is that
        camera's view of the region."""
        cfg = self.config
        rc = region_camera or camera
        if camera.pose is None or camera.intrinsics is None or depth.ndim != 2:
            return None
        if rc.pose is None or rc.intrinsics is None:
            return None
        pts = self._points(depth, camera)
        if len(pts) == 0:
            return None
        rot, eye = _world_from_camera(rc.pose)
        cam = (pts - eye) @ rot  # the region camera's frame: R^T (p - eye)
        ray_depth = cam[:, 2]  # depth along its optical axis
        zs = np.where(ray_depth > 1e-3, ray_depth, np.nan)
        intr = rc.intrinsics
        u, v = intr.fx * cam[:, 0] / zs + intr.cx, intr.fy * cam[:, 1] / zs + intr.cy
        x1, y1, x2, y2 = region
        with np.errstate(invalid="ignore"):
            in_box = (u >= x1) & (u <= x2) & (v >= y1) & (v <= y2)
        dist = np.linalg.norm(pts - self.centre, axis=1)
        ball = dist <= cfg.workpiece_radius_m
        if ball.sum() < cfg.min_region_points:
            return None
        support = float(np.quantile(pts[ball, 2], 0.02)) + cfg.support_margin_m  # the table under it
        above = pts[:, 2] > support
        ball &= pts[:, 2] <= support + cfg.workpiece_height_m  # higher: held over it (step 1)
        on_region = in_box & ball & above
        if on_region.sum() < cfg.min_region_points:
            return None
        centre_depth = float((self.centre - eye) @ rot[:, 2])
        in_front = in_box & ~ball & (ray_depth < centre_depth)  # a hand between that camera and the part
        current = float(on_region.sum() / (on_region.sum() + in_front.sum()))
        region_pts, scene = pts[on_region], pts[above & ~on_region]
        if region_camera is not None:  # what the robot sees in front of that camera's line of sight
            current = min(current, self._visible_share(region_pts, scene, rot, eye, intr))
        vis = np.array(
            [
                self._visible_share(region_pts, scene, self._rot[k], self._eye[k], self.intrinsics)
                for k in range(len(self._eye))
            ]
        )
        return ViewVisibility(current=current, candidates=vis)

    def _visible_share(
        self, region: np.ndarray, scene: np.ndarray, rot: np.ndarray, eye: np.ndarray, intr: CameraIntrinsics
    ) -> float:
        """Share of ``region`` points with no ``scene`` point in front of them from a camera at
        ``eye`` (world-from-camera rotation ``rot``)."""
        cfg = self.config
        if len(scene) == 0:
            return 1.0
        cell = cfg.cell_px
        gw, gh = -(-intr.width // cell), -(-intr.height // cell)

        def project(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            c = (p - eye) @ rot  # camera-from-world: R^T (p - eye)
            z = c[:, 2]
            front = z > 1e-3
            zs = np.where(front, z, 1.0)
            u = (intr.fx * c[:, 0] / zs + intr.cx) // cell
            v = (intr.fy * c[:, 1] / zs + intr.cy) // cell
            inside = front & (u >= 0) & (u < gw) & (v >= 0) & (v < gh)
            return u.astype(int), v.astype(int), np.where(inside, z, np.nan)

        su, sv, sz = project(scene)
        keep = np.isfinite(sz)
        zbuf = np.full((gh, gw), np.inf)
        np.minimum.at(zbuf, (sv[keep], su[keep]), sz[keep])
        r = cfg.dilate_cells
        if r > 0:  # min over a (2r+1)^2 neighbourhood
            padded = np.pad(zbuf, r, constant_values=np.inf)
            zbuf = np.min(
                [padded[dy : dy + gh, dx : dx + gw] for dy in range(2 * r + 1) for dx in range(2 * r + 1)],
                axis=0,
            )
        ru, rv, rz = project(region)
        seen = np.isfinite(rz)
        if not seen.any():
            return 0.0  # the region lies outside the candidate's image
        hidden = zbuf[rv[seen], ru[seen]] < rz[seen] - cfg.depth_margin_m
        return float((~hidden).sum() / len(region))
