# ruff: noqa: PLR1730  (an ``if`` beats the builtin ``min`` call in the hot path)
"""The collision checker's hot path: closures over plain float tuples, no numpy.

The planner calls these about a hundred thousand times a second through OMPL's Python
callbacks, so every shape's parameters are unpacked once into tuples and the distance
maths is written out inline (the same formulas as the shapes' ``distance_m``, which the
tests compare them with). A bounding sphere per shape skips the far ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from navlab.plan.shapes import BoxObstacle, CylinderObstacle, HoopGeometry

__all__ = ["Kernels", "make_kernels"]

PointFn = Callable[[float, float, float], float]
FreeFn = Callable[[float, float, float], bool]
MotionFn = Callable[[float, float, float, float, float, float], bool]


class Kernels:
    """The three checks of one world: clearance, free point, free segment."""

    __slots__ = ("clearance", "is_free", "motion_free")

    def __init__(self, clearance: PointFn, is_free: FreeFn, motion_free: MotionFn) -> None:
        self.clearance = clearance
        self.is_free = is_free
        self.motion_free = motion_free


def make_kernels(
    bounds_min: Sequence[float],
    bounds_max: Sequence[float],
    hoops: Sequence[HoopGeometry],
    obstacles: Sequence[BoxObstacle | CylinderObstacle],
    inflate: float,
    min_step: float,
) -> Kernels:
    """Build the checks for shapes inflated by ``inflate`` (m) inside the given box.

    ``motion_free`` traces spheres: from a point with clearance ``c`` the whole ball of
    radius ``c`` is free (every distance is 1-Lipschitz), so it steps ``c`` along the
    segment and accepts when it reaches the end. A sample closer than ``min_step`` (m)
    to an inflated surface rejects the segment; an accepted segment therefore has
    clearance >= 0 everywhere, with no gap between samples.
    """
    x0, y0, z0 = (float(v) for v in bounds_min)
    x1, y1, z1 = (float(v) for v in bounds_max)
    tori = tuple(
        (*h.centre_m, *h.normal, h.major_radius_m, h.minor_radius_m, h.bound_radius_m)
        for h in hoops
    )
    boxes = tuple(
        (
            *o.centre_m,
            math.cos(o.yaw_rad),
            math.sin(o.yaw_rad),
            0.5 * o.size_m[0],
            0.5 * o.size_m[1],
            0.5 * o.size_m[2],
            o.bound_radius_m,
        )
        for o in obstacles
        if isinstance(o, BoxObstacle)
    )
    cylinders = tuple(
        (*o.centre_m, 0.5 * (o.z_max_m - o.z_min_m), o.radius_m, o.bound_radius_m)
        for o in obstacles
        if isinstance(o, CylinderObstacle)
    )
    sqrt = math.sqrt

    def clearance(x: float, y: float, z: float) -> float:
        best = min(x - x0, x1 - x, y - y0, y1 - y, z - z0, z1 - z)
        for cx, cy, cz, nx, ny, nz, big_r, r, bound in tori:
            dx, dy, dz = x - cx, y - cy, z - cz
            d2 = dx * dx + dy * dy + dz * dz
            lim = best + bound
            if lim > 0.0 and d2 >= lim * lim:
                continue  # even the bounding sphere is farther than the best so far
            h = dx * nx + dy * ny + dz * nz
            rho2 = d2 - h * h
            a = (sqrt(rho2) if rho2 > 0.0 else 0.0) - big_r
            d = sqrt(a * a + h * h) - r
            if d < best:
                best = d
        for cx, cy, cz, c, s, hx, hy, hz, bound in boxes:
            dx, dy, dz = x - cx, y - cy, z - cz
            lim = best + bound
            if lim > 0.0 and dx * dx + dy * dy + dz * dz >= lim * lim:
                continue
            qx = abs(c * dx + s * dy) - hx
            qy = abs(c * dy - s * dx) - hy
            qz = abs(dz) - hz
            inside = max(qx, qy, qz)
            if inside >= 0.0:
                ox = qx if qx > 0.0 else 0.0
                oy = qy if qy > 0.0 else 0.0
                oz = qz if qz > 0.0 else 0.0
                d = sqrt(ox * ox + oy * oy + oz * oz)
            else:
                d = inside
            if d < best:
                best = d
        for cx, cy, cz, hz, radius, bound in cylinders:
            dx, dy, dz = x - cx, y - cy, z - cz
            lim = best + bound
            if lim > 0.0 and dx * dx + dy * dy + dz * dz >= lim * lim:
                continue
            dr = sqrt(dx * dx + dy * dy) - radius
            dzz = abs(dz) - hz
            if dr >= 0.0 or dzz >= 0.0:
                o_r = dr if dr > 0.0 else 0.0
                o_z = dzz if dzz > 0.0 else 0.0
                d = sqrt(o_r * o_r + o_z * o_z)
            else:
                d = max(dr, dzz)
            if d < best:
                best = d
        return best - inflate

    lo_x, hi_x, lo_y, hi_y = x0 + inflate, x1 - inflate, y0 + inflate, y1 - inflate
    lo_z, hi_z = z0 + inflate, z1 - inflate
    tori_free = tuple(
        (cx, cy, cz, nx, ny, nz, big_r, r + inflate, (bound + inflate) ** 2)
        for cx, cy, cz, nx, ny, nz, big_r, r, bound in tori
    )
    boxes_free = tuple(
        (cx, cy, cz, c, s, hx, hy, hz, (bound + inflate) ** 2)
        for cx, cy, cz, c, s, hx, hy, hz, bound in boxes
    )
    cylinders_free = tuple(
        (cx, cy, cz, hz, radius, (bound + inflate) ** 2)
        for cx, cy, cz, hz, radius, bound in cylinders
    )
    inflate2 = inflate * inflate

    def is_free(x: float, y: float, z: float) -> bool:
        if not (lo_x <= x <= hi_x and lo_y <= y <= hi_y and lo_z <= z <= hi_z):
            return False
        for cx, cy, cz, nx, ny, nz, big_r, r_in, bound2 in tori_free:
            dx, dy, dz = x - cx, y - cy, z - cz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= bound2:
                continue
            h = dx * nx + dy * ny + dz * nz
            rho2 = d2 - h * h
            a = (sqrt(rho2) if rho2 > 0.0 else 0.0) - big_r
            if a * a + h * h < r_in * r_in:
                return False
        for cx, cy, cz, c, s, hx, hy, hz, bound2 in boxes_free:
            dx, dy, dz = x - cx, y - cy, z - cz
            if dx * dx + dy * dy + dz * dz >= bound2:
                continue
            qx = abs(c * dx + s * dy) - hx
            qy = abs(c * dy - s * dx) - hy
            qz = abs(dz) - hz
            if qx < 0.0 and qy < 0.0 and qz < 0.0:
                return False
            ox = qx if qx > 0.0 else 0.0
            oy = qy if qy > 0.0 else 0.0
            oz = qz if qz > 0.0 else 0.0
            if ox * ox + oy * oy + oz * oz < inflate2:
                return False
        for cx, cy, cz, hz, radius, bound2 in cylinders_free:
            dx, dy, dz = x - cx, y - cy, z - cz
            if dx * dx + dy * dy + dz * dz >= bound2:
                continue
            dr = sqrt(dx * dx + dy * dy) - radius
            dzz = abs(dz) - hz
            if dr < 0.0 and dzz < 0.0:
                return False
            o_r = dr if dr > 0.0 else 0.0
            o_z = dzz if dzz > 0.0 else 0.0
            if o_r * o_r + o_z * o_z < inflate2:
                return False
        return True

    def motion_free(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> bool:
        ux, uy, uz = bx - ax, by - ay, bz - az
        length = sqrt(ux * ux + uy * uy + uz * uz)
        if length == 0.0:
            return clearance(ax, ay, az) >= 0.0
        ux, uy, uz = ux / length, uy / length, uz / length
        t = 0.0
        while True:
            c = clearance(ax + t * ux, ay + t * uy, az + t * uz)
            if c < min_step:
                return False
            t += c
            if t >= length:
                return True

    return Kernels(clearance, is_free, motion_free)
