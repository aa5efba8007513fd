"""Tests of the PID loop: terms, anti-windup, bumpless transfer, timing, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navlab.control import Pid, PidGains, PidTerms


def first_order_plant(
    pid: Pid, *, setpoint: float, disturbance: float, tau_s: float, dt_s: float, n: int
) -> np.ndarray:
    """Close the loop on y' = (u + disturbance − y)/tau (Euler); returns y per step."""
    y = 0.0
    out = np.empty(n)
    for k in range(n):
        u = pid.update(setpoint, y, k * dt_s)
        y += dt_s * (u + disturbance - y) / tau_s
        out[k] = y
    return out


def test_p_only_is_gain_times_error() -> None:
    """With only kp the output is kp·(r − y), also on later calls."""
    pid = Pid(PidGains(kp=2.5))
    assert pid.update(1.0, 0.2, 0.0) == pytest.approx(2.0)
    assert pid.update(-1.0, 0.0, 0.1) == pytest.approx(-2.5)
    assert pid.terms == PidTerms(p=-2.5, i=0.0, d=0.0, output=-2.5, saturated=False)


def test_first_call_has_no_integral_or_derivative() -> None:
    """The first update has nothing to integrate or difference."""
    pid = Pid(PidGains(kp=1.0, ki=10.0, kd=10.0))
    assert pid.update(1.0, 0.0, 5.0) == pytest.approx(1.0)
    assert pid.terms.i == 0.0
    assert pid.terms.d == 0.0


def test_integral_removes_constant_disturbance() -> None:
    """PI on a first-order plant with a constant disturbance: no steady error; P alone has one."""

    def run(gains: PidGains) -> np.ndarray:
        return first_order_plant(
            Pid(gains), setpoint=1.0, disturbance=-0.5, tau_s=0.5, dt_s=0.01, n=2000
        )

    y_pi = run(PidGains(kp=2.0, ki=4.0))
    y_p = run(PidGains(kp=2.0))
    assert y_pi[-1] == pytest.approx(1.0, abs=1e-4)
    assert y_p[-1] == pytest.approx((2.0 - 0.5) / 3.0, abs=1e-3)  # r·kp/(1+kp) + d/(1+kp)


def test_derivative_on_measurement_gives_no_setpoint_kick() -> None:
    """A setpoint step changes only P; D stays zero while the measurement is still."""
    pid = Pid(PidGains(kp=1.0, kd=5.0, derivative_tau_s=0.0))
    pid.update(0.0, 0.0, 0.0)
    out = pid.update(1.0, 0.0, 0.01)
    assert out == pytest.approx(1.0)
    assert pid.terms.d == 0.0


def test_derivative_from_differenced_measurement() -> None:
    """Without a rate, D is −kd·Δy/Δt (no filter)."""
    pid = Pid(PidGains(kp=0.0, kd=2.0, derivative_tau_s=0.0))
    pid.update(0.0, 0.0, 0.0)
    assert pid.update(0.0, 0.1, 0.05) == pytest.approx(-2.0 * 0.1 / 0.05)


def test_measurement_rate_is_used_instead_of_differencing() -> None:
    """A given rate (e.g. a Kalman velocity) sets D, even when the measurement jumps."""
    pid = Pid(PidGains(kp=0.0, kd=3.0, derivative_tau_s=0.0))
    assert pid.update(0.0, 0.0, 0.0, measurement_rate=0.5) == pytest.approx(-1.5)
    assert pid.update(0.0, 10.0, 0.01, measurement_rate=-0.2) == pytest.approx(0.6)


def test_derivative_low_pass_is_first_order() -> None:
    """A rate step passes through exp(−t/tau): 63 % after one time constant, any dt."""
    tau = 0.1
    for dt in (0.001, 0.01, 0.025):
        pid = Pid(PidGains(kp=0.0, kd=1.0, derivative_tau_s=tau))
        pid.update(0.0, 0.0, 0.0, measurement_rate=0.0)
        n = round(tau / dt)
        for k in range(1, n + 1):
            out = pid.update(0.0, 0.0, k * dt, measurement_rate=1.0)
        assert out == pytest.approx(-(1.0 - math.exp(-1.0)), rel=1e-9)


