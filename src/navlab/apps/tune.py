"""``navlab tune``: relay (Ziegler–Nichols family), model-based and iterative PID tuning in flight.

Per axis: a relay flight around a hover setpoint (:class:`~navlab.control.experiments.
RelayExperiment`) gives Ku and Tu and a fitted model; then one step flight per rule
(1 m in x or y, 0.5 m in z) with that rule's gains on the axis, and one with the shipped
defaults on the same seed, measures hold error, overshoot, settling time and IAE. The
*best* rule of an axis is, among the rules whose step settled with at most
:data:`MAX_OVERSHOOT_PCT` overshoot, the one with the lowest hold RMS on that axis
(ties: lower IAE); if none qualifies, the lowest IAE.

``sim=True`` flies the lockstep simulator (seeded); otherwise the arena's real drone
through :func:`~navlab.runtime.realtime.fly_realtime` (drone 0 only).
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from navlab.apps.tune_flights import (
    _MODEL_DESIGNS,
    AXES,
    MODEL_RULES,
    RelayRun,
    RuleFlight,
    TuneError,
    _analyse_relay,
    _axis_gains,
    _Flyer,
    _r,
    _relay_flight,
    _step_flight,
    default_relay,
    run_relay,
    run_sweep,
)
from navlab.apps.tune_report import output_unit, save_gains, tune_figures
from navlab.config import ArenaConfig
from navlab.control import ControllerConfig, PidGains, ThrottleMode
from navlab.control.autotune import (
    RelayResult,
    TuningRule,
    rule_gains,
)
from navlab.control.experiments import (
    RelaySettings,
)
from navlab.control.identify import PlantModel
from navlab.control.iterative import GainRange, IterativeConfig, IterativeResult, iterative_tune
from navlab.control.response import StepMetrics
from navlab.errors import InputError
from navlab.viz.figures import save_figure

__all__ = [
    "AXES",
    "MAX_OVERSHOOT_PCT",
    "AxisTune",
    "RelayRun",
    "RuleFlight",
    "TuneError",
    "TuneResult",
    "default_iterative",
    "default_relay",
    "design_rules",
    "output_unit",
    "run_relay",
    "run_sweep",
    "run_tune",
    "save_gains",
    "tune_figures",
]

_log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


MAX_OVERSHOOT_PCT = 25.0
"""Largest step overshoot of a rule that can be *best*, %."""


def default_iterative(axis: str, config: ControllerConfig) -> IterativeConfig:
    """The iterative tuner's ranges of an axis (x, y in µs/m; ALT_HOLD z in (m/s)/m)."""
    if axis == "z" and config.throttle_mode == ThrottleMode.ALT_HOLD:
        return IterativeConfig(
            kp=GainRange(0.5, 6.0), ki=GainRange(0.0, 2.0), kd=GainRange(0.0, 1.0),
            kp_from_top=True,
        )  # fmt: skip
    if axis == "z":
        return IterativeConfig(
            kp=GainRange(100.0, 1000.0), ki=GainRange(0.0, 500.0), kd=GainRange(0.0, 500.0),
            kp_from_top=True,
        )  # fmt: skip
    # P alone never settles a double integrator with delay, so the Kp phase walks the
    # whole range (21 flights) before Kd can damp it: the budget leaves room for Kd and Ki.
    return IterativeConfig(
        kp=GainRange(200.0, 2000.0), ki=GainRange(0.0, 600.0), kd=GainRange(0.0, 1000.0),
        max_evaluations=45,
    )  # fmt: skip


