"""Figures of a course: the planned legs, the flown path, hoops and obstacles, top and side.

Like the paper's figures of its RRT* paths (V-REP screenshots), drawn from arrays: the
caller passes points and outlines, nothing here knows about arenas or planners.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

__all__ = ["CourseHoop", "CourseObstacle", "course_figure"]

FloatArray = NDArray[np.float64]

_LEG_STYLE = {"approach": ("C0", "-"), "through": ("C3", "-"), "away": ("C2", "-")}


@dataclass(frozen=True, slots=True)
class CourseHoop:
    """A hoop to draw: centre and axis (world, m), inner and outer radius (m), a label."""

    centre_m: tuple[float, float, float]
    normal: tuple[float, float, float]
    inner_radius_m: float
    outer_radius_m: float
    label: str = ""

    def ring(self, radius_m: float, n: int = 120) -> FloatArray:
        """Points of the circle of ``radius_m`` in the hoop's plane, shape (n, 3), m."""
        axis = np.asarray(self.normal, dtype=np.float64)
        axis /= np.linalg.norm(axis)
        up = np.array([0.0, 0.0, 1.0])
        side = np.cross(up, axis)
        side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1, 0, 0])
        top = np.cross(axis, side)
        t = np.linspace(0.0, 2.0 * np.pi, n)
        ring: FloatArray = np.asarray(self.centre_m) + radius_m * (
            np.cos(t)[:, None] * side + np.sin(t)[:, None] * top
        )
        return ring


@dataclass(frozen=True, slots=True)
class CourseObstacle:
    """An obstacle to draw: its footprint polygon (K, 2) on the floor, m, and its height, m."""

    footprint_m: FloatArray
    height_m: float


def course_figure(
    legs: Sequence[tuple[str, ArrayLike]],
    hoops: Sequence[CourseHoop],
    obstacles: Sequence[CourseObstacle] = (),
    *,
    flown_m: ArrayLike | None = None,
    view: Literal["top", "side"] = "top",
    title: str = "",
) -> Figure:
    """The planned legs and the flown path among the hoops and obstacles.

    Parameters
    ----------
    legs : sequence of (kind, array_like of shape (N, 3))
        Planned legs, kind ``"approach"``, ``"through"`` or ``"away"``, world frame, m.
    hoops : sequence of CourseHoop
    obstacles : sequence of CourseObstacle
    flown_m : array_like of shape (T, 3), optional
        The drone's true path, m.
    view : {"top", "side"}
        x–y seen from above, or x–z seen from −y.
    title : str
    """
    ax_i, ax_j = (0, 1) if view == "top" else (0, 2)
    fig = Figure(figsize=(8.0, 6.0 if view == "top" else 4.5), layout="constrained")
    ax = fig.subplots()
    for k, obstacle in enumerate(obstacles):
        poly = np.asarray(obstacle.footprint_m, dtype=np.float64).reshape(-1, 2)
        label = "obstacle" if k == 0 else None
        if view == "top":
            ax.fill(poly[:, 0], poly[:, 1], color="0.55", alpha=0.6, label=label)
        else:
            x0, x1 = float(poly[:, 0].min()), float(poly[:, 0].max())
            ax.fill([x0, x1, x1, x0], [0, 0, obstacle.height_m, obstacle.height_m],
                    color="0.55", alpha=0.6, label=label)  # fmt: skip
    for k, hoop in enumerate(hoops):
        for radius in (hoop.inner_radius_m, hoop.outer_radius_m):
            ring = hoop.ring(radius)
            ax.plot(ring[:, ax_i], ring[:, ax_j], color="0.15", linewidth=1.2,
                    label="hoop" if k == 0 and radius == hoop.inner_radius_m else None)  # fmt: skip
        if hoop.label:
            ax.annotate(hoop.label, (hoop.centre_m[ax_i], hoop.centre_m[ax_j]),
                        textcoords="offset points", xytext=(6, 6), fontsize=9)  # fmt: skip
    shown: set[str] = set()
    for kind, points in legs:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        color, style = _LEG_STYLE.get(kind, ("C4", "-"))
        ax.plot(p[:, ax_i], p[:, ax_j], color=color, linestyle=style, linewidth=1.6, alpha=0.8,
                label=None if kind in shown else f"plan: {kind}")  # fmt: skip
        shown.add(kind)
    if flown_m is not None:
        f = np.asarray(flown_m, dtype=np.float64).reshape(-1, 3)
        ax.plot(f[:, ax_i], f[:, ax_j], color="black", linewidth=0.8, linestyle="--",
                label="flown (truth)")  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)" if view == "top" else "z (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(title or f"Through the hoops: {'top' if view == 'top' else 'side'} view")
    return fig
