"""In-flight tuning experiments as drone controllers: a relay, a P-only sweep, a recorder.

Each wraps a :class:`~navlab.control.PositionController` and satisfies the pipeline's
:class:`~navlab.runtime.pipeline.DroneController` protocol, so the same experiment flies
in lockstep and against a real drone. The tuned axis is taken over by forcing its PID
(gains zeroed, the integrator set to the wanted output), so the stick mapping — tilt
limit, heading rotation, the altitude-hold quantiser — stays the controller's own; the
other two axes keep flying their PIDs.

Safety of the relay: bounded amplitude (the relay is ``trim ± d`` with ``d`` checked
against the output range), abort-and-hold (the axis's PID takes over again) if the drone
leaves a box around the setpoint, if a half-cycle's peak grows past a multiple of the
previous ones, or if the marker is lost; and a timeout.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.control.autotune import RelayResult, SweepPoint, oscillation_growth, relay_analysis
from navlab.control.pid import PidGains
from navlab.control.position import ControlOutput, PositionController
from navlab.msp import RcCommand

__all__ = [
    "ExperimentState",
    "RecordingController",
    "RelayExperiment",
    "RelaySettings",
    "SweepExperiment",
]

FloatArray = NDArray[np.float64]


class ExperimentState(StrEnum):
    """Where an experiment is."""

    WARMUP = "warmup"
    """Flying the PIDs until the hold settles (the integrators learn the trim)."""
    RUNNING = "running"
    """The experiment has the axis."""
    DONE = "done"
    """Finished on its criterion; the PID holds again."""
    TIMEOUT = "timeout"
    """Ran out of time without finishing; the PID holds again."""
    ABORTED = "aborted"
    """Stopped for safety; the PID holds again."""


@dataclass(frozen=True, slots=True)
class RelaySettings:
    """How a relay experiment runs.

    Attributes
    ----------
    amplitude : float
        d, the relay's half swing, the axis's output units (µs for x, y and MANUAL z;
        m/s of climb demand for ALT_HOLD z). Must lie inside the output range.
    hysteresis : float
        ε: the relay switches when the error crosses ±ε, m.
    warmup_s : float
        PID hold before the relay starts, s (the trim is learned here).
    timeout_s : float
        Longest relay run, s.
    box_m : float
        Abort if the drone is farther than this from the setpoint on any axis, m.
    growth_limit : float
        Abort if a half-cycle's peak error exceeds this multiple of the median of the
        previous ones (the oscillation grows).
    cycles, discard : int
        Consistent cycles needed and leading cycles ignored (:func:`relay_analysis`).
    tolerance : float
        Consistency of the cycles (:func:`relay_analysis`).
    min_run_s : float
        Keep the relay going at least this long, s, even once the cycles are consistent:
        the model fit (:func:`~navlab.control.identify.fit_relay_model`) wants more of
        the record than Ku and Tu do. At the timeout the last consistent cycles are used.
    """

    amplitude: float
    hysteresis: float = 0.01
    warmup_s: float = 4.0
    timeout_s: float = 25.0
    box_m: float = 0.4
    growth_limit: float = 2.5
    cycles: int = 4
    discard: int = 1
    tolerance: float = 0.2
    min_run_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.amplitude) and self.amplitude > 0.0):
            raise ValueError(f"RelaySettings.amplitude must be > 0, got {self.amplitude}")
        for name in ("hysteresis", "warmup_s", "min_run_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"RelaySettings.{name} must be >= 0, got {value}")
        for name in ("timeout_s", "box_m", "growth_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"RelaySettings.{name} must be > 0, got {value}")


def _manual(gains: PidGains) -> PidGains:
    """Gains that make a :class:`Pid` output its integrator and nothing else."""
    return replace(gains, kp=0.0, ki=0.0, kd=0.0, integral_zone=math.inf)


class _AxisExperiment:
    """Common part: the wrapped controller, the axis, the clock, the safety box."""

    def __init__(self, inner: PositionController, axis: int, *, warmup_s: float) -> None:
        if axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2 (x, y, z), got {axis}")
        self.inner = inner
        self.axis = axis
        self.warmup_s = warmup_s
        self.state = ExperimentState.WARMUP
        self.reason = ""
        self.t_start_s: float | None = None
        self._t0: float | None = None
        self._gains = (
            inner.config.x if axis == 0 else inner.config.y if axis == 1 else inner.config.z
        )
        self._trim = 0.0

    @property
    def pid_gains(self) -> PidGains:
        """The axis's own gains (restored when the experiment ends)."""
        return self._gains

    def _tick(self, t_s: float) -> bool:
        """Advance the clock; True at the step where the warm-up ends (now RUNNING)."""
        if self._t0 is None:
            self._t0 = t_s
        if self.state is ExperimentState.WARMUP and t_s - self._t0 >= self.warmup_s:
            self.state = ExperimentState.RUNNING
            self.t_start_s = t_s
            return True
        return False

    def _take_axis(self) -> None:
        pid = self.inner.pids[self.axis]
        self._trim = pid.integral
        pid.set_gains(_manual(self._gains))

    def _release(self, state: ExperimentState, reason: str) -> None:
        if self.state is not ExperimentState.RUNNING:
            self.state, self.reason = state, reason
            return
        pid = self.inner.pids[self.axis]
        pid.set_gains(self._gains)
        pid.set_integral(self._trim)
        self.state, self.reason = state, reason

    def reset(self, t_s: float | None = None) -> None:
        """Restart the loops; a reset while running (marker lost and found) aborts."""
        if self.state is ExperimentState.RUNNING:
            self._release(ExperimentState.ABORTED, "controller reset (marker lost?)")
        self.inner.reset(t_s)

    def neutral(self) -> RcCommand:
        """Armed, centred sticks, altitude hold."""
        return self.inner.neutral()

    def _outside(self, sp: FloatArray, pos: FloatArray, box_m: float) -> bool:
        return bool(np.any(np.abs(sp - pos) > box_m))


