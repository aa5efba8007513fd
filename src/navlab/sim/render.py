"""The virtual overhead camera: renders a :class:`~navlab.sim.scene.Scene` into a grey frame.

One :class:`Renderer` per camera. At construction it caches what depends only on
the camera and the options: the per-pixel ray table (:func:`~navlab.vision.camera.pixel_rays`),
the illumination gain (uneven lighting × vignetting), a bank of sensor-noise frames,
and, per floor pattern, the static floor background. :meth:`Renderer.render` then
only touches the pixels of each object's projected bounding box, adds noise from the
bank (a random window, index and sign per frame) and optionally round-trips the
frame through JPEG.

Objects are exact perspective projections through the full lens model: every
pixel of a marker's box is split into S × S sub-pixel samples, each sample's ray is
interpolated bilinearly from the ray table and intersected with the marker plane,
and the radius in that plane decides ink (``inner/2 ≤ r < outer/2``), paper (inside
the white square of side ``paper_scale × outer``) or background. Motion blur
averages the object at several positions along ``velocity × exposure``, centred on
the scene position (so the truth is the mid-exposure position): the exposure is
cut into time slots dealt out over the sub-pixel samples, so blur costs no extra
rays. Textured patches work the same way with a texture lookup; hoops are thick
anti-aliased polylines of the projected torus centre line. Objects are painted far
to near (painter's order by camera-frame depth); pixels of a marker far from every
edge skip the sub-sampling (same value, less work).

Image model, per pixel, in DN: ``black_dn + white_dn · albedo · gain`` plus noise
of variance ``noise_sigma_dn² + shot_noise_dn · (I − black_dn)``, rounded and clipped
to 0..255.

:class:`Renderer` is defined here; its options (``_render_options``), its output types
(``_render_frame``) and the geometry of its planar objects (``_render_geometry``) live in
private modules, re-exported from this one.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from navlab.sim import _render_kernels as _k
from navlab.sim._render_frame import MarkerTruth, RenderedFrame
from navlab.sim._render_geometry import _TILE_PX, _PlaneGeometry
from navlab.sim._render_options import RenderOptions
from navlab.sim.scene import DiscMarker, FloorParams, Hoop, Scene, TextureFilter
from navlab.vision import _camera_kernels as _ck
from navlab.vision.camera import (
    CameraModel,
    DistortionModel,
    pixel_rays,
    project_points,
    valid_radius,
)

__all__ = ["MarkerTruth", "RenderOptions", "RenderedFrame", "Renderer"]

FloatArray = NDArray[np.float64]
Float32Array = NDArray[np.float32]
_HoopMask = tuple[NDArray[np.uint8], int, int, float]
Box = tuple[int, int, int, int]

_NOISE_PAD_PX = 32
_NOISE_SCALE = 32.0  # bank value = N(0, 1) × 32, stored as int8 (±3.97 σ)
_HOOP_POINTS = 180
_MEMO_SIZE = 64
"""Static patches and hoops remembered per renderer (the memo is cleared when full)."""


class Renderer(_PlaneGeometry):
    """Renders scenes as seen by one camera.

    Parameters
    ----------
    camera : CameraModel
        The camera (intrinsics, distortion, pose).
    options : RenderOptions
        Sensor and quality options.

    Raises
    ------
    ValueError
        If the camera's distortion cannot be inverted over its image.

    Notes
    -----
    Construction costs about 0.3–0.5 s at 640×480 and 2 s at 1920×1080 (ray table,
    noise bank, after numba compilation); keep one renderer per camera. A renderer
    keeps a working buffer, so one instance must not render from two threads at
    once. Memory is about 20 bytes per pixel plus ``bank_size`` bytes per pixel.
    """

    def __init__(self, camera: CameraModel, options: RenderOptions | None = None) -> None:
        if not isinstance(camera, CameraModel):
            raise ValueError(f"camera must be a CameraModel, got {type(camera).__name__}")
        opts = RenderOptions() if options is None else options
        if not isinstance(opts, RenderOptions):
            raise ValueError(f"options must be RenderOptions, got {type(opts).__name__}")
        self._camera = camera
        self._options = opts
        # Static objects redrawn over unchanged pixels give the same pixels: remembered.
        self._patch_memo: dict[tuple[object, ...], tuple[Float32Array, Float32Array]] = {}
        self._hoop_memo: dict[tuple[object, ...], _HoopMask | None] = {}
        h, w = camera.height, camera.width
        self._rays = pixel_rays(camera)
        self._rays.setflags(write=False)
        r_lut = float(np.sqrt(np.max(np.sum(self._rays.astype(np.float64) ** 2, axis=2))))
        self._r_valid = max(valid_radius(camera), r_lut * 1.05)
        self._tiles = _k.tile_extents(self._rays, _TILE_PX)
        pose = camera.camera_T_world
        self._rot_cw = np.ascontiguousarray(pose[:3, :3])
        self._t_cw = np.ascontiguousarray(pose[:3, 3])
        self._code = (
            _ck.MODEL_EQUIDISTANT
            if camera.distortion is DistortionModel.EQUIDISTANT
            else _ck.MODEL_RATIONAL
        )
        self._kcoef = np.zeros(8)
        self._kcoef[: len(camera.coefficients)] = camera.coefficients
        bank_rng = np.random.default_rng(opts.bank_seed)
        self._gain = self._gain_map(bank_rng)
        self._noisy = opts.noise_sigma_dn > 0.0 or opts.shot_noise_dn > 0.0
        if self._noisy:
            shape = (opts.bank_size, h + _NOISE_PAD_PX, w + _NOISE_PAD_PX)
            normal = bank_rng.standard_normal(shape, dtype=np.float32)
            self._bank = np.clip(np.rint(normal * _NOISE_SCALE), -127, 127).astype(np.int8)
        else:
            self._bank = np.zeros((1, h + _NOISE_PAD_PX, w + _NOISE_PAD_PX), dtype=np.int8)
        self._var0 = opts.noise_sigma_dn**2 / _NOISE_SCALE**2
        self._var_gain = opts.shot_noise_dn / _NOISE_SCALE**2
        self._floor: FloorParams | None = None
        self._background = np.zeros((h, w), dtype=np.float32)
        self._work = np.zeros((h, w), dtype=np.float32)

    @property
    def camera(self) -> CameraModel:
        """The camera this renderer draws for."""
        return self._camera

    @property
    def options(self) -> RenderOptions:
        """The render options."""
        return self._options

    @property
    def rays(self) -> NDArray[np.float32]:
        """The cached ray table, read-only float32 ndarray of shape (H, W, 2)."""
        return self._rays

    @property
    def gain(self) -> NDArray[np.float32]:
        """Illumination × vignetting gain, float32 ndarray of shape (H, W) (a copy)."""
        return self._gain.copy()

    def background(self, floor: FloorParams) -> NDArray[np.float32]:
        """The noise-free floor image for ``floor``, DN (shape (H, W), float32, a copy).

        Parameters
        ----------
        floor : FloorParams
            The floor pattern.

        Returns
        -------
        ndarray of shape (H, W), float32
            ``black_dn + white_dn · albedo · gain`` per pixel.
        """
        self._ensure_background(floor)
        return self._background.copy()

    def render(self, scene: Scene, rng: np.random.Generator) -> RenderedFrame:
        """Render one frame of ``scene``.

        Parameters
        ----------
        scene : Scene
            What to draw (world frame, m).
        rng : numpy.random.Generator
            Source of this frame's randomness (noise-bank window); the same seed and
            scene give the same bytes.

        Returns
        -------
        RenderedFrame
            The uint8 image (H, W) and one :class:`MarkerTruth` per marker.

        Raises
        ------
        ValueError
            If ``scene`` or ``rng`` has the wrong type.
        """
        if not isinstance(scene, Scene):
            raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self._ensure_background(scene.floor)
        dirty: list[Box] = []
        try:
            image = self._draw(scene, rng, dirty)
        finally:
            for x0, y0, x1, y1 in dirty:
                self._work[y0:y1, x0:x1] = self._background[y0:y1, x0:x1]
        if self._options.jpeg_quality is not None:
            image = _jpeg_roundtrip(image, self._options.jpeg_quality)
        return RenderedFrame(image=image, truth=self._truth(scene.markers))

    def _draw(self, scene: Scene, rng: np.random.Generator, dirty: list[Box]) -> NDArray[np.uint8]:
        """Paint every object into the working buffer (boxes into ``dirty``), then finish."""
        work = self._work
        draw: list[tuple[float, int, int]] = []  # (depth, kind 0 marker / 1 patch / 2 hoop, index)
        disc_geo, disc_boxes, disc_steps, disc_ok = self._disc_geometry(scene.markers)
        draw += [(float(disc_geo[i, 2]), 0, i) for i in range(len(scene.markers)) if disc_ok[i]]
        patch_geo, patch_boxes, patch_steps, patch_ok = self._patch_geometry(scene.patches)
        draw += [(float(patch_geo[i, 2]), 1, i) for i in range(len(scene.patches)) if patch_ok[i]]
        for i, hoop in enumerate(scene.hoops):
            depth = float(self._rot_cw[2] @ hoop.centre_m + self._t_cw[2])
            draw.append((depth, 2, i))
        draw.sort(key=lambda item: -item[0])
        opts = self._options
        run: list[int] = []
        for pos, (_, kind, index) in enumerate(draw):
            if kind == 0:
                run.append(index)
                if pos + 1 < len(draw) and draw[pos + 1][1] == 0:
                    continue
                sel = np.array(run, dtype=np.int64)
                _k.render_discs(
                    work,
                    self._gain,
                    self._rays,
                    np.ascontiguousarray(disc_boxes[sel]),
                    np.ascontiguousarray(disc_geo[sel]),
                    np.ascontiguousarray(disc_steps[sel]),
                    opts.supersampling,
                    opts.white_dn,
                    opts.black_dn,
                )
                dirty += [_box(disc_boxes[i]) for i in run]
                run = []
            elif kind == 1:
                patch = scene.patches[index]
                box = _box(patch_boxes[index])
                geo = patch_geo[index : index + 1]
                bilinear = patch.texture_filter is TextureFilter.BILINEAR
                key = (
                    box,
                    geo.tobytes(),
                    int(patch_steps[index]),
                    patch.texture.tobytes(),
                    bilinear,
                )
                region = work[box[1] : box[3], box[0] : box[2]]
                memo = self._patch_memo.get(key)
                if memo is not None and np.array_equal(memo[0], region):
                    region[...] = memo[1]  # same patch over the same pixels: same result
                else:
                    before = region.copy()
                    _k.render_patch(
                        work,
                        self._gain,
                        self._rays,
                        patch_boxes[index],
                        geo,
                        int(patch_steps[index]),
                        opts.supersampling,
                        opts.white_dn,
                        opts.black_dn,
                        patch.texture,
                        bilinear,
                    )
                    if len(self._patch_memo) >= _MEMO_SIZE:
                        self._patch_memo.clear()
                    self._patch_memo[key] = (before, region.copy())
                dirty.append(box)
            else:
                hoop_box = self._draw_hoop(scene.hoops[index])
                if hoop_box is not None:
                    dirty.append(hoop_box)
        return self._finish(rng)

    # -- construction helpers -------------------------------------------------------

    def _gain_map(self, rng: np.random.Generator) -> NDArray[np.float32]:
        cam, opts = self._camera, self._options
        u = np.arange(cam.width, dtype=np.float64)[None, :]
        v = np.arange(cam.height, dtype=np.float64)[:, None]
        phase_u, phase_v = rng.uniform(0.0, 1.0, 2)
        light = 1.0 + opts.lighting_amplitude * np.cos(
            2.0 * np.pi * (0.7 * u / cam.width + phase_u)
        ) * np.cos(2.0 * np.pi * (0.6 * v / cam.height + phase_v))
        corners = np.array(
            [[0.0, 0.0], [cam.width, 0.0], [0.0, cam.height], [cam.width, cam.height]]
        )
        r_corner = float(np.max(np.hypot(corners[:, 0] - cam.cx, corners[:, 1] - cam.cy)))
        r2 = ((u - cam.cx) ** 2 + (v - cam.cy) ** 2) / r_corner**2
        vignette = 1.0 - opts.vignetting * r2
        return np.ascontiguousarray(light * vignette, dtype=np.float32)

    def _ensure_background(self, floor: FloorParams) -> None:
        if not isinstance(floor, FloorParams):
            raise ValueError(f"floor must be FloorParams, got {type(floor).__name__}")
        if self._floor == floor:
            return
        opts = self._options
        albedo = np.empty((self._camera.height, self._camera.width), dtype=np.float32)
        pose = self._camera.world_T_camera
        _k.floor_albedo(
            self._rays,
            np.ascontiguousarray(pose[:3, :3]),
            np.ascontiguousarray(pose[:3, 3]),
            opts.floor_texture,
            floor.seed,
            floor.albedo,
            floor.contrast,
            floor.feature_m,
            floor.tile_m,
            floor.grout_m,
            floor.grout_albedo,
            floor.wall_albedo,
            albedo,
        )
        self._background = (opts.black_dn + opts.white_dn * albedo * self._gain).astype(np.float32)
        self._work = self._background.copy()
        self._floor = floor

    # -- per-frame helpers ----------------------------------------------------------

    def _truth(self, markers: tuple[DiscMarker, ...]) -> tuple[MarkerTruth, ...]:
        if not markers:
            return ()
        cam = self._camera
        pos = np.array([m.position_m for m in markers])
        centres = project_points(cam, pos)
        pc = pos @ self._rot_cw.T + self._t_cw
        normals = np.array([m.world_R_marker[:, 2] for m in markers]) @ self._rot_cw.T
        out = []
        for i, marker in enumerate(markers):
            z = pc[i, 2]
            u, v = centres[i]
            visible = bool(
                z > 0.0
                and math.hypot(pc[i, 0] / z, pc[i, 1] / z) < self._r_valid
                and -0.5 <= u <= cam.width - 0.5
                and -0.5 <= v <= cam.height - 0.5
                and float(normals[i] @ pc[i]) < 0.0
            )
            center = centres[i].copy()
            center.setflags(write=False)
            out.append(
                MarkerTruth(
                    id=marker.id,
                    center_px=center,
                    position_m=marker.position_m,
                    world_R_marker=marker.world_R_marker,
                    visible=visible,
                )
            )
        return tuple(out)

    def _draw_hoop(self, hoop: Hoop) -> Box | None:
        opts = self._options
        key = (
            hoop.centre_m.tobytes(),
            hoop.world_R_hoop.tobytes(),
            hoop.inner_radius_m,
            hoop.tube_m,
        )
        if key not in self._hoop_memo:
            if len(self._hoop_memo) >= _MEMO_SIZE:
                self._hoop_memo.clear()
            self._hoop_memo[key] = self._hoop_mask(hoop)
        drawn = self._hoop_memo[key]
        if drawn is None:
            return None
        mask, x0, y0, alpha = drawn
        _k.blend_mask(
            self._work, self._gain, mask, x0, y0, alpha, hoop.albedo, opts.white_dn, opts.black_dn
        )
        return (x0, y0, x0 + mask.shape[1], y0 + mask.shape[0])

    def _hoop_mask(self, hoop: Hoop) -> _HoopMask | None:
        """The hoop's coverage mask, its corner (x0, y0) and opacity; None if out of view."""
        cam = self._camera
        t = np.linspace(0.0, 2.0 * np.pi, _HOOP_POINTS + 1)
        rot = hoop.world_R_hoop
        radius = hoop.inner_radius_m + 0.5 * hoop.tube_m
        radial = np.cos(t)[:, None] * rot[:, 0] + np.sin(t)[:, None] * rot[:, 1]
        centre_line = hoop.centre_m + radius * radial
        tangent = -np.sin(t)[:, None] * rot[:, 0] + np.cos(t)[:, None] * rot[:, 1]
        # The tube's apparent width lies across both the tangent and the viewing ray.
        view = centre_line - cam.position_m
        across = np.cross(tangent, view)
        norm = np.linalg.norm(across, axis=1, keepdims=True)
        across = across / np.where(norm > 0.0, norm, 1.0)
        pts = np.concatenate(
            (
                centre_line,
                centre_line - 0.5 * hoop.tube_m * across,
                centre_line + 0.5 * hoop.tube_m * across,
            )
        )
        pc = pts @ self._rot_cw.T + self._t_cw
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = pc[:, :2] / pc[:, 2:3]
        ok = (pc[:, 2] > 1e-6) & (np.hypot(xy[:, 0], xy[:, 1]) < self._r_valid)
        uv = np.full_like(xy, np.nan)
        if np.any(ok):
            tmp = np.empty((int(ok.sum()), 2))
            _ck.distort_normalized(
                np.ascontiguousarray(xy[ok]),
                cam.fx,
                cam.fy,
                cam.cx,
                cam.cy,
                self._code,
                self._kcoef,
                tmp,
            )
            uv[ok] = tmp
        n = _HOOP_POINTS + 1
        line, lo, hi = uv[:n], uv[n : 2 * n], uv[2 * n :]
        valid = ok[:n] & ok[n : 2 * n] & ok[2 * n :]
        if not np.any(valid):
            return None
        width_px = np.linalg.norm(hi - lo, axis=1)
        pad = float(np.nanmax(np.where(valid, width_px, np.nan))) + 2.0
        good = line[valid]
        x0 = max(math.floor(float(good[:, 0].min()) - pad), 0)
        y0 = max(math.floor(float(good[:, 1].min()) - pad), 0)
        x1 = min(math.ceil(float(good[:, 0].max()) + pad) + 1, cam.width)
        y1 = min(math.ceil(float(good[:, 1].max()) + pad) + 1, cam.height)
        if x1 <= x0 or y1 <= y0:
            return None
        mask = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
        fixed = np.rint(np.nan_to_num(line - (x0, y0)) * 16.0).astype(np.int64)
        thick = np.maximum(np.rint(width_px), 1.0)
        seg_ok = valid[:-1] & valid[1:]
        seg_thick = np.maximum(thick[:-1], thick[1:])
        start = 0
        for i in range(1, n):
            # A polyline is a run of valid segments of one integer thickness.
            if i < n - 1 and seg_ok[i] == seg_ok[start] and seg_thick[i] == seg_thick[start]:
                continue
            if seg_ok[start]:
                poly = np.clip(fixed[start : i + 1], -(2**24), 2**24).astype(np.int32)
                cv2.polylines(mask, [poly], False, 255, int(seg_thick[start]), cv2.LINE_AA, 4)
            start = i
        alpha = float(min(1.0, np.nanmedian(np.where(valid, width_px, np.nan))))
        mask.setflags(write=False)
        return mask, x0, y0, alpha

    def _finish(self, rng: np.random.Generator) -> NDArray[np.uint8]:
        cam = self._camera
        out = np.empty((cam.height, cam.width), dtype=np.uint8)
        index = int(rng.integers(self._bank.shape[0]))
        oy, ox = (int(v) for v in rng.integers(0, _NOISE_PAD_PX + 1, 2))
        sign = 1.0 if rng.random() < 0.5 else -1.0
        _k.finish(
            self._work,
            self._bank,
            index,
            oy,
            ox,
            sign,
            self._var0,
            self._var_gain,
            self._options.black_dn,
            out,
        )
        return out


def _box(row: NDArray[np.int64]) -> Box:
    return (int(row[0]), int(row[1]), int(row[2]), int(row[3]))


def _jpeg_roundtrip(image: NDArray[np.uint8], quality: int) -> NDArray[np.uint8]:
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:  # pragma: no cover - OpenCV always encodes a valid uint8 image
        raise RuntimeError("cv2.imencode failed to encode the frame as JPEG")
    decoded: Any = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
    return np.asarray(decoded, dtype=np.uint8)
