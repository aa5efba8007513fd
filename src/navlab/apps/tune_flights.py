"""The flights of ``navlab tune`` (relay experiments, P sweeps, one step per rule) and its rules.

:class:`_Flyer` flies one mission with one controller, in the lockstep simulator (seeded)
or on the arena's real drone in real time; :func:`run_relay` and :func:`run_sweep` are the
experiments behind Ku and Tu; a :class:`RuleFlight` is one step with one set of gains,
measured (hold RMS, overshoot, settle, IAE); :data:`MODEL_RULES` names the designs on the
fitted model. :mod:`navlab.apps.tune` runs them per axis.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from navlab.config import ArenaConfig
from navlab.control import ControllerConfig, PidGains, PositionController, ThrottleMode
from navlab.control.autotune import (
    RelayResult,
    SweepPoint,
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
from navlab.control.response import StepMetrics, rms
from navlab.errors import InputError, NavlabError
from navlab.missions import MissionSpec, Waypoint
from navlab.runtime.flight import fly_lockstep
from navlab.runtime.flight_metrics import hold_mask, step_records
from navlab.runtime.pipeline import DroneController
from navlab.runtime.realtime import fly_realtime

__all__ = [
    "AXES",
    "MODEL_RULES",
    "ROBUST_MS",
    "RelayRun",
    "RuleFlight",
    "TuneError",
    "default_relay",
    "run_relay",
    "run_sweep",
]

FloatArray = NDArray[np.float64]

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


AXES = ("x", "y", "z")
"""The tunable axes, in controller order."""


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
