"""Gains from a plant model: SIMC forms, and the minimum-variance design under an Ms bound."""

from __future__ import annotations

import math

import pytest

from navlab.control import PidGains, PlantModel, h2_gains, loop_margins, simc_gains

X_AXIS = PlantModel(0.021, 2.0, 0.09, 0.0, disturbance_tau_s=0.3)  # ≈ the simulator's x
BASE = PidGains(kp=1.0, derivative_tau_s=0.01, output_min=-230.0, output_max=230.0)


def test_simc_forms() -> None:
    """SIMC: the integrating-with-lag form, and the double-integrator form for a long lag."""
    base = PidGains(kp=1.0)
    short = simc_gains(PlantModel(1.0, 0.1, 0.1, 0.0), base)
    kc, ti, td = 1.0 / 0.2, 0.8, 0.1
    assert short.kp == pytest.approx(kc * (1 + td / ti))
    assert short.ki == pytest.approx(kc / ti)
    assert short.kd == pytest.approx(kc * td)
    long = simc_gains(PlantModel(0.03, 2.0, 0.1, 0.0), base)
    kc = 1.0 / (4 * (0.03 / 2.0) * 0.2**2)
    assert long.kp == pytest.approx(2 * kc)
    assert long.kd == pytest.approx(kc * 0.8)


def test_loop_margins_tell_stable_from_unstable() -> None:
    """The Nyquist check: modest gains are stable, P far above Ku is not, Ms ≥ 1."""
    ku, _ = X_AXIS.ultimate() or (math.nan, math.nan)
    ok = loop_margins(X_AXIS, PidGains(kp=0.5 * ku))
    assert ok.stable
    assert 1.0 <= ok.ms < 10.0
    assert 0.0 < ok.variance < math.inf
    near = loop_margins(X_AXIS, PidGains(kp=0.95 * ku))
    assert near.stable
    assert near.ms > ok.ms
    bad = loop_margins(X_AXIS, PidGains(kp=1.3 * ku))
    assert not bad.stable
    assert bad.ms == math.inf
    assert not loop_margins(X_AXIS, PidGains(kp=500.0, ki=1e5)).stable
    # tiny gains and long integral times are stable (the grid reaches low enough)
    assert loop_margins(X_AXIS, PidGains(kp=0.03)).stable
    assert loop_margins(X_AXIS, PidGains(kp=1.0, ki=1e-4)).stable
    # a loop whose gain does not roll off cannot be stable with a dead time
    flat = PlantModel(1.0, 0.0, 0.05, 0.0)
    assert not loop_margins(flat, PidGains(kp=0.0, kd=2.0, derivative_tau_s=0.0)).stable


@pytest.mark.parametrize("ms_max", [1.6, 2.0])
def test_h2_gains_meet_the_bound_and_beat_simc(ms_max: float) -> None:
    """The design is stable and meets its Ms bound, and it beats SIMC under the same bound.

    Stable, Ms within 1 % of the bound, the base's limits kept, ki = kp/(3 Tu), and a lower
    disturbance variance than SIMC's whenever SIMC meets the same bound.
    """
    g = h2_gains(X_AXIS, BASE, ms_max=ms_max)
    m = loop_margins(X_AXIS, g)
    assert m.stable
    assert m.ms <= 1.01 * ms_max
    assert (g.output_min, g.output_max, g.derivative_tau_s) == (-230.0, 230.0, 0.01)
    _, tu = X_AXIS.ultimate() or (math.nan, math.nan)
    assert g.ki == pytest.approx(g.kp / (3.0 * tu))
    simc = simc_gains(X_AXIS, BASE)
    ms_simc = loop_margins(X_AXIS, simc)
    if ms_simc.ms <= ms_max:
        assert m.variance < ms_simc.variance
    tighter = h2_gains(X_AXIS, BASE, ms_max=1.4)
    assert loop_margins(X_AXIS, tighter).variance > m.variance  # robustness costs variance


def test_h2_gains_reject_bad_input() -> None:
    """ms_max ≤ 1, a model without an ultimate point, a non-positive integral time."""
    with pytest.raises(ValueError, match="ms_max must be > 1"):
        h2_gains(X_AXIS, BASE, ms_max=1.0)
    with pytest.raises(ValueError, match="never reaches −180°"):
        h2_gains(PlantModel(0.02, 0.0, 0.0, 0.0), BASE)
    with pytest.raises(ValueError, match="integral_time_s must be > 0"):
        h2_gains(X_AXIS, BASE, integral_time_s=-1.0)
