"""Orientations as viewers want them: quaternions, and each drone's heading in the world.

Shared by the Foxglove scene (:mod:`navlab.viz.scene`), the live view and recording
(:mod:`navlab.runtime.publish`) and the rosbag2 writer (:mod:`navlab.viz.rosbag`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from navlab.msp import Telemetry

__all__ = ["HeadingTracker", "quaternion_from_matrix", "yaw_quaternion"]


def quaternion_from_matrix(r: ArrayLike) -> tuple[float, float, float, float]:
    """The unit quaternion of a rotation matrix (Shepperd's method).

    Parameters
    ----------
    r : array_like of shape (3, 3)
        A rotation matrix.

    Returns
    -------
    (x, y, z, w) : tuple of float
        The quaternion, ``w`` ≥ 0.

    Examples
    --------
    >>> quaternion_from_matrix(np.diag([1.0, -1.0, -1.0]))  # half a turn about x
    (1.0, 0.0, 0.0, 0.0)
    """
    m = np.asarray(r, dtype=np.float64)
    tr = float(np.trace(m))
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s
    else:
        k = int(np.argmax(np.diag(m)))
        i, j = (k + 1) % 3, (k + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + m[k, k] - m[i, i] - m[j, j], 0.0))
        v = [0.0, 0.0, 0.0]
        v[k] = 0.25 * s
        v[i] = (m[i, k] + m[k, i]) / s
        v[j] = (m[j, k] + m[k, j]) / s
        q = v[0], v[1], v[2], (m[j, i] - m[i, j]) / s
    x, y, z, w = (float(c) for c in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    sign = -1.0 if w < 0.0 else 1.0
    return sign * x / n + 0.0, sign * y / n + 0.0, sign * z / n + 0.0, sign * w / n + 0.0


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) of a turn by ``yaw_rad`` about the world's z axis."""
    return 0.0, 0.0, math.sin(0.5 * yaw_rad), math.cos(0.5 * yaw_rad)


class HeadingTracker:
    """Each drone's heading in the world frame from its telemetry, rad.

    A drone starts at its configured heading; its own heading (MSP_ATTITUDE, clockwise
    from north) then says how far it has turned since its first report, as the
    position controller reckons it.

    Parameters
    ----------
    headings_rad : sequence of float
        The configured start headings, counter-clockwise from world +x, rad.
    """

    def __init__(self, headings_rad: Sequence[float]) -> None:
        self._start = [float(h) for h in headings_rad]
        self._first: list[float | None] = [None] * len(self._start)

    def yaws(self, telemetry: Sequence[Telemetry | None]) -> list[float]:
        """Every drone's world yaw now, rad (its start heading before any report)."""
        out = []
        for i, start in enumerate(self._start):
            tel = telemetry[i] if i < len(telemetry) else None
            yaw = start
            if tel is not None and tel.attitude is not None:
                h = tel.attitude.value.heading_rad
                first = self._first[i]
                if first is None:
                    first = self._first[i] = h
                yaw -= h - first  # the telemetry's heading turns clockwise
            out.append(yaw)
        return out
