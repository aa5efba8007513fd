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

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from matplotlib.figure import Figure
from numpy.typing import NDArray

from navlab.config import ArenaConfig, load_arena
from navlab.control import ControllerConfig, PidGains, PositionController, ThrottleMode
from navlab.control.autotune import (
    RelayResult,
    SweepPoint,
    TuningRule,
    rule_gains,
    ultimate_from_sweep,
)
from navlab.control.design import h2_gains, simc_gains
from navlab.control.experiments import (
    RecordingController,
    RelayExperiment,
    RelaySettings,
    SweepExperiment,
)
from navlab.control.identify import PlantModel, fit_relay_model
from navlab.control.iterative import GainRange, IterativeConfig, IterativeResult, iterative_tune
from navlab.control.response import StepMetrics, rms
from navlab.errors import InputError, NavlabError
from navlab.files import read_yaml, write_atomic
from navlab.missions import MissionSpec, Waypoint
from navlab.runtime.flight import fly_lockstep
from navlab.runtime.flight_metrics import hold_mask, step_records
from navlab.runtime.pipeline import DroneController
from navlab.runtime.realtime import fly_realtime
from navlab.viz.figures import gain_units, relay_figure, save_figure, tune_step_figure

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
    "output_unit",
    "run_relay",
    "run_sweep",
    "run_tune",
    "save_gains",
    "tune_figures",
]

FloatArray = NDArray[np.float64]

AXES = ("x", "y", "z")
"""The tunable axes, in controller order."""

MAX_OVERSHOOT_PCT = 25.0
"""Largest step overshoot of a rule that can be *best*, %."""

ROBUST_MS = 1.6
"""Peak-sensitivity bound of the ``h2_robust`` design."""

_MODEL_DESIGNS: dict[str, Callable[[PlantModel, PidGains], PidGains]] = {
    "simc": simc_gains,
    "h2": h2_gains,
    "h2_robust": lambda model, base: h2_gains(model, base, ms_max=ROBUST_MS),
}
MODEL_RULES = tuple(_MODEL_DESIGNS)
"""Names of the model-based rules in the results: SIMC on the fitted model
(:func:`~navlab.control.design.simc_gains`) and the minimum-variance design under the
identified turbulence (:func:`~navlab.control.design.h2_gains`) with Ms ≤ 2 and, as a
hedge against a fitted delay that came out short, Ms ≤ :data:`ROBUST_MS`. Which one
flies better is left to the step flights, like every other candidate."""

_HOVER_Z_M = 1.0
_SETTLE_S = 3.0
_HOLD_S = 15.0  # at the step's target: 12 s of hold error after the 3 s to settle


class TuneError(NavlabError):
    """A tuning experiment failed (no consistent relay cycles, a crash, a lost drone)."""


def default_relay(axis: str, config: ControllerConfig) -> RelaySettings:
    """Relay settings of an axis: ±100 µs (x, y, MANUAL z) or ±0.3 m/s climb (ALT_HOLD z).

    x and y need a swing well above the air's own disturbance: at ±50 µs the ~3 s cycles
    were too irregular to analyse in the simulator's turbulence; ±100 µs gives cycles of
    about ±0.4 m that agree within 16 % (so the box is 1 m and the tolerance 35 %). The
    relay runs at least 45 s on x/y (≈ 18 cycles) and 8 s on z (≈ 12): the model fit's
    delay varied by 40 % between seeds on records of 4–5 cycles, 30 % on 12 cycles.
    """
    if axis == "z" and config.throttle_mode == ThrottleMode.ALT_HOLD:
        return RelaySettings(0.3, hysteresis=0.01, box_m=0.35, min_run_s=8.0)
    return RelaySettings(
        100.0, hysteresis=0.02, box_m=1.0, timeout_s=60.0, growth_limit=4.0, tolerance=0.35,
        min_run_s=45.0,
    )  # fmt: skip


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


def _axis_gains(config: ControllerConfig, axis: str) -> PidGains:
    return {"x": config.x, "y": config.y, "z": config.z}[axis]


def _with_gains(config: ControllerConfig, axis: str, gains: PidGains) -> ControllerConfig:
    if axis == "x":
        return replace(config, x=gains)
    if axis == "y":
        return replace(config, y=gains)
    return replace(config, z=gains)


