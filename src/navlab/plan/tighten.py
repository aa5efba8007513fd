"""Pull a collision-free polyline taut: a deterministic shortcut-and-relax pass.

OMPL's path simplifier shortcuts at random and stops early, often leaving paths 5–20 %
longer than the shortest one around the same obstacles (a detour over a pole's side,
say). This pass does what a string pulled tight would do, with no randomness and a
bounded amount of work:

1. *shortcut*: from each kept vertex jump to the farthest later vertex in plain sight;
2. *densify*: put points every ``length / pieces`` along the path;
3. *relax*: move each inner vertex toward the midpoint of its neighbours (the whole
   way, else half, else a quarter); when that brings it nearer a surface than
   ``skin``, push it back out along the clearance gradient, so vertices slide along
   the obstacles they wrap around. A move is kept when both new segments are free and
   the two segments together get shorter;

and repeats 2–3 then 1. The result stays in the homotopy class of its input (it goes
around the same side of everything): the planner still chooses the side.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

__all__ = ["Point", "shortcut", "tighten"]

Point = tuple[float, float, float]
Segment = Callable[[Point, Point], bool]
Clearance = Callable[[float, float, float], float]

_H = 1e-5  # finite-difference step of the clearance gradient, m


def shortcut(points: list[Point], free: Segment) -> list[Point]:
    """Keep only the vertices needed: from each, the farthest later one in plain sight.

    Parameters
    ----------
    points : list of (x, y, z)
        A polyline whose segments are free, m.
    free : callable
        ``free(a, b)``: whether the segment ``a → b`` is free.

    Returns
    -------
    list of (x, y, z)
        A sub-sequence of ``points`` with the same ends, no longer, still free.
    """
    out = [points[0]]
    i, last = 0, len(points) - 1
    while i < last:
        j = last
        while j > i + 1 and not free(points[i], points[j]):
            j -= 1
        out.append(points[j])
        i = j
    return out


def _densify(path: list[Point], pieces: int) -> list[Point]:
    """The polyline with points about every ``length / pieces``, its vertices kept."""
    total = sum(math.dist(a, b) for a, b in itertools.pairwise(path))
    if total == 0.0:
        return list(path)
    step = total / pieces
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(1, round(math.dist(a, b) / step))
        for k in range(1, n):
            t = k / n
            out.append(
                (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]))
            )
        out.append(b)
    return out


def _push_out(v: Point, clearance: Clearance, skin: float) -> Point:
    """``v`` moved along the clearance gradient until it is ``skin`` clear (one Newton step)."""
    x, y, z = v
    c = clearance(x, y, z)
    if c >= skin:
        return v
    gx = clearance(x + _H, y, z) - clearance(x - _H, y, z)
    gy = clearance(x, y + _H, z) - clearance(x, y - _H, z)
    gz = clearance(x, y, z + _H) - clearance(x, y, z - _H)
    norm = math.sqrt(gx * gx + gy * gy + gz * gz)
    if norm == 0.0:
        return v
    step = (skin - c) / norm
    return (x + step * gx, y + step * gy, z + step * gz)


def _relax(
    points: list[Point], free: Segment, clearance: Clearance, skin: float, sweeps: int
) -> None:
    for _ in range(sweeps):
        moved = False
        for i in range(1, len(points) - 1):
            a, v, b = points[i - 1], points[i], points[i + 1]
            mx, my, mz = (0.5 * (a[k] + b[k]) - v[k] for k in range(3))
            if mx * mx + my * my + mz * mz < 1e-12:  # already straight (to 1 µm)
                continue
            before = math.dist(a, v) + math.dist(v, b)
            for alpha in (1.0, 0.5, 0.25):
                w = _push_out(
                    (v[0] + alpha * mx, v[1] + alpha * my, v[2] + alpha * mz), clearance, skin
                )
                if math.dist(a, w) + math.dist(w, b) < before - 1e-9 and free(a, w) and free(w, b):
                    points[i] = w
                    moved = True
                    break
        if not moved:
            return


def tighten(
    points: list[Point],
    free: Segment,
    clearance: Clearance,
    *,
    skin: float,
    rounds: int = 4,
    pieces: int = 24,
    sweeps: int = 4,
) -> list[Point]:
    """Shorten a free polyline toward the shortest path around the same obstacles.

    Parameters
    ----------
    points : list of (x, y, z)
        A polyline whose segments are all free, m (at least 2 points).
    free : callable
        ``free(a, b)``: whether the segment ``a → b`` is free (exact, as
        :meth:`~navlab.plan.world.PlanningWorld.motion_free`).
    clearance : callable
        ``clearance(x, y, z)``, m (:meth:`~navlab.plan.world.PlanningWorld.clearance_m`).
    skin : float
        Clearance a vertex pushed off a surface keeps, m (above the segment check's
        smallest step, so that segments from it can pass).
    rounds : int
        Densify-relax-shortcut rounds.
    pieces : int
        Points per round along the path.
    sweeps : int
        Relaxation sweeps per round.

    Returns
    -------
    list of (x, y, z)
        A free polyline with the same ends, never longer than ``points``.
    """
    path = shortcut(points, free)
    for _ in range(rounds):
        if len(path) == 2:
            break
        _relax(path, free, clearance, skin, sweeps)  # coarse moves first: they carry far
        dense = _densify(path, pieces)
        _relax(dense, free, clearance, skin, sweeps)
        path = shortcut(dense, free)
    return path