def test_output_is_clamped_and_reported_saturated() -> None:
    """The output never leaves its range; terms say so."""
    pid = Pid(PidGains(kp=10.0, output_min=-1.0, output_max=2.0))
    assert pid.update(1.0, 0.0, 0.0) == 2.0
    assert pid.terms.saturated
    assert pid.update(-1.0, 0.0, 0.1) == -1.0
    assert pid.update(0.0, 0.0, 0.2) == 0.0
    assert not pid.terms.saturated


def _saturate_then_reverse(pid: Pid, *, dt: float = 0.01) -> int:
    """Hold a large error for 10 s, then reverse it; steps until the output leaves the max."""
    t = 0.0
    for _ in range(1000):
        pid.update(1.0, 0.0, t)
        t += dt
    for k in range(1000):
        if pid.update(-0.1, 0.0, t) < pid.gains.output_max:
            return k
        t += dt
    return 1000


class NaivePid:
    """A PID with an unlimited integrator of e (the reference that winds up)."""

    def __init__(self, kp: float, ki: float, limit: float) -> None:
        self.kp, self.ki, self.limit = kp, ki, limit
        self.integral = 0.0
        self.t: float | None = None

    def update(self, r: float, y: float, t: float) -> float:
        """Clamped kp·e + ki·∫e."""
        e = r - y
        if self.t is not None:
            self.integral += e * (t - self.t)
        self.t = t
        return min(max(self.kp * e + self.ki * self.integral, -self.limit), self.limit)


def test_anti_windup_leaves_saturation_promptly() -> None:
    """After long saturation the output drops as soon as the error changes sign; naive lags."""
    pid = Pid(PidGains(kp=1.0, ki=1.0, output_min=-1.0, output_max=1.0))
    steps = _saturate_then_reverse(pid)
    assert steps <= 1
    assert pid.integral <= 1.0

    naive = NaivePid(1.0, 1.0, 1.0)
    t = 0.0
    for _ in range(1000):
        naive.update(1.0, 0.0, t)
        t += 0.01
    naive_steps = next(k for k in range(10_000) if naive.update(-0.1, 0.0, t + k * 0.01) < 1.0)
    assert naive_steps > 50 * max(steps, 1)


def test_integral_never_exceeds_output_range() -> None:
    """Conditional integration plus a clamp: I stays inside the output range."""
    pid = Pid(PidGains(kp=0.0, ki=5.0, output_min=-0.5, output_max=0.5))
    for k in range(500):
        pid.update(1.0, 0.0, k * 0.01)
        assert -0.5 <= pid.integral <= 0.5


def test_track_undoes_integration_into_an_outer_limit() -> None:
    """An outer limit fed back with track() stops the integrator from winding up."""
    pid = Pid(PidGains(kp=1.0, ki=1.0))
    pid.update(1.0, 0.0, 0.0)
    for k in range(1, 200):
        pid.update(1.0, 0.0, k * 0.01)
        pid.track(0.5)  # an outer limit holds the output at 0.5
    assert pid.integral == pytest.approx(0.0, abs=0.011)
    assert pid.terms.saturated
    assert pid.terms.output == 0.5


def test_reset_is_bumpless() -> None:
    """reset(output=u, measurement=y) makes the next output u for the same inputs."""
    pid = Pid(PidGains(kp=3.0, ki=2.0, kd=1.0, setpoint_weight=0.7, output_min=-5, output_max=5))
    pid.reset(10.0, output=1.2, measurement=0.3, setpoint=0.5)
    out = pid.update(0.5, 0.3, 10.0 + 1e-3, measurement_rate=0.0)
    assert out == pytest.approx(1.2, abs=2.0 * 0.2 * 1e-3 + 1e-12)


def test_reset_without_arguments_clears_state() -> None:
    """A plain reset forgets the integral and the time base."""
    pid = Pid(PidGains(kp=1.0, ki=1.0))
    for k in range(10):
        pid.update(1.0, 0.0, k * 0.1)
    pid.reset()
    assert pid.integral == 0.0
    assert pid.update(1.0, 0.0, 100.0) == pytest.approx(1.0)


