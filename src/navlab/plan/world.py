"""The world a path is planned in: a flyable box, hoops and obstacles, the drone as a sphere.

Clearance is measured from the drone sphere's surface plus a safety margin: a point is
free when every shape and every face of the box is at least ``drone_radius_m +
margin_m`` away from it. All distances are exact (see :mod:`navlab.plan.shapes`), so a
segment is checked by sphere tracing rather than by sampling at a fixed resolution.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from navlab.plan._check_kernels import Kernels, make_kernels
from navlab.plan.errors import WorldError
from navlab.plan.shapes import BoxObstacle, CylinderObstacle, HoopGeometry, Obstacle, Vec3

__all__ = ["PlanningWorld"]


def _fmt(p: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in p) + ")"


@dataclass(frozen=True, slots=True)
class PlanningWorld:
    """Hoops and obstacles inside a flyable box, for a drone of a given size.

    Parameters
    ----------
    bounds_min_m, bounds_max_m : (3,) floats
        Lowest and highest corners of the flyable box (floor and ceiling in z), m.
    hoops : tuple of HoopGeometry
        The hoops (obstacles themselves, and the gates of :func:`~navlab.plan.plan_hoops`).
    obstacles : tuple of BoxObstacle or CylinderObstacle
        Everything else to keep clear of.
    drone_radius_m : float
        The drone as a sphere, propellers included, m.
    margin_m : float
        Clearance kept beyond the drone's sphere, m.
    approach_m : float
        Distance of a hoop's entry and exit points from its centre, along its axis, m.

    Raises
    ------
    WorldError
        Also a ``ValueError``; names the field: empty or inverted bounds, a negative size,
        two hoops with one id, a hoop too small for the drone ("hoop 2: inner radius
        0.10 m is not larger than the drone's radius plus margin 0.12 m"), a hoop whose
        centre, entry or exit point is outside the box or blocked.
    """

    bounds_min_m: Vec3
    bounds_max_m: Vec3
    hoops: tuple[HoopGeometry, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    drone_radius_m: float = 0.08
    margin_m: float = 0.04
    approach_m: float = 0.35
    _kernels: Kernels = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lo = tuple(float(v) for v in self.bounds_min_m)
        hi = tuple(float(v) for v in self.bounds_max_m)
        if len(lo) != 3 or len(hi) != 3:
            raise WorldError("bounds_min_m and bounds_max_m must have 3 values each")
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise WorldError(f"bounds_min_m {_fmt(lo)} must be below bounds_max_m {_fmt(hi)}")
        if not (math.isfinite(self.drone_radius_m) and self.drone_radius_m > 0.0):
            raise WorldError(f"drone_radius_m must be > 0, got {self.drone_radius_m}")
        if not (math.isfinite(self.margin_m) and self.margin_m >= 0.0):
            raise WorldError(f"margin_m must be >= 0, got {self.margin_m}")
        if not (math.isfinite(self.approach_m) and self.approach_m > 0.0):
            raise WorldError(f"approach_m must be > 0, got {self.approach_m}")
        hoops, obstacles = tuple(self.hoops), tuple(self.obstacles)
        for k, ob in enumerate(obstacles):
            if not isinstance(ob, BoxObstacle | CylinderObstacle):
                raise WorldError(f"obstacles[{k}] must be a BoxObstacle or CylinderObstacle")
        object.__setattr__(self, "bounds_min_m", lo)
        object.__setattr__(self, "bounds_max_m", hi)
        object.__setattr__(self, "hoops", hoops)
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(
            self,
            "_kernels",
            make_kernels(lo, hi, hoops, obstacles, self.inflate_m, self.min_step_m),
        )
        self._check_hoops()

    def _check_hoops(self) -> None:
        seen: set[int] = set()
        inflate = self.inflate_m
        for hoop in self.hoops:
            if hoop.id in seen:
                raise WorldError(f"hoops: two hoops have id {hoop.id}")
            seen.add(hoop.id)
            if hoop.inner_radius_m <= inflate:
                raise WorldError(
                    f"hoop {hoop.id}: inner radius {hoop.inner_radius_m:.2f} m is not larger "
                    f"than the drone's radius plus margin {inflate:.2f} m"
                )
            for name, offset in (
                ("centre", 0.0),
                ("entry point", -self.approach_m),
                ("exit point", self.approach_m),
            ):
                p = hoop.point_on_axis(offset)
                inside = all(
                    a + inflate <= v <= b - inflate
                    for a, v, b in zip(self.bounds_min_m, p, self.bounds_max_m, strict=True)
                )
                if not inside:
                    raise WorldError(
                        f"hoop {hoop.id}: {name} {_fmt(p)} is outside the bounds "
                        f"{_fmt(self.bounds_min_m)}..{_fmt(self.bounds_max_m)} less the "
                        f"drone's radius plus margin {inflate:.2f} m"
                    )
            entry, exit_ = hoop.point_on_axis(-self.approach_m), hoop.point_on_axis(self.approach_m)
            if not self.motion_free(entry, exit_):
                worst = self.path_clearance_m([entry, exit_])
                raise WorldError(
                    f"hoop {hoop.id}: the way through from {_fmt(entry)} to {_fmt(exit_)} is "
                    f"blocked (clearance {worst:.3f} m)"
                )

    @property
    def inflate_m(self) -> float:
        """Drone radius plus margin: how far a free point stays from every surface, m."""
        return self.drone_radius_m + self.margin_m

    @property
    def min_step_m(self) -> float:
        """Smallest step of the segment check: 1/20 of the margin, at least 0.5 mm, m.

        A segment passing closer than this to an inflated surface is refused, so the
        segment check is conservative by at most this much, and never misses a contact.
        """
        return max(self.margin_m / 20.0, 5e-4)

    def hoop(self, hoop_id: int) -> HoopGeometry:
        """The hoop with this id.

        Raises
        ------
        WorldError
            If there is none (naming the ids there are).
        """
        for hoop in self.hoops:
            if hoop.id == hoop_id:
                return hoop
        known = ", ".join(str(h.id) for h in self.hoops) or "none"
        raise WorldError(f"order: no hoop {hoop_id} (hoops: {known})")

    def clearance_m(self, x: float, y: float, z: float) -> float:
        """Signed distance from the drone sphere's surface plus margin to the nearest thing, m.

        The nearest of every hoop, obstacle and face of the box; negative when the
        drone (with its margin) overlaps one.
        """
        return self._kernels.clearance(float(x), float(y), float(z))

    def is_free(self, x: float, y: float, z: float) -> bool:
        """Whether the drone, centred at the point (m), keeps its margin from everything."""
        return self._kernels.is_free(float(x), float(y), float(z))

    def motion_free(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """Whether the straight flight from ``a`` to ``b`` (each (3,), m) keeps the margin.

        Exact: sphere tracing steps by the clearance, so no contact hides between samples;
        a segment within :attr:`min_step_m` of an inflated surface counts as blocked.
        """
        return self._kernels.motion_free(
            float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]), float(b[2])
        )

    def path_clearance_m(self, points: ArrayLike, *, step_m: float = 0.005) -> float:
        """Smallest clearance along a polyline, sampled every ``step_m`` or closer, m.

        Parameters
        ----------
        points : array_like of shape (N, 3)
            The polyline's vertices, m (N >= 1).
        step_m : float
            Largest spacing of the samples on each segment, m; the true minimum is at
            most ``step_m / 2`` below the result (distances are 1-Lipschitz).

        Returns
        -------
        float
            The minimum of :meth:`clearance_m` over the samples, m.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
            raise WorldError(f"points must have shape (N, 3), got {pts.shape}")
        if not step_m > 0.0:
            raise WorldError(f"step_m must be > 0, got {step_m}")
        clearance = self._kernels.clearance
        rows = pts.tolist()
        best = clearance(*rows[0])
        for (ax, ay, az), (bx, by, bz) in itertools.pairwise(rows):
            n = max(1, math.ceil(math.dist((ax, ay, az), (bx, by, bz)) / step_m))
            for k in range(1, n + 1):
                t = k / n
                c = clearance(ax + t * (bx - ax), ay + t * (by - ay), az + t * (bz - az))
                best = min(best, c)
        return best
