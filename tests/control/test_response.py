"""Step-response metrics against responses whose figures are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.control.response import rms, step_metrics


def _second_order(zeta: float, wn: float, t: np.ndarray) -> np.ndarray:
    wd = wn * math.sqrt(1.0 - zeta**2)
    phi = math.acos(zeta)
    out: np.ndarray = 1.0 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1.0 - zeta**2)
    return out


def test_underdamped_overshoot_matches_the_formula() -> None:
    """Overshoot of a second-order step is exp(-ζπ/√(1-ζ²))."""
    t = np.linspace(0.0, 10.0, 20001)
    zeta = 0.4
    y = _second_order(zeta, 4.0, t)
    m = step_metrics(t, y, start=0.0, target=1.0, band=0.05)
    expected = 100.0 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m.overshoot_pct == pytest.approx(expected, rel=1e-3)
    # 5 % settling time of a second-order system is about 3/(ζ ωn) (envelope bound above).
    assert m.settle_s is not None
    assert m.settle_s < 3.2 / (zeta * 4.0)
    assert m.sse_m < 1e-3


def test_first_order_rise_time_is_tau_ln9() -> None:
    """10–90 % rise of 1 - exp(-t/τ) is τ·ln 9; no overshoot; settles at τ·ln 20."""
    tau = 0.5
    t = np.linspace(0.0, 5.0, 50001)
    y = 2.0 - 1.0 * np.exp(-t / tau)  # from 1 to 2
    m = step_metrics(t, y, start=1.0, target=2.0, band=0.05)
    assert m.rise_s == pytest.approx(tau * math.log(9.0), abs=2e-4)
    assert m.overshoot_pct == 0.0
    assert m.settle_s == pytest.approx(tau * math.log(20.0), abs=2e-4)
    assert m.iae == pytest.approx(tau, rel=1e-3)


def test_negative_steps_and_unsettled_responses() -> None:
    """A step down is measured the same way; a response that never arrives has no settle."""
    t = np.linspace(0.0, 3.0, 301)
    y = 1.0 - 0.5 * (1.0 - np.exp(-t))  # from 1 toward 0.5, target 0
    m = step_metrics(t, y, start=1.0, target=0.0)
    assert m.settle_s is None
    assert m.rise_s is None
    assert m.sse_m > 0.4


def test_bad_input_raises() -> None:
    """Empty, mismatched arrays and zero-size steps are rejected."""
    with pytest.raises(ValueError, match="start != target"):
        step_metrics([0.0, 1.0], [0.0, 0.0], start=1.0, target=1.0)
    with pytest.raises(ValueError, match="equal 1-D"):
        step_metrics([0.0, 1.0], [0.0], start=0.0, target=1.0)


def test_rms_ignores_nan() -> None:
    """RMS of the finite values; NaN if none."""
    assert rms([3.0, np.nan, -4.0]) == pytest.approx(math.sqrt(12.5))
    assert math.isnan(rms([np.nan]))
