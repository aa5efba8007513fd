"""The plant model fitted to relay records, with and without a band-limited disturbance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.control import PlantModel, fit_relay_model, relay_analysis, simulate_plant
from tests.control.test_autotune import H, K, L, T, loop, relay, ultimate


def gusts(seconds: float, sigma: float, tau: float, seed: int) -> np.ndarray:
    """A seeded first-order (Ornstein–Uhlenbeck) acceleration, σ m/s², correlation τ s."""
    rng = np.random.default_rng(seed)
    n = round(seconds / H)
    a = math.exp(-H / tau)
    out = np.empty(n)
    d = 0.0
    for k in range(n):
        d = a * d + sigma * math.sqrt(1.0 - a * a) * rng.standard_normal()
        out[k] = d
    return out


def test_fit_recovers_the_plant_from_clean_relay_data() -> None:
    """Noise-free relay data with a trim: K, T, L within 10 % (L within a sample)."""
    t, e, u = loop(relay(50.0, 0.005), 25.0, bias=4.0)
    r = relay_analysis(t, e, u, hysteresis=0.005)
    m = fit_relay_model(t, -e, u, relay=r)
    assert m.gain == pytest.approx(K, rel=0.1)
    assert m.lag_s == pytest.approx(T, rel=0.1)
    assert m.delay_s == pytest.approx(round(L / H) * H, abs=1.5 * H)
    assert m.rmse < 1e-3
    assert m.horizon_s == pytest.approx(r.tu_s / 6.0, abs=H)
    g = m.frequency_response(r.wu_rad_s)
    assert math.degrees(np.angle(g)) == pytest.approx(-180.0, abs=15.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_in_turbulence_finds_the_ultimate_point(seed: int) -> None:
    """Gusts of 0.3 m/s² (τ 0.3 s), as in the simulator: the ultimate point within 15 %.

    τd is found within a factor of two. Fitting the free-run simulation (output error)
    to such a record put the delay at 0.3–0.7 s; the prediction-error fit keeps it
    within 20 %.
    """
    seconds = 40.0
    t, e, u = loop(relay(100.0, 0.02), seconds, accel=gusts(seconds, 0.3, 0.3, seed))
    r = relay_analysis(t, e, u, hysteresis=0.02, tolerance=1.0)  # only starts the fit
    m = fit_relay_model(t, -e, u, relay=r)
    ku, tu = ultimate()
    found = m.ultimate()
    assert found is not None
    assert found[0] == pytest.approx(ku, rel=0.15)
    assert found[1] == pytest.approx(tu, rel=0.15)
    assert m.delay_s == pytest.approx(L, rel=0.2)
    assert 0.15 <= m.disturbance_tau_s <= 0.6


def test_fit_rejects_short_records_and_bad_horizons() -> None:
    """A record shorter than the filter's start-up plus the horizon, or horizon ≤ 0."""
    t, e, u = loop(relay(50.0, 0.005), 25.0)
    with pytest.raises(ValueError, match="too short"):
        fit_relay_model(t[:100], -e[:100], u[:100], horizon_s=0.5)
    with pytest.raises(ValueError, match="horizon_s must be > 0"):
        fit_relay_model(t, -e, u, horizon_s=0.0)
    with pytest.raises(ValueError, match="equal 1-D arrays"):
        fit_relay_model(t, -e[:-1], u)


def test_simulate_plant_integrates_a_constant_input() -> None:
    """A constant input settles to velocity K·u: y grows by K·u per second."""
    t = np.arange(0.0, 20.0, 0.01)
    y = simulate_plant(t, np.full(t.size, 10.0), gain=0.1, lag_s=0.5, delay_s=0.0)
    assert (y[-1] - y[-101]) / 1.0 == pytest.approx(1.0, rel=1e-3)


def test_ultimate_point_of_the_model() -> None:
    """PlantModel.ultimate solves atan(ωT) + ωL = π/2; none without lag and delay."""
    ku, tu = ultimate()
    found = PlantModel(K, T, L, 0.0).ultimate()
    assert found is not None
    assert found == pytest.approx((ku, tu), rel=1e-6)
    assert PlantModel(K, 0.0, 0.0, 0.0).ultimate() is None
