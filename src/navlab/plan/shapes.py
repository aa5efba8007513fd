"""The shapes a drone plans around: hoops (tori), yawed boxes and vertical cylinders.

Each shape gives its exact signed Euclidean distance (:meth:`distance_m`: positive
outside, negative inside, 1-Lipschitz) in plain float maths, and a bounding sphere
that lets the world's checker skip it cheaply. The world (:mod:`navlab.plan.world`)
inflates them by the drone's radius plus a margin.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from navlab.plan.errors import WorldError

__all__ = ["BoxObstacle", "CylinderObstacle", "HoopGeometry", "Obstacle", "Vec3"]

Vec3 = tuple[float, float, float]
"""A point or direction in the world frame (x, y, z), m or unitless."""


def _vec(value: Sequence[float], n: int, where: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError) as err:
        raise WorldError(f"{where} must be {n} numbers, got {value!r}") from err
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise WorldError(f"{where} must be {n} finite numbers, got {value!r}")
    return out


def _positive(value: float, where: str) -> float:
    out = float(value)
    if not (math.isfinite(out) and out > 0.0):
        raise WorldError(f"{where} must be > 0, got {value!r}")
    return out


@dataclass(frozen=True, slots=True)
class HoopGeometry:
    """A hoop to fly through: a torus around its axis.

    Parameters
    ----------
    centre_m : (3,) floats
        Centre of the opening, m.
    normal : (3,) floats
        Direction of the axis, the way through (normalised here).
    inner_radius_m : float
        Radius of the opening (to the inside of the tube), m.
    tube_m : float
        Diameter of the tube, m. The torus has major radius ``inner + tube/2`` and
        minor radius ``tube/2``.
    id : int
        The hoop's id (what a flight order names).
    """

    centre_m: Vec3
    normal: Vec3
    inner_radius_m: float
    tube_m: float = 0.03
    id: int = 0

    def __post_init__(self) -> None:
        where = f"hoop {self.id}"
        centre = _vec(self.centre_m, 3, f"{where}: centre_m")
        nx, ny, nz = _vec(self.normal, 3, f"{where}: normal")
        norm = math.sqrt(nx * nx + ny * ny + nz * nz)
        if norm < 1e-9:
            raise WorldError(f"{where}: normal must be a nonzero vector, got {self.normal!r}")
        object.__setattr__(self, "centre_m", centre)
        object.__setattr__(self, "normal", (nx / norm, ny / norm, nz / norm))
        object.__setattr__(
            self, "inner_radius_m", _positive(self.inner_radius_m, f"{where}: inner_radius_m")
        )
        object.__setattr__(self, "tube_m", _positive(self.tube_m, f"{where}: tube_m"))

    @property
    def major_radius_m(self) -> float:
        """Radius of the tube's centre circle, m."""
        return self.inner_radius_m + 0.5 * self.tube_m

    @property
    def minor_radius_m(self) -> float:
        """Radius of the tube, m."""
        return 0.5 * self.tube_m

    @property
    def bound_radius_m(self) -> float:
        """Radius of a sphere about the centre that holds the whole torus, m."""
        return self.inner_radius_m + self.tube_m

    def point_on_axis(self, offset_m: float) -> Vec3:
        """The point ``offset_m`` along the axis from the centre (negative: before it), m."""
        (cx, cy, cz), (nx, ny, nz) = self.centre_m, self.normal
        return (cx + offset_m * nx, cy + offset_m * ny, cz + offset_m * nz)

    def distance_m(self, x: float, y: float, z: float) -> float:
        """Signed distance from the point (m) to the torus surface, m (negative inside).

        With ``d = p - c``, axial ``h = d·n`` and radial ``ρ = |d - h n|``:
        ``sqrt((ρ - R)² + h²) - r`` for major radius R and minor radius r.
        """
        (cx, cy, cz), (nx, ny, nz) = self.centre_m, self.normal
        dx, dy, dz = x - cx, y - cy, z - cz
        h = dx * nx + dy * ny + dz * nz
        rho = math.sqrt(max(dx * dx + dy * dy + dz * dz - h * h, 0.0))
        a = rho - self.major_radius_m
        return math.sqrt(a * a + h * h) - self.minor_radius_m

    def opening_offset_m(self, p: Sequence[float], q: Sequence[float]) -> float | None:
        """Where the segment ``p → q`` crosses the hoop's plane, as a distance from the centre.

        Parameters
        ----------
        p, q : (3,) floats
            The segment's ends, m.

        Returns
        -------
        float or None
            Distance from the centre to the crossing point within the plane, m; None when
            the segment does not cross the plane (both ends strictly on one side).
        """
        (cx, cy, cz), (nx, ny, nz) = self.centre_m, self.normal
        hp = (p[0] - cx) * nx + (p[1] - cy) * ny + (p[2] - cz) * nz
        hq = (q[0] - cx) * nx + (q[1] - cy) * ny + (q[2] - cz) * nz
        if (hp > 0.0 and hq > 0.0) or (hp < 0.0 and hq < 0.0) or hp == hq:
            return None
        t = hp / (hp - hq)
        x = p[0] + t * (q[0] - p[0]) - cx
        y = p[1] + t * (q[1] - p[1]) - cy
        z = p[2] + t * (q[2] - p[2]) - cz
        return math.sqrt(x * x + y * y + z * z)


