"""Relay tuning on the lockstep simulator against a brute-force sweep, and against the defaults.

The Ku/Tu comparison flies in calm air (the arena's ``sim:`` turbulence off): the sweep's
growth-per-cycle is a ratio of peaks, and gusts of the size of the oscillation make it
noise. The hold comparisons fly the default (turbulent) simulator. The sweep is on z
only: x's Tu is ≈3 s, so a sweep needs ~15 s per gain (≈100 s of flight), too long for
the suite; x's relay is checked against the sweep value measured once (README).

Measured (seed 0, calm): sweep (kick 0.03 m) Ku 9.27, Tu 0.691 s; the relay's own
describing-function estimate Ku 7.21 (22 % low: with a dominant dead time the relay's
harmonics leak through), Tu 0.765 s; the model fitted to the same relay record (multi-step
prediction error) puts the −180° crossing at Ku 9.27, Tu 0.664 s, within 4 %. x flies the
whole relay + design in the default turbulence (≈ 60 s of simulated flight).
"""

from __future__ import annotations

import pytest

from navlab.apps.flight_demo import paper_arena
from navlab.apps.tune import TuneResult, design_rules, run_relay, run_sweep, run_tune
from navlab.config import ArenaConfig

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

SEED = 0
CALM = {"drone": {"turbulence_sigma_m_s2": 0.0, "turbulence_z_sigma_m_s2": 0.0}}


@pytest.fixture(scope="module")
def calm_arena() -> ArenaConfig:
    """The paper's arena without turbulence."""
    return paper_arena().model_copy(update={"sim": CALM})


@pytest.fixture(scope="module")
def z_relay_and_sweep(calm_arena: ArenaConfig) -> tuple[float, float, float, float, float]:
    """(relay Ku, relay Tu, sweep Ku, sweep Tu, describing-function Ku) of z in calm air."""
    run = run_relay(calm_arena, "z", seed=SEED)
    assert run.source == "model"
    ku, tu, _ = run_sweep(calm_arena, "z", [7.0, 8.0, 9.0, 10.0, 11.0], seed=SEED, kick_m=0.03)
    return run.ku, run.tu_s, ku, tu, run.relay.ku


@pytest.fixture(scope="module")
def z_tune() -> TuneResult:
    """Relay + two rules on z in the default (turbulent) simulator."""
    return run_tune(paper_arena(), axes=["z"], rules=["pd", "classic_pid"], sim=True, seed=SEED)


Relay = tuple[float, float, float, float, float]


def test_relay_ku_and_tu_within_15_percent_of_the_sweep_z(z_relay_and_sweep: Relay) -> None:
    """The issue's criterion: relay Ku and Tu within 15 % of the brute-force sweep's.

    The relay's ultimate point comes through the model fitted to its record.
    """
    ku_r, tu_r, ku_s, tu_s, _ = z_relay_and_sweep
    assert ku_r == pytest.approx(ku_s, rel=0.15)
    assert tu_r == pytest.approx(tu_s, rel=0.15)


def test_describing_function_alone_underestimates_ku(z_relay_and_sweep: Relay) -> None:
    """Why the model is used: 4d/(πa) alone comes out well below the sweep's Ku."""
    _, _, ku_s, _, ku_describing = z_relay_and_sweep
    assert ku_describing < 0.9 * ku_s


def test_best_rule_holds_within_20_percent_of_the_defaults_z(z_tune: TuneResult) -> None:
    """The best rule's hold RMS on z is at most 1.2 × the shipped gains' on the same seed."""
    z = z_tune.axes["z"]
    best = z.rules[z.best]
    assert best.ok
    assert z.default.ok
    assert best.hold_rms_m <= 1.2 * z.default.hold_rms_m
    assert z_tune.best_gains()["z"] == best.gains


@pytest.fixture(scope="module")
def x_tune() -> TuneResult:
    """Relay + the model-based designs on x in the default (turbulent) simulator."""
    return run_tune(paper_arena(), axes=["x"], rules=["h2", "h2_robust"], sim=True, seed=SEED)


def test_x_relay_in_turbulence_finds_the_still_air_ultimate_point(x_tune: TuneResult) -> None:
    """In gusts of 0.3 m/s² the model still finds the still-air ultimate point.

    Still-air sweep (measured once, see the README): Ku 518 µs/m, Tu 2.73 s. Seed 0 gives
    Ku 591 (+14 %), Tu 2.53 s (−7 %); the output-error fit it replaced gave a 0.7 s delay.
    """
    x = x_tune.axes["x"]
    assert x.ultimate is not None
    assert x.ultimate.source == "model"
    assert x.relay is not None
    assert x.relay.period_spread < 0.35
    assert x.ultimate.ku == pytest.approx(518.0, rel=0.25)
    assert x.ultimate.tu_s == pytest.approx(2.73, rel=0.25)
    assert x.model is not None
    assert 0.05 <= x.model.delay_s <= 0.15


def test_best_design_holds_within_20_percent_of_the_defaults_x(x_tune: TuneResult) -> None:
    """The issue's criterion on x in turbulence: the best design within 1.2 × the defaults.

    The best model-based design's hold RMS after a 1 m step against the hand-tuned
    defaults' on the same seed (seeds 0–9 in the README). Which of h2 and its softer
    hedge wins a seed depends on the gusts and the camera noise of that flight.
    """
    x = x_tune.axes["x"]
    assert x.best in {"h2", "h2_robust"}
    assert x.rules["h2"].ok
    assert x.rules["h2_robust"].ok  # the hedge flies, softer
    assert x.rules["h2_robust"].gains.kp < x.rules["h2"].gains.kp
    best = x.rules[x.best]
    assert x.default.ok
    assert best.hold_rms_m <= 1.2 * x.default.hold_rms_m
    assert best.metrics is not None
    assert best.metrics.overshoot_pct < 10.0


def test_iterative_tuner_converges_in_flight_z() -> None:
    """The paper's iterative tuner on z in the simulator ends inside its ranges, converged.

    It stops after its first flight (Kp from the top of the range is under the error
    threshold); measured 4.7 mm hold against the defaults' 7.9 mm. x and y take 34–36
    flights (README), too long for the suite; the procedure itself is tested on a model in
    ``tests/control/test_autotune.py``.
    """
    res = run_tune(paper_arena(), axes=["z"], method="iterative", sim=True, seed=SEED)
    z = res.axes["z"]
    assert z.iterative is not None
    assert z.iterative.converged
    flight = z.rules["iterative"]
    assert flight.ok
    g = flight.gains
    assert 0.5 <= g.kp <= 6.0
    assert 0.0 <= g.ki <= 2.0
    assert 0.0 <= g.kd <= 1.0
    assert flight.hold_rms_m <= 1.2 * z.default.hold_rms_m


def test_rules_that_cannot_be_designed_are_reported_with_why(z_tune: TuneResult) -> None:
    """A model rule without a model, or bad ultimate values: skipped with the reason, not lost."""
    base = paper_arena().controller_config().z
    gains, skipped = design_rules(["pd", "h2", "simc"], None, 1.0, 2.0, base)
    assert set(gains) == {"pd"}
    assert skipped == {
        "h2": "no plant model: the fit to the relay record failed",
        "simc": "no plant model: the fit to the relay record failed",
    }
    gains, skipped = design_rules(["classic_pid"], None, -1.0, 2.0, base)
    assert not gains
    assert "ku > 0" in skipped["classic_pid"]
    assert z_tune.to_json()["axes"]["z"]["skipped"] == {}
