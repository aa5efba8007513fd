r"""A PID controller on timestamped samples: 2-DOF, filtered derivative, anti-windup, bumpless.

The control law, for setpoint r and measurement y at time t:

.. math::

    u = \operatorname{clip}\big(k_p (b r - y) + I - k_d \dot y_f + u_{ff},
        u_{min}, u_{max}\big), \qquad I = \int k_i (r - y)\,dt

* The proportional term acts on ``b·r − y`` (setpoint weight b ≤ 1 softens the
  response to setpoint steps without changing disturbance rejection).
* The derivative acts on the measurement only, never on the setpoint, so a setpoint
  step gives no derivative kick. Its rate ẏ comes from a given ``measurement_rate``
  (e.g. a Kalman velocity) or from differencing successive measurements, and is
  low-passed with time constant ``derivative_tau_s``.
* The integrator stores I itself (the integral of ``ki·e``, in output units), so a
  change of ``ki`` never jumps the output; it is integrated by backward Euler over the
  real time between samples, so irregular sampling gives the same integral.
* Anti-windup: conditional integration (no step further into saturation, none while
  the error is outside ``integral_zone``) plus a clamp of I to
  ``[output_min, output_max]``; an outer limit (e.g. a tilt-vector limit) is fed back
  with :meth:`Pid.track`.

References
----------
.. [1] K. J. Åström and T. Hägglund, *Advanced PID Control*, ISA 2006: §3.4
   (setpoint weighting), §3.3 (derivative filtering), §3.5 (integrator windup,
   conditional integration), §13.4 (bumpless parameter changes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Pid", "PidGains", "PidTerms"]


def _check_finite(name: str, value: float) -> None:
    if not math.isfinite(value):
        raise ValueError(f"PidGains.{name} must be finite, got {value!r}")


@dataclass(frozen=True, slots=True)
class PidGains:
    """Gains and limits of one :class:`Pid` (units follow the loop's signals).

    Attributes
    ----------
    kp : float
        Proportional gain, output units per measurement unit.
    ki : float
        Integral gain, output units per (measurement unit · s).
    kd : float
        Derivative gain, output units per (measurement unit / s).
    setpoint_weight : float
        b ≥ 0: the proportional term acts on ``b·r − y`` (1 = plain error). Keep 1 for
        loops whose plant integrates (a position): with b < 1 the integrator must hold
        ``kp·(1 − b)·r`` at rest, which depends on where the origin is.
    derivative_tau_s : float
        Time constant of the first-order low-pass on the derivative, s (0 = none).
    output_min, output_max : float
        Output range (may be infinite); ``output_min < output_max``.
    integral_zone : float
        Integrate only while ``|r − y|`` is at most this (> 0; infinite = always).
        Keeps the integrator out of large transients (a position step), where it
        would only add overshoot, while it still learns small steady offsets.

    Raises
    ------
    ValueError
        A gain or the weight is not finite, the weight or tau is negative, or the
        range is empty; the message names the field.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    setpoint_weight: float = 1.0
    derivative_tau_s: float = 0.02
    output_min: float = -math.inf
    output_max: float = math.inf
    integral_zone: float = math.inf

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "setpoint_weight", "derivative_tau_s"):
            _check_finite(name, getattr(self, name))
        if self.setpoint_weight < 0.0:
            raise ValueError(f"PidGains.setpoint_weight must be >= 0, got {self.setpoint_weight}")
        if self.derivative_tau_s < 0.0:
            raise ValueError(
                f"PidGains.derivative_tau_s must be >= 0 s, got {self.derivative_tau_s}"
            )
        if math.isnan(self.output_min) or math.isnan(self.output_max):
            raise ValueError("PidGains.output_min/output_max must not be NaN")
        if math.isnan(self.integral_zone) or self.integral_zone <= 0.0:
            raise ValueError(f"PidGains.integral_zone must be > 0, got {self.integral_zone}")
        if not self.output_min < self.output_max:
            raise ValueError(
                f"PidGains.output_min ({self.output_min}) must be below "
                f"output_max ({self.output_max})"
            )

    def clip(self, value: float) -> float:
        """``value`` clipped to ``[output_min, output_max]``."""
        return min(max(value, self.output_min), self.output_max)