@dataclass(frozen=True, slots=True, eq=False)
class _Track:
    """What one tuning flight recorded (drone 0), on either runtime."""

    t_s: FloatArray  # (F,)
    position_m: FloatArray  # (F, 3): truth in the simulator, the estimate on hardware
    setpoint_m: FloatArray  # (F, 3), NaN: none
    phase: NDArray[np.object_]  # (F,)
    crashed: bool


class _Flyer:
    """Flies one mission with one controller, lockstep or real time."""

    def __init__(
        self,
        arena: ArenaConfig,
        *,
        sim: bool,
        seed: int,
        base_dir: Path | None,
        stop: threading.Event | None,
        progress: Callable[[float, str], None] | None,
    ) -> None:
        self.arena = arena.model_copy(update={"drones": arena.drones[:1]})
        self.sim = sim
        self.seed = seed
        self.base_dir = base_dir
        self.stop = stop
        self.progress = progress
        self.elapsed_s = 0.0  # simulated (or wall-clock) seconds flown so far

    def fly(self, mission: MissionSpec, controller: DroneController, label: str = "") -> _Track:
        """Fly ``mission`` with ``controller``; progress reports ``label`` as the phase."""
        done = self.elapsed_s

        def tick(t: float) -> None:
            if self.progress is not None:
                self.progress(done + t, label)

        if self.sim:
            log = fly_lockstep(
                self.arena, [mission], seed=self.seed, controllers=[controller],
                max_seconds=mission.max_duration_s + 15.0, progress=tick,
            )  # fmt: skip
            self.elapsed_s += log.seconds
            return _Track(
                log.t_s, log.truth_m[:, 0], log.setpoint_m[:, 0], log.phase[:, 0], log.crashed[0]
            )
        res = fly_realtime(
            self.arena, [mission], sim=False, base_dir=self.base_dir, seed=self.seed,
            max_seconds=mission.max_duration_s + 15.0, stop=self.stop, progress=tick,
            controllers=[controller],
        )  # fmt: skip
        self.elapsed_s += res.seconds
        if any(res.link_lost):
            raise TuneError("the drone's link was lost during a tuning flight")
        return _Track(res.t_s, res.estimate_m[:, 0], res.setpoint_m[:, 0], res.phase[:, 0], False)


@dataclass(frozen=True, slots=True, eq=False)
class RuleFlight:
    """One step flight with one set of gains on the tuned axis.

    Attributes
    ----------
    name : str
        The rule (:class:`TuningRule` value, ``simc``, ``iterative`` or ``default``).
    gains : PidGains
    metrics : StepMetrics or None
        The step on the tuned axis (None: no step found, e.g. the flight was cut short).
    hold_rms_m : float
        RMS error on the tuned axis once the setpoint has been held 3 s, m (NaN: none).
    crashed : bool
    t_s, position_m, setpoint_m, output : ndarray
        The flight for figures: times (F,), s; positions and setpoints (F, 3), m; the
        tuned axis's controller demand at each control step (F',) with its times ``output_t_s``.
    output_t_s : ndarray
    phase : ndarray of shape (F,), object
        Mission phase per frame (empty if not recorded).
    """

    name: str
    gains: PidGains
    metrics: StepMetrics | None
    hold_rms_m: float
    crashed: bool
    t_s: FloatArray = field(repr=False)
    position_m: FloatArray = field(repr=False)
    setpoint_m: FloatArray = field(repr=False)
    output_t_s: FloatArray = field(repr=False)
    output: FloatArray = field(repr=False)
    phase: NDArray[np.object_] = field(repr=False, default_factory=lambda: np.empty(0, object))

    @property
    def ok(self) -> bool:
        """The step settled and the drone did not crash."""
        return not self.crashed and self.metrics is not None and self.metrics.settle_s is not None

    def to_json(self) -> dict[str, Any]:
        """``{kp, ki, kd, hold_rms_m, overshoot_pct, settle_s, iae, ...}`` (the contract)."""
        m = self.metrics
        return {
            "kp": round(self.gains.kp, 4),
            "ki": round(self.gains.ki, 4),
            "kd": round(self.gains.kd, 4),
            "hold_rms_m": _r(self.hold_rms_m),
            "overshoot_pct": None if m is None else round(m.overshoot_pct, 2),
            "settle_s": None if m is None or m.settle_s is None else round(m.settle_s, 3),
            "iae": None if m is None else round(m.iae, 4),
            "rise_s": None if m is None or m.rise_s is None else round(m.rise_s, 3),
            "sse_m": None if m is None else round(m.sse_m, 4),
            "ok": self.ok,
        }