@dataclass(frozen=True, slots=True, eq=False)
class AxisTune:
    """Everything tuned and measured on one axis.

    Attributes
    ----------
    axis : str
    relay : RelayResult or None
        None for ``method="iterative"``.
    model : PlantModel or None
        The model fitted to the relay data.
    relay_record : tuple of 4 ndarray or None
        The relay phase: times (s), errors (m), outputs, positions (m).
    rules : dict of str to RuleFlight
    default : RuleFlight
        The shipped gains on the same seed.
    best : str
        The best rule's name.
    iterative : IterativeResult or None
    ultimate : RelayRun or None
        The relay run with the ultimate point the rules used.
    skipped : dict of str to str
        Rules asked for but not flown, with the reason (no model, a design that failed).
    """

    axis: str
    relay: RelayResult | None
    model: PlantModel | None
    relay_record: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = field(repr=False)
    rules: dict[str, RuleFlight]
    default: RuleFlight
    best: str
    iterative: IterativeResult | None = None
    ultimate: RelayRun | None = None
    skipped: dict[str, str] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The ``axes.AXIS`` object of ``navlab tune --json``.

        ``ku`` and ``tu_s`` are the ultimate point the rules were computed from (the fitted
        model's, ``ultimate_from``); ``relay.ku_describing`` and ``relay.tu_s`` are the
        relay's own describing-function estimate.
        """
        u = self.ultimate
        out: dict[str, Any] = {
            "ku": None if u is None else round(u.ku, 4),
            "tu_s": None if u is None else round(u.tu_s, 4),
            "ultimate_from": None if u is None else u.source,
        }
        if self.relay is not None:
            out["relay"] = {
                "ku_describing": round(self.relay.ku, 4),
                "tu_s": round(self.relay.tu_s, 4),
                "amplitude_m": round(self.relay.amplitude, 5),
                "relay_amplitude": self.relay.relay_amplitude,
                "hysteresis_m": self.relay.hysteresis,
                "cycles": self.relay.cycles,
            }
        if self.model is not None:
            out["model"] = {
                "gain": round(self.model.gain, 6),
                "lag_s": round(self.model.lag_s, 4),
                "delay_s": round(self.model.delay_s, 4),
                "rmse_m": round(self.model.rmse, 5),
                "disturbance_tau_s": _r(self.model.disturbance_tau_s, 4),
                "horizon_s": _r(self.model.horizon_s, 4),
            }
        out["rules"] = {name: f.to_json() for name, f in self.rules.items()}
        out["skipped"] = dict(self.skipped)
        out["default"] = self.default.to_json()
        out["best"] = self.best
        if self.iterative is not None:
            out["iterative"] = {
                "converged": self.iterative.converged,
                "evaluations": self.iterative.evaluations,
                "reason": self.iterative.reason,
                "trials": [
                    {
                        "phase": t.phase,
                        "kp": round(t.gains.kp, 4),
                        "ki": round(t.gains.ki, 4),
                        "kd": round(t.gains.kd, 4),
                        **t.metrics.to_json(),
                    }
                    for t in self.iterative.trials
                ],
            }
        return out


@dataclass(frozen=True, slots=True, eq=False)
class TuneResult:
    """Outcome of :func:`run_tune`.

    Attributes
    ----------
    method : str
    seed : int
    axes : dict of str to AxisTune
    figures : tuple of Path
    seconds : float
        Flight time of all experiments (simulated, or wall clock on hardware), s.
    """

    method: str
    seed: int
    axes: dict[str, AxisTune]
    figures: tuple[Path, ...]
    seconds: float

    def best_gains(self) -> dict[str, PidGains]:
        """The best rule's gains per tuned axis."""
        return {a: t.rules[t.best].gains for a, t in self.axes.items()}

    def to_json(self) -> dict[str, Any]:
        """``{"axes": {...}, "best": {AXIS: {"rule", "kp", ...}}, ...}`` (the contract)."""
        return {
            "method": self.method,
            "seed": self.seed,
            "axes": {a: t.to_json() for a, t in self.axes.items()},
            "best": {
                a: {"rule": t.best, **t.rules[t.best].to_json()} for a, t in self.axes.items()
            },
            "figures": [str(p) for p in self.figures],
            "seconds": round(self.seconds, 2),
        }


def _best(rules: dict[str, RuleFlight]) -> str:
    ok = [f for f in rules.values() if f.ok and f.metrics is not None]
    good = [f for f in ok if f.metrics is not None and f.metrics.overshoot_pct <= MAX_OVERSHOOT_PCT]
    if good:
        return min(good, key=lambda f: (f.hold_rms_m, f.metrics.iae if f.metrics else 0.0)).name
    pool = ok or list(rules.values())
    return min(pool, key=lambda f: f.metrics.iae if f.metrics else math.inf).name


def design_rules(
    rules: Sequence[str], model: PlantModel | None, ku: float, tu_s: float, base: PidGains
) -> tuple[dict[str, PidGains], dict[str, str]]:
    """Gains for each rule, and the rules that cannot be designed with the reason why.

    Parameters
    ----------
    rules : sequence of str
        :class:`TuningRule` values and the model-based designs (``MODEL_RULES``).
    model : PlantModel or None
        The plant fitted to the relay record (None: the fit failed).
    ku, tu_s : float
        The ultimate gain and period, s.
    base : PidGains
        The loop's current gains (limits and filters are kept).

    Returns
    -------
    gains : dict of str to PidGains
    skipped : dict of str to str
        Rule → why it was not designed (never silently dropped).
    """
    gains: dict[str, PidGains] = {}
    skipped: dict[str, str] = {}
    for r in rules:
        try:
            if r in _MODEL_DESIGNS:
                if model is None:
                    raise ValueError("no plant model: the fit to the relay record failed")
                gains[r] = _MODEL_DESIGNS[r](model, base)
            else:
                gains[r] = rule_gains(r, ku, tu_s, base)
        except ValueError as err:
            skipped[r] = str(err)
    return gains, skipped


def run_tune(
    arena: ArenaConfig,
    *,
    axes: Sequence[str] = AXES,
    method: str = "relay",
    rules: Sequence[str] | None = None,
    sim: bool = True,
    seed: int = 0,
    out: Path | None = None,
    base_dir: Path | None = None,
    relay: dict[str, RelaySettings] | None = None,
    iterative: dict[str, IterativeConfig] | None = None,
    stop: threading.Event | None = None,
    progress: Callable[[float, float, str], None] | None = None,
    on_skip: Callable[[str, str, str], None] | None = None,
) -> TuneResult:
    """Tune the arena's drone 0, axis by axis; measure every rule against the defaults.

    Parameters
    ----------
    arena : ArenaConfig
        Its ``control:`` gains are the starting point (other axes keep them).
    axes : sequence of {"x", "y", "z"}
    method : {"relay", "iterative"}
    rules : sequence of str, optional
        Relay: which rules to fly (:class:`TuningRule` values and ``simc``; default all).
    sim : bool
        Lockstep simulator (True) or the real drone (False: ``drones.0.address`` needed).
    seed : int
    out : Path, optional
        Directory for the figures.
    base_dir : Path, optional
        Directory of the arena file (hardware: relative calibration paths).
    relay : dict of str to RelaySettings, optional
        Per axis (default :func:`default_relay`).
    iterative : dict of str to IterativeConfig, optional
        Per axis (default :func:`default_iterative`).
    stop : threading.Event, optional
        Hardware: set it to land and end.
    progress : callable, optional
        Called with (seconds flown, seconds expected, what is flying: "x: relay
        experiment", "x: step with the h2 gains", ...).
    on_skip : callable, optional
        Called with (axis, rule, reason) for each rule that cannot be flown (its design
        failed, or it needs a model the fit did not give); also logged and listed in
        :attr:`AxisTune.skipped`.

    Raises
    ------
    InputError
        Bad axis, method or rule; no drone address without ``sim``.
    TuneError
        An experiment failed.
    """
    for a in axes:
        if a not in AXES:
            raise InputError(f"--axis: unknown axis {a!r} (x, y, z or all)")
    if method not in ("relay", "iterative"):
        raise InputError(f"--method: unknown method {method!r} (relay, iterative)")
    known = [*(r.value for r in TuningRule), *MODEL_RULES]
    chosen = known if rules is None else list(rules)
    if not chosen:
        raise InputError(f"--rule: name at least one rule (one of {', '.join(known)}, all)")
    for r in chosen:
        if r not in known:
            raise InputError(f"--rule: unknown rule {r!r} (one of {', '.join(known)}, all)")
    if not sim and arena.drones[0].address is None:
        raise InputError("drones.0.address: needed to tune a real drone (or use --sim)")
    expected = len(axes) * (50.0 + 32.0 * (len(chosen) + 1))
    flyer = _Flyer(
        arena, sim=sim, seed=seed, base_dir=base_dir, stop=stop,
        progress=None if progress is None else (lambda t, label: progress(t, expected, label)),
    )  # fmt: skip
    config = flyer.arena.controller_config()
    results: dict[str, AxisTune] = {}
    figures: list[Path] = []
    for axis in axes:
        base = _axis_gains(config, axis)
        default = _step_flight(flyer, config, axis, "default", base)
        if method == "iterative":
            icfg = (iterative or {}).get(axis) or default_iterative(axis, config)

            def evaluate(gains: PidGains, axis: str = axis) -> StepMetrics:
                f = _step_flight(flyer, config, axis, "iterative", gains)
                if f.metrics is None:
                    return StepMetrics(None, math.inf, None, math.inf, math.inf)
                return f.metrics

            res = iterative_tune(evaluate, base, icfg)
            final = _step_flight(flyer, config, axis, "iterative", res.gains)
            flights = {"iterative": final}
            results[axis] = AxisTune(axis, None, None, None, flights, default, "iterative", res)
        else:
            settings = (relay or {}).get(axis) or default_relay(axis, config)
            exp = _relay_flight(flyer, config, axis, settings)
            run, (t, e, u, y) = _analyse_relay(exp)
            model = run.model
            designed, skipped = design_rules(chosen, model, run.ku, run.tu_s, base)
            for r, why in skipped.items():
                _log.warning("tune %s: rule %s not flown: %s", axis, r, why)
                if on_skip is not None:
                    on_skip(axis, r, why)
            flights = {r: _step_flight(flyer, config, axis, r, g) for r, g in designed.items()}
            if not flights:
                reasons = "; ".join(f"{r}: {why}" for r, why in skipped.items())
                raise TuneError(f"relay on {axis}: no rule could be flown ({reasons})")
            results[axis] = AxisTune(
                axis, run.relay, model, (t, e, u, y), flights, default, _best(flights), None, run,
                skipped,
            )  # fmt: skip
        if out is not None:
            for name, fig in tune_figures(results[axis], config, sim=sim).items():
                figures.append(save_figure(fig, Path(out) / name))
    return TuneResult(method, seed, results, tuple(figures), flyer.elapsed_s)
