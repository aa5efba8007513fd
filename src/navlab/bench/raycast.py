"""A second, deliberately simple renderer for the accuracy bench: rays through a real lens.

It shares no code with :mod:`navlab.sim.render` (the simulator's camera, which the
detector was developed on): every pixel of a marker's neighbourhood is split into
``ss × ss`` samples, each sample's pixel position is undistorted by OpenCV
(``cv2.undistortPoints``, plumb_bob), its ray is intersected with the marker's plane
and the point classified as ink, paper or floor. The light is blurred on that fine
grid by a Gaussian (the lens's blur, ``blur_px`` in pixels), averaged to pixels (the
sensor's box), encoded by a power-law tone curve and given Gaussian noise.

Markers are printed as ``navlab markers make`` prints them: a ring on a square of
white paper with a margin around it, lying on a floor of lower albedo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

__all__ = ["PrintedMarker", "render_raycast"]

FloatArray = NDArray[np.float64]
_UNDISTORT = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 60, 1e-12)


@dataclass(frozen=True, slots=True)
class PrintedMarker:
    """A WhyCon ring printed on square paper, posed in the camera frame.

    Attributes
    ----------
    centre_m : ndarray of shape (3,)
        Centre of the ring, camera frame (x right, y down, z forward), m.
    normal : ndarray of shape (3,)
        Unit normal of the paper, pointing at the camera (z < 0).
    outer_m, inner_m : float
        Diameters of the black ring and of its white centre, m.
    paper_m : float
        Side of the paper square, m.
    ink, paper : float
        Albedos of the print and of the paper, 0..1.
    """

    centre_m: FloatArray
    normal: FloatArray
    outer_m: float = 0.055
    inner_m: float = 0.020
    paper_m: float = 0.085
    ink: float = 0.04
    paper: float = 1.0


def _basis(normal: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors spanning the plane of ``normal``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


def render_raycast(
    camera_matrix: FloatArray,
    dist_coeffs: FloatArray,
    width: int,
    height: int,
    markers: list[PrintedMarker],
    *,
    rng: np.random.Generator,
    blur_px: float = 0.7,
    noise_dn: float = 4.0,
    gamma: float = 1.0,
    floor: float = 0.6,
    white_dn: float = 230.0,
    ss: int = 5,
) -> NDArray[np.uint8]:
    """Render ``markers`` into a ``height`` × ``width`` grey frame.

    Parameters
    ----------
    camera_matrix : ndarray of shape (3, 3)
        K, px.
    dist_coeffs : ndarray of shape (5,)
        plumb_bob k1, k2, p1, p2, k3.
    width, height : int
        Frame size, px.
    markers : list of PrintedMarker
        Markers in front of the camera (they must not overlap).
    rng : numpy.random.Generator
        Noise source.
    blur_px : float
        Standard deviation of the lens's Gaussian blur, px.
    noise_dn : float
        Standard deviation of the noise, DN.
    gamma : float
        Tone curve: grey = white_dn·light^(1/gamma).
    floor : float
        Albedo of the floor.
    white_dn : float
        Grey of light 1 (perfect white), DN.
    ss : int
        Samples per pixel side.

    Returns
    -------
    ndarray of shape (height, width), uint8
        The frame.
    """
    light = np.full((height, width), floor)
    margin = math.ceil(4.0 * blur_px) + 2
    for m in markers:
        normal = np.asarray(m.normal, dtype=np.float64)
        normal = normal / np.linalg.norm(normal)
        centre = np.asarray(m.centre_m, dtype=np.float64)
        e1, e2 = _basis(normal)
        half = 0.5 * m.paper_m
        corners = np.array(
            [centre + half * (sx * e1 + sy * e2) for sx in (-1, 1) for sy in (-1, 1)]
        )
        px, _ = cv2.projectPoints(corners, np.zeros(3), np.zeros(3), camera_matrix, dist_coeffs)
        px = px.reshape(-1, 2)
        u0 = max(math.floor(px[:, 0].min()) - margin, 0)
        v0 = max(math.floor(px[:, 1].min()) - margin, 0)
        u1 = min(math.ceil(px[:, 0].max()) + margin + 1, width)
        v1 = min(math.ceil(px[:, 1].max()) + margin + 1, height)
        if u1 <= u0 or v1 <= v0:
            continue
        offsets = (np.arange(ss) + 0.5) / ss - 0.5
        us = (np.arange(u0, u1)[:, None] + offsets[None, :]).reshape(-1)
        vs = (np.arange(v0, v1)[:, None] + offsets[None, :]).reshape(-1)
        grid_u, grid_v = np.meshgrid(us, vs)
        samples = np.stack((grid_u.ravel(), grid_v.ravel()), axis=1).reshape(-1, 1, 2)
        rays = cv2.undistortPoints(
            samples, camera_matrix, dist_coeffs, None, None, None, _UNDISTORT
        ).reshape(-1, 2)
        ray = np.column_stack((rays, np.ones(len(rays))))
        depth = (normal @ centre) / (ray @ normal)
        local = ray * depth[:, None] - centre
        x = local @ e1
        y = local @ e2
        r = np.hypot(x, y)
        albedo = np.full(len(r), floor)
        on_paper = (np.abs(x) <= half) & (np.abs(y) <= half)
        albedo[on_paper] = m.paper
        albedo[(r < 0.5 * m.outer_m) & (r >= 0.5 * m.inner_m)] = m.ink
        fine = albedo.reshape(len(vs), len(us))
        fine = ndimage.gaussian_filter(fine, blur_px * ss, mode="nearest", truncate=4.0)
        light[v0:v1, u0:u1] = fine.reshape(v1 - v0, ss, u1 - u0, ss).mean(axis=(1, 3))
    grey = white_dn * np.clip(light, 0.0, None) ** (1.0 / gamma)
    grey += rng.normal(0.0, noise_dn, grey.shape)
    out: NDArray[np.uint8] = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    return out