def _r(value: float, digits: int = 5) -> float | None:
    return None if not math.isfinite(value) else round(value, digits)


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


# -- flights -------------------------------------------------------------------------------
def _hover_point(arena: ArenaConfig) -> tuple[float, float, float]:
    x, y, _ = arena.drones[0].start_m
    return (float(x), float(y), _HOVER_Z_M)


def _step_mission(axis: str, hover: tuple[float, float, float]) -> MissionSpec:
    k = AXES.index(axis)
    size = 0.5 if axis == "z" else 1.0
    b = list(hover)
    b[k] += size
    return MissionSpec(
        name=f"tune step {axis}",
        kind="waypoints",
        waypoints=(Waypoint(hover, 0.05, 3.0), Waypoint((b[0], b[1], b[2]), 0.05, _HOLD_S)),
        max_duration_s=60.0,
    )


def _step_flight(
    flyer: _Flyer, config: ControllerConfig, axis: str, name: str, gains: PidGains
) -> RuleFlight:
    k = AXES.index(axis)
    mission = _step_mission(axis, _hover_point(flyer.arena))
    ctl = RecordingController(PositionController(_with_gains(config, axis, gains)), k)
    tr = flyer.fly(mission, ctl, f"{axis}: step with the {name} gains")
    fly = tr.phase == "fly"
    sp = tr.setpoint_m[:, k]
    held = hold_mask(tr.t_s, tr.setpoint_m, fly, _SETTLE_S)
    err = tr.position_m[:, k] - sp
    hold = rms(err[held]) if held.any() else math.nan
    steps = step_records(tr.t_s, tr.position_m, tr.setpoint_m, fly, min_step_m=0.1, band_m=0.05)
    metrics = next((s.metrics for s in steps if s.axis == axis), None)
    return RuleFlight(
        name, gains, metrics, hold, tr.crashed, tr.t_s, tr.position_m, tr.setpoint_m,
        np.asarray(ctl.t_s), np.asarray(ctl.output), tr.phase,
    )  # fmt: skip


def _relay_flight(
    flyer: _Flyer, config: ControllerConfig, axis: str, settings: RelaySettings
) -> RelayExperiment:
    exp = RelayExperiment(PositionController(config), AXES.index(axis), settings)
    seconds = settings.warmup_s + settings.timeout_s + 2.0
    mission = MissionSpec.hover(_hover_point(flyer.arena), seconds=seconds, name=f"relay {axis}")
    tr = flyer.fly(mission, exp, f"{axis}: relay experiment")
    if tr.crashed:
        raise TuneError(f"relay on {axis}: the drone crashed")
    if exp.result is None:
        raise TuneError(f"relay on {axis}: {exp.state.value}: {exp.reason or 'never started'}")
    return exp


@dataclass(frozen=True, slots=True)
class RelayRun:
    """A relay experiment and the ultimate point it gives.

    Attributes
    ----------
    relay : RelayResult
        The limit cycle and its describing-function estimate (``relay.ku``, ``relay.tu_s``).
    model : PlantModel or None
        The model fitted to the relay record (None if the fit failed).
    ku, tu_s : float
        The ultimate point used for the rules: the fitted model's −180° crossing
        (:meth:`PlantModel.ultimate`) when there is a model, else the relay's own.
    source : str
        ``"model"`` or ``"relay"``.
    """

    relay: RelayResult
    model: PlantModel | None
    ku: float
    tu_s: float
    source: str


def _analyse_relay(exp: RelayExperiment) -> tuple[RelayRun, tuple[FloatArray, ...]]:
    assert exp.result is not None
    t, e, u, y = exp.record()
    span = t >= exp.t_start_s if exp.t_start_s is not None else t >= t[0]
    try:
        model: PlantModel | None = fit_relay_model(t[span], y[span], u[span], relay=exp.result)
    except ValueError:
        model = None
    ultimate = None if model is None else model.ultimate()
    if ultimate is None:
        run = RelayRun(exp.result, model, exp.result.ku, exp.result.tu_s, "relay")
    else:
        run = RelayRun(exp.result, model, ultimate[0], ultimate[1], "model")
    return run, (t, e, u, y)