def test_gain_change_is_bumpless() -> None:
    """set_gains and with_gains keep the output continuous; ki changes only the slope."""
    pid = Pid(PidGains(kp=2.0, ki=1.0, kd=0.5, output_min=-10, output_max=10))
    t = 0.0
    for k in range(50):
        t = k * 0.01
        pid.update(1.0, 0.2 + 0.001 * k, t, measurement_rate=0.1)
    last = pid.terms.output
    copy = pid.with_gains(PidGains(kp=4.0, ki=3.0, kd=0.1, output_min=-10, output_max=10))
    pid.set_gains(PidGains(kp=4.0, ki=3.0, kd=0.1, output_min=-10, output_max=10))
    y = 0.2 + 0.001 * 49
    # same measurement, tiny time step: jump bounded by one integration step
    for p in (pid, copy):
        assert p.update(1.0, y, t + 1e-4, measurement_rate=0.1) == pytest.approx(
            last, abs=3.0 * 1.0 * 1e-4 + 1e-9
        )


def test_irregular_sampling_gives_the_same_integral() -> None:
    """The integral uses the real time between samples."""
    rng = np.random.default_rng(3)
    regular = Pid(PidGains(kp=0.0, ki=2.0))
    irregular = Pid(PidGains(kp=0.0, ki=2.0))
    for t in np.linspace(0.0, 2.0, 201):
        regular.update(0.5, 0.0, float(t))
    times = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 2.0, 37)), [2.0]])
    for t in times:
        irregular.update(0.5, 0.0, float(t))
    assert irregular.integral == pytest.approx(regular.integral, rel=1e-12)
    assert regular.integral == pytest.approx(2.0 * 0.5 * 2.0)


def test_repeated_or_earlier_time_does_not_integrate() -> None:
    """A time step ≤ 0 is a repeat: no integration, no new derivative."""
    pid = Pid(PidGains(kp=1.0, ki=1.0, kd=1.0, derivative_tau_s=0.0))
    pid.update(1.0, 0.0, 1.0)
    pid.update(1.0, 0.0, 2.0)
    integral = pid.integral
    pid.update(1.0, 0.5, 2.0)
    pid.update(1.0, 0.5, 1.5)
    assert pid.integral == integral
    assert pid.terms.d == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": math.nan}, "kp"),
        ({"kp": 1.0, "ki": math.inf}, "ki"),
        ({"kp": 1.0, "kd": math.nan}, "kd"),
        ({"kp": 1.0, "setpoint_weight": -0.1}, "setpoint_weight"),
        ({"kp": 1.0, "derivative_tau_s": -0.01}, "derivative_tau_s"),
        ({"kp": 1.0, "output_min": 1.0, "output_max": 1.0}, "output_min"),
        ({"kp": 1.0, "output_max": math.nan}, "output_m"),
    ],
)
def test_gains_validation_names_the_field(kwargs: dict[str, float], match: str) -> None:
    """Bad gains raise ValueError naming the field."""
    with pytest.raises(ValueError, match=match):
        PidGains(**kwargs)


@settings(max_examples=60, deadline=None)
@given(
    gains=st.tuples(st.floats(0.0, 100.0), st.floats(0.0, 100.0), st.floats(0.0, 10.0)),
    limit=st.floats(0.1, 50.0),
    errors=st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=40),
    dts=st.lists(st.floats(-0.01, 0.2), min_size=40, max_size=40),
)
def test_output_and_integral_stay_in_range(
    gains: tuple[float, float, float], limit: float, errors: list[float], dts: list[float]
) -> None:
    """Whatever the inputs and time steps, output and integral stay within the limits."""
    kp, ki, kd = gains
    pid = Pid(PidGains(kp=kp, ki=ki, kd=kd, output_min=-limit, output_max=limit))
    t = 0.0
    for e, dt in zip(errors, dts, strict=False):
        t += dt
        out = pid.update(e, 0.0, t)
        assert -limit <= out <= limit
        assert -limit <= pid.integral <= limit


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"setpoint": math.nan}, "setpoint"),
        ({"measurement": math.inf}, "measurement"),
        ({"t_s": math.nan}, "t_s"),
        ({"measurement_rate": math.nan}, "measurement_rate"),
        ({"feedforward": -math.inf}, "feedforward"),
    ],
)
def test_update_rejects_non_finite_inputs(kwargs: dict[str, float], match: str) -> None:
    """A NaN or infinity raises ValueError naming the argument and leaves the state alone."""
    pid = Pid(PidGains(kp=1.0, ki=1.0))
    pid.update(1.0, 0.0, 0.0)
    args: dict[str, float] = {"setpoint": 1.0, "measurement": 0.0, "t_s": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        pid.update(**args)
    assert pid.integral == 0.0