class RelayExperiment(_AxisExperiment):
    """A relay on one axis around a hover setpoint; the other axes keep their PIDs.

    After ``warmup_s`` of PID hold, the axis's output is ``trim ± d`` by the sign of the
    error (with hysteresis ε), where ``trim`` is what its integrator had learned. At each
    switch the recorded cycles are analysed; once ``cycles`` consistent ones are found
    (or on timeout, or a safety abort) the PID takes the axis back.

    Parameters
    ----------
    inner : PositionController
    axis : int
        0, 1, 2 for x, y, z.
    settings : RelaySettings

    Attributes
    ----------
    result : RelayResult or None
        The analysis, once the experiment is done.
    """

    def __init__(self, inner: PositionController, axis: int, settings: RelaySettings) -> None:
        super().__init__(inner, axis, warmup_s=settings.warmup_s)
        lo, hi = self._gains.output_min, self._gains.output_max
        if not (lo < -settings.amplitude and settings.amplitude < hi):
            raise ValueError(
                f"relay amplitude {settings.amplitude:g} is outside the axis's output range "
                f"[{lo:g}, {hi:g}]"
            )
        self.settings = settings
        self.result: RelayResult | None = None
        self._consistent: RelayResult | None = None  # the latest consistent analysis
        self._level = 0
        self._t: list[float] = []
        self._e: list[float] = []
        self._u: list[float] = []
        self._y: list[float] = []
        self._peaks: list[float] = []
        self._peak = 0.0

    def record(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The relay phase as flown: times (s), errors (m), outputs, positions (m), each (T,)."""
        return (np.array(self._t), np.array(self._e), np.array(self._u), np.array(self._y))

    def update(
        self,
        setpoint_m: ArrayLike,
        position_m: ArrayLike,
        velocity_m_s: ArrayLike,
        yaw_rad: float,
        t_s: float,
        *,
        feedforward_velocity_m_s: ArrayLike | None = None,
    ) -> ControlOutput:
        """One control step (see :meth:`PositionController.update`)."""
        sp = np.asarray(setpoint_m, dtype=np.float64)
        pos = np.asarray(position_m, dtype=np.float64)
        s = self.settings
        if self._tick(t_s):
            self._take_axis()
        if self.state is ExperimentState.RUNNING:
            self._relay_step(sp, pos, t_s, s)
        return self.inner.update(
            setpoint_m,
            position_m,
            velocity_m_s,
            yaw_rad,
            t_s,
            feedforward_velocity_m_s=feedforward_velocity_m_s,
        )

    def _relay_step(self, sp: FloatArray, pos: FloatArray, t_s: float, s: RelaySettings) -> None:
        assert self.t_start_s is not None
        e = float(sp[self.axis] - pos[self.axis])
        if self._outside(sp, pos, s.box_m):
            self._release(ExperimentState.ABORTED, f"left the {s.box_m:g} m box")
            return
        if t_s - self.t_start_s > s.timeout_s:
            self._finish(ExperimentState.TIMEOUT)
            return
        switched = False
        if self._level == 0:
            self._level = 1 if e >= 0.0 else -1
        elif self._level > 0 and e < -s.hysteresis:
            self._level, switched = -1, True
        elif self._level < 0 and e > s.hysteresis:
            self._level, switched = 1, True
        if switched:
            if len(self._peaks) >= 3 and self._peak > s.growth_limit * float(
                np.median(self._peaks[1:])
            ):
                self._release(ExperimentState.ABORTED, "the oscillation grew")
                return
            self._peaks.append(self._peak)
            self._peak = 0.0
        self._peak = max(self._peak, abs(e))
        u = self._trim + self._level * s.amplitude
        self.inner.pids[self.axis].set_integral(u)
        self._t.append(t_s)
        self._e.append(e)
        self._u.append(u)
        self._y.append(float(pos[self.axis]))
        if switched and self._level > 0:
            self._try_finish(t_s - self.t_start_s)

    def _analyse(self) -> RelayResult:
        s = self.settings
        t, e, u, _ = self.record()
        return relay_analysis(
            t, e, u, hysteresis=s.hysteresis, cycles=s.cycles, discard=s.discard,
            tolerance=s.tolerance,
        )  # fmt: skip

    def _try_finish(self, ran_s: float) -> None:
        try:
            self._consistent = self._analyse()
        except ValueError:
            return
        if ran_s >= self.settings.min_run_s:
            self.result = self._consistent
            self._release(ExperimentState.DONE, f"{self.settings.cycles} consistent cycles")

    def _finish(self, state: ExperimentState) -> None:
        try:
            self.result = self._analyse()
            reason = "timeout; the last cycles are consistent"
        except ValueError as err:
            self.result = self._consistent
            if self.result is None:
                reason = f"timeout: {err}"
            else:
                reason = "timeout; using the last consistent cycles"
        self._release(state, reason)


class SweepExperiment(_AxisExperiment):
    """P-only runs of increasing gain on one axis (the brute-force search for Ku, Tu).

    After ``warmup_s`` of PID hold, each gain of ``kps`` flies for ``segment_s``: the
    axis becomes P-only (its integrator keeps the learned trim), the setpoint is kicked
    by ``kick_m`` for ``kick_s`` to excite it, and the rest of the segment measures the
    oscillation's growth per cycle. The sweep stops at the first gain that sustains or
    grows the oscillation (or leaves the box, which counts as growing).

    Parameters
    ----------
    inner : PositionController
    axis : int
    kps : sequence of float
        Gains to fly, increasing.
    segment_s : float
        Length of each run, s.
    warmup_s : float
    kick_m, kick_s : float
        Setpoint kick at the start of each run, m and s.
    box_m : float
        Safety box around the setpoint, m.
    min_peak_m : float
        Peaks smaller than this are noise (:func:`oscillation_growth`), m.

    Attributes
    ----------
    points : list of SweepPoint
    """

    def __init__(
        self,
        inner: PositionController,
        axis: int,
        kps: Sequence[float],
        *,
        segment_s: float = 8.0,
        warmup_s: float = 4.0,
        kick_m: float = 0.1,
        kick_s: float = 0.4,
        box_m: float = 0.4,
        min_peak_m: float = 0.004,
    ) -> None:
        super().__init__(inner, axis, warmup_s=warmup_s)
        if not kps or any(k <= 0.0 for k in kps):
            raise ValueError("kps: need at least one positive gain")
        self.kps = tuple(float(k) for k in kps)
        self.segment_s = segment_s
        self.kick_m = kick_m
        self.kick_s = kick_s
        self.box_m = box_m
        self.min_peak_m = min_peak_m
        self.points: list[SweepPoint] = []
        self._seg = -1
        self._seg_t0 = 0.0
        self._t: list[float] = []
        self._e: list[float] = []

    def update(
        self,
        setpoint_m: ArrayLike,
        position_m: ArrayLike,
        velocity_m_s: ArrayLike,
        yaw_rad: float,
        t_s: float,
        *,
        feedforward_velocity_m_s: ArrayLike | None = None,
    ) -> ControlOutput:
        """One control step (see :meth:`PositionController.update`)."""
        sp = np.array(setpoint_m, dtype=np.float64)
        pos = np.asarray(position_m, dtype=np.float64)
        if self._tick(t_s):
            self._trim = self.inner.pids[self.axis].integral
            self._next_segment(t_s)
        if self.state is ExperimentState.RUNNING:
            if self._outside(sp, pos, self.box_m):
                self.points.append(SweepPoint(self.kps[self._seg], math.inf, math.nan))
                self._release(ExperimentState.ABORTED, f"left the {self.box_m:g} m box")
            elif t_s - self._seg_t0 >= self.segment_s:
                self._end_segment()
                if self.state is ExperimentState.RUNNING:
                    self._next_segment(t_s)
            if self.state is ExperimentState.RUNNING:
                if t_s - self._seg_t0 < self.kick_s:
                    sp[self.axis] += self.kick_m
                elif t_s - self._seg_t0 >= self.kick_s + 0.3:
                    self._t.append(t_s)
                    self._e.append(float(sp[self.axis] - pos[self.axis]))
        return self.inner.update(sp, position_m, velocity_m_s, yaw_rad, t_s)

    def _next_segment(self, t_s: float) -> None:
        self._seg += 1
        self._seg_t0 = t_s
        self._t, self._e = [], []
        kp = self.kps[self._seg]
        self.inner.pids[self.axis].set_gains(replace(self._gains, kp=kp, ki=0.0, kd=0.0))

    def _end_segment(self) -> None:
        kp = self.kps[self._seg]
        if len(self._t) >= 3:
            p = oscillation_growth(self._t, self._e, min_peak=self.min_peak_m)
        else:
            p = SweepPoint(math.nan, math.nan, math.nan)
        self.points.append(SweepPoint(kp, p.growth, p.period_s))
        if math.isfinite(p.growth) and p.growth >= 1.0:
            self._release(ExperimentState.DONE, f"sustained oscillation at kp {kp:g}")
        elif self._seg + 1 >= len(self.kps):
            self._release(ExperimentState.TIMEOUT, "no gain of the sweep sustained oscillation")

    def _release(self, state: ExperimentState, reason: str) -> None:
        pid = self.inner.pids[self.axis]
        pid.set_gains(self._gains)
        pid.set_integral(self._trim)
        self.state, self.reason = state, reason


class RecordingController:
    """A :class:`PositionController` that keeps each step's demand on one axis (for figures).

    Parameters
    ----------
    inner : PositionController
    axis : int
        Which of ``u_world`` to keep.
    """

    def __init__(self, inner: PositionController, axis: int) -> None:
        self.inner = inner
        self.axis = axis
        self.t_s: list[float] = []
        self.output: list[float] = []

    def update(
        self,
        setpoint_m: ArrayLike,
        position_m: ArrayLike,
        velocity_m_s: ArrayLike,
        yaw_rad: float,
        t_s: float,
        *,
        feedforward_velocity_m_s: ArrayLike | None = None,
    ) -> ControlOutput:
        """One control step (see :meth:`PositionController.update`), recorded."""
        out = self.inner.update(
            setpoint_m,
            position_m,
            velocity_m_s,
            yaw_rad,
            t_s,
            feedforward_velocity_m_s=feedforward_velocity_m_s,
        )
        self.t_s.append(t_s)
        self.output.append(float(out.u_world[self.axis]))
        return out

    def reset(self, t_s: float | None = None) -> None:
        """Restart the loops."""
        self.inner.reset(t_s)

    def neutral(self) -> RcCommand:
        """Armed, centred sticks, altitude hold."""
        return self.inner.neutral()
