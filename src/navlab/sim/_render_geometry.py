"""Camera-frame geometry of the renderer's planar objects (discs and textured patches).

:class:`_PlaneGeometry`, a base of :class:`~navlab.sim.render.Renderer`, turns markers and
patches into the kernels' per-object rows (camera-frame centre, exposure motion, axes,
object columns), their image bounding boxes (by tiles of the ray table) and the number of
motion-blur steps each needs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from navlab.sim import _render_kernels as _k
from navlab.sim._render_options import RenderOptions
from navlab.sim.scene import DiscMarker, TexturedPatch
from navlab.vision import _camera_kernels as _ck
from navlab.vision.camera import CameraModel

FloatArray = NDArray[np.float64]

_TILE_PX = 16


class _PlaneGeometry:
    """Geometry of discs and patches for the render kernels.

    A base of :class:`~navlab.sim.render.Renderer`, whose constructor sets the camera
    attributes declared here.
    """

    _camera: CameraModel
    _options: RenderOptions
    _rot_cw: FloatArray
    _t_cw: FloatArray
    _r_valid: float
    _code: int
    _kcoef: FloatArray
    _tiles: FloatArray

    def _plane_geometry(
        self,
        *,
        centres: FloatArray,
        rotations: FloatArray,
        velocities: FloatArray,
        half_a: FloatArray,
        half_b: FloatArray,
        extra: FloatArray,
    ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
        n = len(centres)
        rot = self._rot_cw
        geo = np.empty((n, _k.GEO_COLS + extra.shape[1]))
        geo[:, 0:3] = centres @ rot.T + self._t_cw
        geo[:, 3:6] = (velocities * self._options.exposure_s) @ rot.T
        cam_rot = np.einsum("ij,njk->nik", rot, rotations)
        geo[:, 6:9] = cam_rot[:, :, 0]
        geo[:, 9:12] = cam_rot[:, :, 1]
        geo[:, 12:15] = cam_rot[:, :, 2]
        geo[:, _k.GEO_COLS :] = extra
        facing = np.einsum("ni,ni->n", geo[:, 12:15], geo[:, 0:3]) < 0.0
        boxes = np.zeros((n, 4), dtype=np.int64)
        cam = self._camera
        _k.plane_boxes(
            geo,
            np.ascontiguousarray(half_a),
            np.ascontiguousarray(half_b),
            cam.fx,
            cam.fy,
            cam.cx,
            cam.cy,
            self._code,
            self._kcoef,
            self._r_valid,
            cam.width,
            cam.height,
            self._tiles,
            _TILE_PX,
            boxes,
        )
        steps = self._blur_steps(geo)
        ok = facing & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
        return geo, boxes, steps, ok

    def _blur_steps(self, geo: FloatArray) -> NDArray[np.int64]:
        opts, cam = self._options, self._camera
        n = len(geo)
        steps = np.ones(n, dtype=np.int64)
        moving = np.linalg.norm(geo[:, 3:6], axis=1) > 0.0
        if not np.any(moving):
            return steps
        ends = np.concatenate((geo[:, 0:3] - 0.5 * geo[:, 3:6], geo[:, 0:3] + 0.5 * geo[:, 3:6]))
        z = ends[:, 2]
        ok = z > 1e-9
        xy = np.where(ok[:, None], ends[:, :2] / np.where(ok, z, 1.0)[:, None], 0.0)
        r_ok = np.hypot(xy[:, 0], xy[:, 1]) < self._r_valid
        px = np.empty_like(xy)
        _ck.distort_normalized(
            np.ascontiguousarray(xy), cam.fx, cam.fy, cam.cx, cam.cy, self._code, self._kcoef, px
        )
        length = np.linalg.norm(px[:n] - px[n:], axis=1)
        good = ok[:n] & ok[n:] & r_ok[:n] & r_ok[n:]
        # Enough exposure slots (S² per step) to space the positions <= 0.5 px apart.
        slots = opts.supersampling**2
        wanted = np.where(good, np.ceil((length / 0.5 + 1.0) / slots), opts.max_blur_steps)
        steps[moving] = np.clip(wanted[moving], 1, opts.max_blur_steps).astype(np.int64)
        return steps

    def _disc_geometry(
        self, markers: tuple[DiscMarker, ...]
    ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
        if not markers:
            return _empty_geometry(_k.DISC_COLS)
        half = np.array([m.paper_half_m for m in markers])
        extra = np.array(
            [
                [
                    (0.5 * m.inner_m) ** 2,
                    (0.5 * m.outer_m) ** 2,
                    m.paper_half_m,
                    m.ink_albedo,
                    m.paper_albedo,
                ]
                for m in markers
            ]
        )
        return self._plane_geometry(
            centres=np.array([m.position_m for m in markers]),
            rotations=np.array([m.world_R_marker for m in markers]),
            velocities=np.array([m.velocity_m_s for m in markers]),
            half_a=half,
            half_b=half,
            extra=extra,
        )

    def _patch_geometry(
        self, patches: tuple[TexturedPatch, ...]
    ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
        if not patches:
            return _empty_geometry(_k.PATCH_COLS)
        half_a = np.array([0.5 * p.size_m[0] for p in patches])
        half_b = np.array([0.5 * p.size_m[1] for p in patches])
        extra = np.array(
            [
                [0.5 * p.size_m[0], 0.5 * p.size_m[1], p.black_albedo, p.white_albedo]
                for p in patches
            ]
        )
        return self._plane_geometry(
            centres=np.array([p.centre_m for p in patches]),
            rotations=np.array([p.world_R_patch for p in patches]),
            velocities=np.array([p.velocity_m_s for p in patches]),
            half_a=half_a,
            half_b=half_b,
            extra=extra,
        )


def _empty_geometry(
    cols: int,
) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    return (
        np.zeros((0, cols)),
        np.zeros((0, 4), dtype=np.int64),
        np.zeros(0, dtype=np.int64),
        np.zeros(0, dtype=bool),
    )