@dataclass(frozen=True, slots=True)
class PidTerms:
    """What the last :meth:`Pid.update` produced (for logs and tuning), output units.

    Attributes
    ----------
    p, i, d : float
        Proportional term, integrator state, derivative term (after its low-pass).
    output : float
        The returned output (feedforward included, clipped).
    saturated : bool
        True if the output was clipped (here or by an outer limit, see :meth:`Pid.track`).
    """

    p: float
    i: float
    d: float
    output: float
    saturated: bool


_ZERO_TERMS = PidTerms(0.0, 0.0, 0.0, 0.0, saturated=False)


class Pid:
    """One PID loop on timestamped samples; no hidden clock (time comes in ``t_s``).

    Parameters
    ----------
    gains : PidGains

    Examples
    --------
    >>> pid = Pid(PidGains(kp=2.0, ki=1.0, output_min=-1.0, output_max=1.0))
    >>> pid.update(1.0, 0.5, 0.0)  # first call: P only
    1.0
    >>> pid.update(1.0, 0.75, 0.5)  # P = 0.5, I = 1.0 · 0.25 · 0.5
    0.625
    """

    def __init__(self, gains: PidGains) -> None:
        self._gains = gains
        self._integral = 0.0
        self._rate_f = 0.0  # low-passed measurement rate, measurement units / s
        self._rate_valid = False
        self._t_last: float | None = None
        self._y_last: float | None = None
        self._r_last: float | None = None
        self._y_seen: float | None = None  # last measurement, repeats included
        self._step = 0.0  # integrator change of the last update (undone by track)
        self._terms = _ZERO_TERMS

    @property
    def gains(self) -> PidGains:
        """The current gains."""
        return self._gains

    @property
    def terms(self) -> PidTerms:
        """Terms of the last update (all zero before the first)."""
        return self._terms

    @property
    def integral(self) -> float:
        """The integrator state I (∫ki·e dt), output units."""
        return self._integral

    def set_integral(self, value: float) -> None:
        """Set the integrator state I (output units), clamped to the output range."""
        if not math.isfinite(value):
            raise ValueError(f"Pid integral must be finite, got {value!r}")
        self._integral = self._gains.clip(value)
        self._step = 0.0

    def update(
        self,
        setpoint: float,
        measurement: float,
        t_s: float,
        *,
        measurement_rate: float | None = None,
        feedforward: float = 0.0,
    ) -> float:
        """One control step.

        Parameters
        ----------
        setpoint : float
            Reference r, measurement units.
        measurement : float
            Measured y, measurement units.
        t_s : float
            Sample time, s. The first call (and the first after :meth:`reset` without a
            time) has no integration; a time at or before the previous one is a repeat:
            no integration and no new derivative.
        measurement_rate : float, optional
            dy/dt, measurement units / s (e.g. a Kalman velocity); it acts from the first
            call on. Without it the rate is the difference of successive measurements
            (none on the first call).
        feedforward : float
            Added to the output before clipping, output units.

        Returns
        -------
        float
            Output u, clipped to ``[output_min, output_max]``.

        Raises
        ------
        ValueError
            A non-finite argument (it would poison the loop's state); the message names it.
        """
        g = self._gains
        rate = 0.0 if measurement_rate is None else measurement_rate
        if not math.isfinite(setpoint + measurement + t_s + rate + feedforward):
            for name, value in (
                ("setpoint", setpoint),
                ("measurement", measurement),
                ("t_s", t_s),
                ("measurement_rate", rate),
                ("feedforward", feedforward),
            ):
                if not math.isfinite(value):
                    raise ValueError(f"Pid.update {name} must be finite, got {value!r}")
            raise ValueError("Pid.update arguments too large (their sum overflows)")
        dt = None if self._t_last is None else t_s - self._t_last
        fresh = dt is not None and dt > 0.0
        # derivative of the measurement, low-passed
        raw: float | None = None
        if measurement_rate is not None:
            raw = measurement_rate
        elif fresh and self._y_last is not None:
            assert dt is not None
            raw = (measurement - self._y_last) / dt
        if raw is not None:
            if not self._rate_valid:
                self._rate_f = raw
                self._rate_valid = True
            elif fresh:
                assert dt is not None
                alpha = 1.0 if g.derivative_tau_s == 0.0 else -math.expm1(-dt / g.derivative_tau_s)
                self._rate_f += alpha * (raw - self._rate_f)
        p = g.kp * (g.setpoint_weight * setpoint - measurement)
        d = -g.kd * self._rate_f if self._rate_valid else 0.0
        # conditional integration: no step that pushes further into saturation
        self._step = 0.0
        if fresh and abs(setpoint - measurement) <= g.integral_zone:
            assert dt is not None
            step = g.ki * (setpoint - measurement) * dt
            before = p + self._integral + d + feedforward
            if not (
                (before >= g.output_max and step > 0.0) or (before <= g.output_min and step < 0.0)
            ):
                new = g.clip(self._integral + step)
                self._step = new - self._integral
                self._integral = new
        if dt is None or fresh:
            self._t_last = t_s
            self._y_last = measurement
        self._r_last = setpoint
        self._y_seen = measurement
        total = p + self._integral + d + feedforward
        output = g.clip(total)
        self._terms = PidTerms(p, self._integral, d, output, saturated=output != total)
        return output

    def track(self, applied: float) -> None:
        """Tell the loop the output actually applied after an outer limit.

        If ``applied`` differs from the last output in the direction the last
        integration step went, that step is undone (conditional integration against
        the outer limit) and :attr:`terms` reports saturation.

        Parameters
        ----------
        applied : float
            The output as applied, output units.
        """
        last = self._terms
        excess = last.output - applied
        if excess == 0.0:
            return
        if self._step * excess > 0.0:
            self._integral -= self._step
            self._step = 0.0
        self._terms = PidTerms(last.p, self._integral, last.d, applied, saturated=True)

    def reset(
        self,
        t_s: float | None = None,
        *,
        output: float = 0.0,
        measurement: float | None = None,
        setpoint: float | None = None,
    ) -> None:
        """Restart the loop, bumplessly if an output and measurement are given.

        The integrator is set so that the next update returns ``output`` if the
        setpoint and measurement are unchanged and the measured rate is zero (up to one
        integration step): ``I = output − kp·(b·r − y)``, clamped to the output range.

        Parameters
        ----------
        t_s : float, optional
            Time of the reset, s; the next update integrates from here. Without it the
            next update is a first call.
        output : float
            Output to continue from, output units (e.g. the command in force).
        measurement : float, optional
            Current y. Without it the integrator is simply ``output`` and the next update
            cannot difference the measurement.
        setpoint : float, optional
            Current r (default: the last setpoint seen, else ``measurement``).
        """
        g = self._gains
        if not math.isfinite(output):
            raise ValueError(f"Pid.reset output must be finite, got {output!r}")
        p = 0.0
        if measurement is not None:
            r = setpoint if setpoint is not None else self._r_last
            r = measurement if r is None else r
            p = g.kp * (g.setpoint_weight * r - measurement)
            self._r_last = r
        self._y_seen = measurement
        self._integral = g.clip(output - p)
        self._rate_f = 0.0
        self._rate_valid = False
        self._t_last = t_s
        self._y_last = measurement
        self._step = 0.0
        self._terms = _ZERO_TERMS

    def set_gains(self, gains: PidGains) -> None:
        """Change the gains mid-flight without a jump in the output.

        The integrator absorbs the change of the proportional and derivative terms at
        the last sample, so the next output (same inputs) equals the last one; as I is
        stored as ∫ki·e, a new ``ki`` only changes how fast it moves from here.

        Parameters
        ----------
        gains : PidGains
        """
        old = self._gains
        if self._r_last is not None and self._y_seen is not None:
            r, y = self._r_last, self._y_seen
            rate = self._rate_f if self._rate_valid else 0.0
            before = old.kp * (old.setpoint_weight * r - y) - old.kd * rate
            after = gains.kp * (gains.setpoint_weight * r - y) - gains.kd * rate
            self._integral += before - after
        self._integral = gains.clip(self._integral)
        self._gains = gains
        self._step = 0.0

    def with_gains(self, gains: PidGains) -> Pid:
        """A copy of this loop (state included) with new gains, bumpless as :meth:`set_gains`."""
        other = Pid(self._gains)
        other._integral = self._integral
        other._rate_f = self._rate_f
        other._rate_valid = self._rate_valid
        other._t_last = self._t_last
        other._y_last = self._y_last
        other._r_last = self._r_last
        other._y_seen = self._y_seen
        other._terms = self._terms
        other.set_gains(gains)
        return other