@dataclass(frozen=True, slots=True)
class BoxObstacle:
    """A box, yawed about the vertical through its centre.

    Parameters
    ----------
    centre_m : (3,) floats
        Centre of the box, m.
    size_m : (3,) floats
        Side lengths along the box's own x, y and z, m.
    yaw_rad : float
        Rotation of the box's x side from world +x about +z, rad.
    """

    centre_m: Vec3
    size_m: Vec3
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_m", _vec(self.centre_m, 3, "box: centre_m"))
        size = _vec(self.size_m, 3, "box: size_m")
        if min(size) <= 0.0:
            raise WorldError(f"box: size_m must be > 0 on every axis, got {list(size)}")
        object.__setattr__(self, "size_m", size)
        object.__setattr__(self, "yaw_rad", float(self.yaw_rad))

    @property
    def bound_radius_m(self) -> float:
        """Half the box's diagonal: a sphere about the centre that holds it, m."""
        sx, sy, sz = self.size_m
        return 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)

    def distance_m(self, x: float, y: float, z: float) -> float:
        """Signed distance from the point (m) to the box surface, m (negative inside).

        In the box frame ``q = |p_local| - size/2``:
        ``|max(q, 0)| + min(max(q_x, q_y, q_z), 0)``.
        """
        cx, cy, cz = self.centre_m
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx, dy = x - cx, y - cy
        qx = abs(c * dx + s * dy) - 0.5 * self.size_m[0]
        qy = abs(-s * dx + c * dy) - 0.5 * self.size_m[1]
        qz = abs(z - cz) - 0.5 * self.size_m[2]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, qy, qz), 0.0)


@dataclass(frozen=True, slots=True)
class CylinderObstacle:
    """A vertical cylinder (a pole, a column).

    Parameters
    ----------
    centre_xy_m : (2,) floats
        Its axis on the floor plan, m.
    radius_m : float
        Its radius, m.
    z_min_m, z_max_m : float
        Its bottom and top, m.
    """

    centre_xy_m: tuple[float, float]
    radius_m: float
    z_min_m: float
    z_max_m: float

    def __post_init__(self) -> None:
        cx, cy = _vec(self.centre_xy_m, 2, "cylinder: centre_xy_m")
        object.__setattr__(self, "centre_xy_m", (cx, cy))
        object.__setattr__(self, "radius_m", _positive(self.radius_m, "cylinder: radius_m"))
        lo, hi = float(self.z_min_m), float(self.z_max_m)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise WorldError(f"cylinder: z_min_m {lo} must be below z_max_m {hi}")
        object.__setattr__(self, "z_min_m", lo)
        object.__setattr__(self, "z_max_m", hi)

    @property
    def centre_m(self) -> Vec3:
        """Centre of the cylinder (mid-height on its axis), m."""
        return (*self.centre_xy_m, 0.5 * (self.z_min_m + self.z_max_m))

    @property
    def bound_radius_m(self) -> float:
        """Radius of a sphere about :attr:`centre_m` that holds the cylinder, m."""
        half = 0.5 * (self.z_max_m - self.z_min_m)
        return math.sqrt(self.radius_m * self.radius_m + half * half)

    def distance_m(self, x: float, y: float, z: float) -> float:
        """Signed distance from the point (m) to the cylinder surface, m (negative inside).

        With radial ``d_r = |p_xy - c_xy| - radius`` and axial ``d_z = |z - z_mid| - h/2``:
        ``|(max(d_r, 0), max(d_z, 0))| + min(max(d_r, d_z), 0)``.
        """
        cx, cy = self.centre_xy_m
        dr = math.hypot(x - cx, y - cy) - self.radius_m
        dz = abs(z - 0.5 * (self.z_min_m + self.z_max_m)) - 0.5 * (self.z_max_m - self.z_min_m)
        o_r, o_z = max(dr, 0.0), max(dz, 0.0)
        return math.sqrt(o_r * o_r + o_z * o_z) + min(max(dr, dz), 0.0)


Obstacle = BoxObstacle | CylinderObstacle
"""Any obstacle a :class:`~navlab.plan.world.PlanningWorld` holds besides its hoops."""