def run_relay(
    arena: ArenaConfig, axis: str, *, seed: int = 0, settings: RelaySettings | None = None
) -> RelayRun:
    """One relay experiment on one axis in the lockstep simulator (no rule flights).

    Parameters
    ----------
    arena : ArenaConfig
    axis : {"x", "y", "z"}
    seed : int
    settings : RelaySettings, optional
        Default :func:`default_relay`.

    Raises
    ------
    TuneError
        The relay found no consistent cycles, aborted, or the drone crashed.
    """
    if axis not in AXES:
        raise InputError(f"--axis: unknown axis {axis!r} (x, y, z or all)")
    flyer = _Flyer(arena, sim=True, seed=seed, base_dir=None, stop=None, progress=None)
    config = flyer.arena.controller_config()
    exp = _relay_flight(flyer, config, axis, settings or default_relay(axis, config))
    return _analyse_relay(exp)[0]


def run_sweep(
    arena: ArenaConfig,
    axis: str,
    kps: Sequence[float],
    *,
    seed: int = 0,
    segment_s: float = 8.0,
    kick_m: float = 0.1,
) -> tuple[float, float, list[SweepPoint]]:
    """Brute-force (Ku, Tu) of one axis in the lockstep simulator: P-only gains raised in flight.

    Parameters
    ----------
    arena : ArenaConfig
    axis : {"x", "y", "z"}
    kps : sequence of float
        Gains to try, increasing; the sweep stops at the first that sustains oscillation.
    seed : int
    segment_s : float
        Flight time per gain, s.
    kick_m : float
        Setpoint kick that excites each run, m.

    Returns
    -------
    ku, tu_s, points
        See :func:`~navlab.control.autotune.ultimate_from_sweep`.
    """
    flyer = _Flyer(arena, sim=True, seed=seed, base_dir=None, stop=None, progress=None)
    config = flyer.arena.controller_config()
    exp = SweepExperiment(
        PositionController(config), AXES.index(axis), kps, segment_s=segment_s, kick_m=kick_m
    )
    seconds = exp.warmup_s + segment_s * len(kps) + 1.0
    flyer.fly(MissionSpec.hover(_hover_point(flyer.arena), seconds=seconds), exp)
    try:
        ku, tu = ultimate_from_sweep(exp.points)
    except ValueError as err:
        raise TuneError(f"sweep on {axis}: {err}") from err
    return ku, tu, exp.points


def _best(rules: dict[str, RuleFlight]) -> str:
    ok = [f for f in rules.values() if f.ok and f.metrics is not None]
    good = [f for f in ok if f.metrics is not None and f.metrics.overshoot_pct <= MAX_OVERSHOOT_PCT]
    if good:
        return min(good, key=lambda f: (f.hold_rms_m, f.metrics.iae if f.metrics else 0.0)).name
    pool = ok or list(rules.values())
    return min(pool, key=lambda f: f.metrics.iae if f.metrics else math.inf).name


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
            flights = {}
            for r in chosen:
                if r in _MODEL_DESIGNS:
                    if model is None:
                        continue
                    try:
                        gains = _MODEL_DESIGNS[r](model, base)
                    except ValueError:
                        continue
                else:
                    gains = rule_gains(r, run.ku, run.tu_s, base)
                flights[r] = _step_flight(flyer, config, axis, r, gains)
            if not flights:
                raise TuneError(
                    f"relay on {axis}: no rule to fly (the model-based rules need a model, "
                    "and the fit to the relay record failed)"
                )
            results[axis] = AxisTune(
                axis, run.relay, model, (t, e, u, y), flights, default, _best(flights), None, run
            )
        if out is not None:
            for name, fig in tune_figures(results[axis], config, sim=sim).items():
                figures.append(save_figure(fig, Path(out) / name))
    return TuneResult(method, seed, results, tuple(figures), flyer.elapsed_s)


