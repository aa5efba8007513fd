"""The control loop's sample time, as the paper budgets it.

Singh et al. run the position PID once per camera frame plus its own computation
and a safety buffer: ``T = 1/fps + t_pid + t_buffer``. navlab's PID takes well under
a millisecond, so T is essentially the frame period.

References
----------
.. [1] Singh et al., "Vision-based indoor localization of nano drones in controlled
   environment with its applications" (the 100 ms PID loop of their latency budget).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["SampleTime", "sample_time_s"]


def _check(name: str, value: float, *, positive: bool = False) -> None:
    ok = math.isfinite(value) and (value > 0.0 if positive else value >= 0.0)
    if not ok:
        bound = "> 0" if positive else ">= 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")


@dataclass(frozen=True, slots=True)
class SampleTime:
    """A loop sample-time budget, s.

    Attributes
    ----------
    fps : float
        Camera frame rate, frames/s.
    frame_s : float
        Frame period ``1/fps``, s.
    pid_s : float
        PID computation time, s.
    buffer_s : float
        Safety buffer, s.
    total_s : float
        ``frame_s + pid_s + buffer_s``, s.

    Raises
    ------
    ValueError
        A negative or non-finite time, ``fps <= 0``, or fields that do not add up.

    Examples
    --------
    >>> SampleTime.from_fps(25.0, 0.01).total_s
    0.05
    """

    fps: float
    frame_s: float
    pid_s: float
    buffer_s: float
    total_s: float

    def __post_init__(self) -> None:
        _check("SampleTime.fps", self.fps, positive=True)
        for name in ("frame_s", "pid_s", "buffer_s", "total_s"):
            _check(f"SampleTime.{name}", getattr(self, name))
        if not math.isclose(self.frame_s, 1.0 / self.fps, rel_tol=1e-9):
            raise ValueError(
                f"SampleTime.frame_s must be 1/fps = {1.0 / self.fps}, got {self.frame_s}"
            )
        total = self.frame_s + self.pid_s + self.buffer_s
        if not math.isclose(self.total_s, total, rel_tol=1e-9, abs_tol=1e-15):
            raise ValueError(f"SampleTime.total_s must be {total}, got {self.total_s}")

    @classmethod
    def from_fps(cls, fps: float, pid_s: float, buffer_s: float = 0.0) -> SampleTime:
        """The budget for a camera at ``fps`` frames/s and the given PID and buffer times (s)."""
        _check("fps", fps, positive=True)
        _check("pid_s", pid_s)
        _check("buffer_s", buffer_s)
        frame = 1.0 / fps
        return cls(fps, frame, pid_s, buffer_s, frame + pid_s + buffer_s)

    def to_json(self) -> dict[str, float]:
        """The fields as a JSON-ready dict (seconds and frames/s)."""
        return {
            "fps": self.fps,
            "frame_s": self.frame_s,
            "pid_s": self.pid_s,
            "buffer_s": self.buffer_s,
            "total_s": self.total_s,
        }


def sample_time_s(fps: float, pid_time_s: float, buffer_s: float = 0.0) -> float:
    """Loop sample time ``1/fps + pid_time_s + buffer_s``, s.

    Parameters
    ----------
    fps : float
        Camera frame rate, frames/s (> 0).
    pid_time_s : float
        PID computation time, s (>= 0).
    buffer_s : float
        Safety buffer, s (>= 0).

    Returns
    -------
    float
        Sample time, s.

    Raises
    ------
    ValueError
        ``fps <= 0`` or a negative / non-finite time; the message names the argument.

    Examples
    --------
    >>> sample_time_s(20.0, 0.0, 0.05)
    0.1
    """
    _check("fps", fps, positive=True)
    _check("pid_time_s", pid_time_s)
    _check("buffer_s", buffer_s)
    return 1.0 / fps + pid_time_s + buffer_s
