"""Closed lines printed on the floor: what a line-following ground robot drives along.

:class:`ClosedPath` is the line as a value (a closed polyline in the world xy plane,
built from a circle, an ellipse, a figure-8, a rounded rectangle or a closed spline
through given points); :class:`LineGeometry` is its arc-length parametrisation with
the arrays computed once, for the simulator that drives a robot along it and for the
platform tracker that constrains its estimate to it (``navlab.estimate.platform``).
Both sides share this module so that neither depends on the other.

Positions are in metres, arc lengths ``s`` in metres from the first vertex, headings in
radians from world +x (counter-clockwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ClosedPath", "LineGeometry"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class ClosedPath:
    """A closed line printed on the floor, as a polyline in the world xy plane.

    Attributes
    ----------
    points_m : tuple of (x, y)
        Vertices, m; the last connects back to the first.
    """

    points_m: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if len(self.points_m) < 3:
            raise ValueError(f"points_m needs at least 3 points, got {len(self.points_m)}")

    @staticmethod
    def _of(xy: FloatArray) -> ClosedPath:
        return ClosedPath(tuple((float(x), float(y)) for x, y in xy))

    @classmethod
    def circle(
        cls, radius_m: float, centre: tuple[float, float] = (0.0, 0.0), n: int = 180
    ) -> ClosedPath:
        """A circle of ``radius_m`` around ``centre`` (counter-clockwise)."""
        return cls.ellipse(radius_m, radius_m, centre, n)

    @classmethod
    def ellipse(
        cls,
        semi_x_m: float,
        semi_y_m: float,
        centre: tuple[float, float] = (0.0, 0.0),
        n: int = 240,
    ) -> ClosedPath:
        """An axis-aligned ellipse with semi-axes ``semi_x_m``, ``semi_y_m`` (counter-clockwise)."""
        a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        return cls._of(
            np.column_stack((centre[0] + semi_x_m * np.cos(a), centre[1] + semi_y_m * np.sin(a)))
        )

    @classmethod
    def figure8(
        cls,
        half_x_m: float,
        half_y_m: float,
        centre: tuple[float, float] = (0.0, 0.0),
        n: int = 360,
    ) -> ClosedPath:
        """A figure-8 (lemniscate of Gerono) ``2·half_x_m`` long and ``2·half_y_m`` wide.

        ``x = half_x·sin t``, ``y = 2·half_y·sin t·cos t``: the line crosses itself at
        ``centre``.
        """
        a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        return cls._of(
            np.column_stack(
                (
                    centre[0] + half_x_m * np.sin(a),
                    centre[1] + 2.0 * half_y_m * np.sin(a) * np.cos(a),
                )
            )
        )

    @classmethod
    def rounded_rectangle(
        cls, width_m: float, height_m: float, radius_m: float, n_arc: int = 24
    ) -> ClosedPath:
        """A rounded rectangle centred on the origin (a typical printed track)."""
        hx, hy, r = width_m / 2 - radius_m, height_m / 2 - radius_m, radius_m
        pts: list[tuple[float, float]] = []
        for cx, cy, a0 in (
            (hx, hy, 0.0),
            (-hx, hy, 0.5 * np.pi),
            (-hx, -hy, np.pi),
            (hx, -hy, 1.5 * np.pi),
        ):
            for a in np.linspace(a0, a0 + 0.5 * np.pi, n_arc):
                pts.append((float(cx + r * np.cos(a)), float(cy + r * np.sin(a))))
        return cls(tuple(pts))

    @classmethod
    def spline(cls, points_m: tuple[tuple[float, float], ...], per_segment: int = 24) -> ClosedPath:
        """A closed Catmull-Rom spline through ``points_m`` (the line passes every point).

        Each span between two given points is sampled at ``per_segment`` vertices.
        """
        p = np.asarray(points_m, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
            raise ValueError("a spline needs at least 3 points (x, y)")
        u = np.linspace(0.0, 1.0, per_segment, endpoint=False)[:, None]
        out = []
        k = len(p)
        for i in range(k):
            p0, p1, p2, p3 = p[(i - 1) % k], p[i], p[(i + 1) % k], p[(i + 2) % k]
            out.append(
                0.5
                * (
                    2.0 * p1
                    + (p2 - p0) * u
                    + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u**2
                    + (3.0 * p1 - p0 - 3.0 * p2 + p3) * u**3
                )
            )
        return cls._of(np.vstack(out))

    def geometry(self) -> LineGeometry:
        """The arc-length parametrisation (arrays computed once; keep it)."""
        return LineGeometry(self)

    @property
    def length_m(self) -> float:
        """Total length, m."""
        return self.geometry().length_m

    def pose_at(self, s_m: float) -> tuple[float, float, float]:
        """Position (x, y) and heading (rad) at arc length ``s_m`` (wraps around)."""
        return self.geometry().pose(s_m)


class LineGeometry:
    """A :class:`ClosedPath` by arc length: positions, tangents and projections.

    Parameters
    ----------
    path : ClosedPath
    """

    def __init__(self, path: ClosedPath) -> None:
        pts = np.asarray(path.points_m, dtype=np.float64)
        seg = np.roll(pts, -1, axis=0) - pts
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        keep = lengths > 1e-9
        pts, seg, lengths = pts[keep], seg[keep], lengths[keep]
        self.path = path
        self.points_m: FloatArray = pts
        self._seg = seg
        self._len = lengths
        self._unit = seg / lengths[:, None]
        self._cum: FloatArray = np.concatenate(([0.0], np.cumsum(lengths)))
        self.length_m = float(self._cum[-1])

    def _segment(self, s_m: float) -> tuple[int, float]:
        s = s_m % self.length_m
        k = int(np.searchsorted(self._cum, s, side="right") - 1)
        k = min(max(k, 0), len(self._len) - 1)
        return k, s - float(self._cum[k])

    def position(self, s_m: float) -> FloatArray:
        """Point at arc length ``s_m`` (wraps around), m, shape (2,)."""
        k, f = self._segment(s_m)
        out: FloatArray = self.points_m[k] + f * self._unit[k]
        return out

    def tangent(self, s_m: float) -> FloatArray:
        """Unit direction of travel at ``s_m``, shape (2,).

        Blended linearly between neighbouring segments over their middle half, so it
        turns smoothly along a finely sampled curve.
        """
        k, f = self._segment(s_m)
        u = f / self._len[k]
        t = self._unit[k]
        if u < 0.5:
            other, w = self._unit[k - 1], 0.5 - u
        else:
            other, w = self._unit[(k + 1) % len(self._len)], u - 0.5
        v = (1.0 - w) * t + w * other
        out: FloatArray = v / max(float(np.hypot(v[0], v[1])), 1e-12)
        return out

    def pose(self, s_m: float) -> tuple[float, float, float]:
        """Position (x, y) and heading (rad) at ``s_m``."""
        p = self.position(s_m)
        t = self.tangent(s_m)
        return float(p[0]), float(p[1]), math.atan2(float(t[1]), float(t[0]))

    def wrap(self, s_m: float) -> float:
        """``s_m`` brought into [0, length), m."""
        return s_m % self.length_m

    def project(
        self, xy_m: FloatArray, *, near_s_m: float | None = None, window_m: float = 0.5
    ) -> tuple[float, float]:
        """Arc length of the point of the line nearest ``xy_m`` and the signed offset to it.

        Parameters
        ----------
        xy_m : ndarray of shape (2,)
            A point, m.
        near_s_m : float, optional
            Search only within ``window_m`` of this arc length (along the line): where a
            figure-8 crosses itself the right branch is the one the robot is on.
        window_m : float
            Half-width of that search window, m.

        Returns
        -------
        s_m, offset_m : float
            Arc length in [0, length) and the offset, m (positive to the left of the
            direction of travel).
        """
        p = np.asarray(xy_m, dtype=np.float64)
        rel = p[None, :] - self.points_m
        f = np.clip(np.einsum("ij,ij->i", rel, self._unit), 0.0, self._len)
        foot = self.points_m + f[:, None] * self._unit
        d2 = np.sum((p[None, :] - foot) ** 2, axis=1)
        if near_s_m is not None:
            mid = self._cum[:-1] + f
            along = np.abs(
                (mid - near_s_m + 0.5 * self.length_m) % self.length_m - 0.5 * self.length_m
            )
            d2 = np.where(along <= window_m, d2, np.inf)
            if not np.isfinite(d2).any():
                d2 = np.sum((p[None, :] - foot) ** 2, axis=1)
        k = int(np.argmin(d2))
        s = float(self._cum[k] + f[k])
        u = self._unit[k]
        r = p - foot[k]
        offset = float(u[0] * r[1] - u[1] * r[0])
        return s % self.length_m, offset

    def bounds_m(self) -> tuple[float, float, float, float]:
        """Bounding box of the line: x_min, y_min, x_max, y_max, m."""
        lo = self.points_m.min(axis=0)
        hi = self.points_m.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def min_turn_radius_m(self) -> float:
        """The tightest turn of the line (radius from the heading change per length), m."""
        turn = np.arctan2(
            self._unit[:, 0] * np.roll(self._unit, -1, axis=0)[:, 1]
            - self._unit[:, 1] * np.roll(self._unit, -1, axis=0)[:, 0],
            np.einsum("ij,ij->i", self._unit, np.roll(self._unit, -1, axis=0)),
        )
        ds = 0.5 * (self._len + np.roll(self._len, -1))
        k = np.abs(turn) / np.maximum(ds, 1e-12)
        kmax = float(k.max())
        return math.inf if kmax <= 0.0 else 1.0 / kmax