def output_unit(axis: str, config: ControllerConfig) -> str:
    """Unit of an axis's PID output: ``"m/s"`` (altitude-hold z: climb rate) or ``"µs"``."""
    return "m/s" if axis == "z" and config.throttle_mode == ThrottleMode.ALT_HOLD else "µs"


def _gains_text(gains: PidGains, unit: str) -> str:
    kp, ki, kd = gain_units(unit)
    return f"kp {gains.kp:.4g} {kp}, ki {gains.ki:.4g} {ki}, kd {gains.kd:.4g} {kd}"


def _origin_text(tune: AxisTune, name: str, unit: str) -> str:
    if name == "default":
        return "the shipped defaults"
    if name == "iterative":
        return "the paper's iterative tuner"
    if name in _MODEL_DESIGNS:
        return "designed on the model fitted to the relay record"
    u = tune.ultimate
    if u is None:
        return f"rule {name}"
    origin = "fitted model" if u.source == "model" else "relay's describing function"
    kp_unit = gain_units(unit)[0]
    return f"rule {name} on Ku = {u.ku:.4g} {kp_unit}, Tu = {u.tu_s:.3g} s ({origin})"


def tune_figures(
    tune: AxisTune, config: ControllerConfig, *, sim: bool = True
) -> dict[str, Figure]:
    """The figures of one tuned axis, by file name: ``relay_AXIS.png`` and ``step_AXIS_RULE.png``.

    The relay figure is titled with the ultimate point the rules used (``tune.ultimate``:
    the fitted model's, or the relay's own when there is no model) and also gives the
    describing-function estimate; every step figure's title gives its gains with units.

    Parameters
    ----------
    tune : AxisTune
    config : ControllerConfig
        The configuration flown (its throttle mode sets z's output unit).
    sim : bool
        The positions are the simulator's truth (True) or the estimate (hardware).
    """
    out: dict[str, Figure] = {}
    k = AXES.index(tune.axis)
    unit = output_unit(tune.axis, config)
    relay, run = tune.relay, tune.ultimate
    if tune.relay_record is not None and relay is not None and run is not None:
        t, e, u, _ = tune.relay_record
        out[f"relay_{tune.axis}.png"] = relay_figure(
            t, e, u, ku=run.ku, tu_s=run.tu_s, hysteresis=relay.hysteresis, axis=tune.axis,
            source=run.source, ku_describing=relay.ku, tu_describing_s=relay.tu_s,
            output_unit=unit, cycles_s=(relay.t_start_s, relay.t_end_s),
        )  # fmt: skip
    for f in [*tune.rules.values(), tune.default]:
        title = (
            f"{tune.axis} step, {f.name}: {_origin_text(tune, f.name, unit)}\n"
            f"{_gains_text(f.gains, unit)}"
        )
        out[f"step_{tune.axis}_{f.name}.png"] = tune_step_figure(
            f.t_s, f.position_m, f.setpoint_m, f.output_t_s, f.output, axis=k, title=title,
            phase=f.phase if len(f.phase) == len(f.t_s) else None, output_unit=unit,
            measured="true position" if sim else "estimate",
        )  # fmt: skip
    return out


def save_gains(path: Path, gains: dict[str, PidGains]) -> Path:
    """Write tuned gains into a config file's ``control:`` section, keeping everything else.

    The file is created if missing; ``control.AXIS.kp/ki/kd`` are set (other fields of the
    section are kept) and the file is written atomically, then read back and validated.

    Parameters
    ----------
    path : Path
        The arena YAML.
    gains : dict of str to PidGains
        Per axis.

    Raises
    ------
    InputError
        The file exists but is not a YAML mapping, or the result does not validate.
    """
    data: dict[str, Any] = {}
    if path.exists():
        loaded = read_yaml(path, "--save file")
        if loaded is not None and not isinstance(loaded, dict):
            raise InputError(f"--save {path}: the top level must be a mapping of sections")
        data = loaded or {}
    control = dict(data.get("control") or {})
    for axis, g in gains.items():
        section = dict(control.get(axis) or {})
        section.update({"kp": float(g.kp), "ki": float(g.ki), "kd": float(g.kd)})
        control[axis] = section
    data["control"] = control
    write_atomic(path, yaml.safe_dump(data, sort_keys=False))
    load_arena(path)
    return path
