"""``navlab demo formation``: many drones in lockstep, identities judged against the truth.

The paper's set-up by default (the rotation formation: three drones 120° apart on a
circle, the paper's camera). Each run flies the planned formation with the real
pipeline (Kalman-predicted, Mahalanobis-gated tracks), then replays the paper's own
identification, "nearest previous position", on the very frames that were recorded,
and counts each method's identity swaps against the simulator's truth.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from navlab.apps.flight_demo import paper_arena, write_flight_log
from navlab.apps.record import RecordChoice, publishing
from navlab.config import ArenaConfig, DroneConfig, MarkerConfig
from navlab.errors import InputError
from navlab.missions import (
    PATTERNS,
    FormationError,
    FormationPlan,
    FormationSpec,
    MissionEvent,
)
from navlab.missions.formation import DEFAULT_DRONES, formation_json, grid_layout
from navlab.runtime.flight import FlightLog, fly_lockstep
from navlab.runtime.swarm_metrics import (
    collisions,
    formation_rms,
    id_swaps,
    min_separation,
    replay_nearest,
)
from navlab.viz.figures import formation_error_figure, formation_top_figure, save_figure

__all__ = [
    "FORMATION_SETTLE_S",
    "MAX_DRONES",
    "FormationDemoResult",
    "formation_arena",
    "formation_spec",
    "run_formation_demo",
]

MAX_DRONES = 50
"""Most drones a formation demo flies (the paper's camera sees about 4 × 3 m at 1 m)."""

FORMATION_SETTLE_S = 1.0
"""Seconds after the first slots are reached left out of ``formation_rms_m``, s."""


def formation_arena(drones: int) -> ArenaConfig:
    """The paper's camera with ``drones`` standing on a grid, centred on the origin.

    Up to three drones (the paper's formations): the paper's set-up, 55/20 mm markers,
    120 fps, 0.6 m apart. More drones spread towards the image's edges, where a 55 mm
    marker at 1 m is about 6 px across: at the detector's limit (its smallest semi-axis
    is 3 px), so a slight tilt loses it. They carry 90/35 mm markers. Over ten drones
    they also stand 0.45 m apart and the camera runs at 60 fps (half the frames to
    simulate: a 50-drone run takes minutes).
    """
    if not 1 <= drones <= MAX_DRONES:
        raise InputError(f"--drones must be within 1..{MAX_DRONES}, got {drones}")
    base = paper_arena(1)
    big = drones > 10
    swarm = drones > 3
    xy = grid_layout(drones, 0.45 if big else 0.6)
    update: dict[str, Any] = {
        "name": "formation",
        "drones": tuple(
            DroneConfig(name=f"pluto{i}", start_m=(float(x), float(y), 0.0))
            for i, (x, y) in enumerate(xy)
        ),
    }
    if swarm:
        update["marker"] = MarkerConfig(outer_m=0.090, inner_m=0.035)
    if big:
        update["cameras"] = tuple(c.model_copy(update={"fps": 60.0}) for c in base.cameras)
    return base.model_copy(update=update)


def formation_spec(pattern: str, drones: int, seconds: float | None = None) -> FormationSpec:
    """The demo's sizes for ``pattern`` with ``drones``: spacing and radius grow to fit."""
    spacing = 0.6 if drones <= 5 else 0.4 if drones <= 20 else 0.45
    # ring neighbours 2 r sin(π/N) apart: keep them 0.42 m apart at least
    radius = max(0.6, 0.42 / (2.0 * math.sin(math.pi / max(drones, 2))))
    return FormationSpec(
        pattern,  # type: ignore[arg-type]
        spacing_m=spacing,
        radius_m=radius,
        seconds=60.0 if seconds is None else seconds,
        takeoff_gap_s=1.0 if drones <= 10 else 0.2,
        land_gap_s=1.5 if drones <= 10 else 0.3,
    )


@dataclass(frozen=True, slots=True)
class FormationDemoResult:
    """Outcome of a formation demo (``to_json`` field names are a contract)."""

    plan: FormationPlan
    seed: int
    dropout: float
    log: FlightLog
    id_swaps: tuple[int, ...]
    baseline_id_swaps: tuple[int, ...]
    baseline_identify_ms: float
    formation_rms_m: float | None
    hold_rms_xy_m: tuple[float | None, ...]
    min_separation_m: float | None
    collisions: int
    lost_drones: tuple[int, ...]
    completed: tuple[int, ...]
    latency_ms: dict[str, float]
    figures: tuple[Path, ...]
    log_path: Path | None
    ok: bool

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures (the fields of the issue's contract first)."""
        return {
            "pattern": self.plan.spec.pattern,
            "drones": self.plan.n,
            "seed": self.seed,
            "dropout": self.dropout,
            "id_swaps": int(sum(self.id_swaps)),
            "baseline_id_swaps": int(sum(self.baseline_id_swaps)),
            "formation_rms_m": _r(self.formation_rms_m),
            "min_separation_m": _r(self.min_separation_m),
            "collisions": self.collisions,
            "lost_drones": list(self.lost_drones),
            "completed": len(self.completed),
            "latency_ms": self.latency_ms,
            "baseline_identify_ms": round(self.baseline_identify_ms, 4),
            "drones_detail": [
                {
                    "drone": i,
                    "hold_rms_xy_m": _r(rms),
                    "id_swaps": int(sw),
                    "baseline_id_swaps": int(b),
                }
                for i, (rms, sw, b) in enumerate(
                    zip(self.hold_rms_xy_m, self.id_swaps, self.baseline_id_swaps, strict=True)
                )
            ],
            "plan": formation_json(self.plan),
            "seconds": round(self.log.seconds, 2),
            "frames": len(self.log.t_s),
            "events": [
                {"drone": i, "t_s": round(e.t_s, 3), "kind": e.kind, "detail": e.detail}
                for i, e in self.log.events
                if e.kind not in ("goto", "reached", "held")
            ],
            "figures": [str(p) for p in self.figures],
            "log": None if self.log_path is None else str(self.log_path),
            "ok": self.ok,
        }


def _r(value: float | None, digits: int = 4) -> float | None:
    return None if value is None or not math.isfinite(value) else round(value, digits)


def run_formation_demo(
    pattern: str = "rotation",
    *,
    drones: int | None = None,
    seconds: float | None = None,
    seed: int = 0,
    out: Path | None = None,
    arena: ArenaConfig | None = None,
    spec: FormationSpec | None = None,
    progress: Callable[[float, float], None] | None = None,
    on_event: Callable[[int, MissionEvent], None] | None = None,
    dropout: float = 0.0,
    record: RecordChoice | None = None,
) -> FormationDemoResult:
    """Plan and fly a formation in lockstep; measure identities, separation and error.

    Parameters
    ----------
    pattern : str
        One of :data:`~navlab.missions.PATTERNS`.
    drones : int, optional
        Default: the pattern's own (3 for the paper's rotation and square, 1 for its
        circle, 10 for crossing, ...). With ``arena``, it must match the arena's drones.
    seconds : float, optional
        How long the formation flies once formed, s (default 60).
    seed : int
    out : Path, optional
        Directory for the figures and ``log.csv``.
    arena : ArenaConfig, optional
        Default :func:`formation_arena`.
    spec : FormationSpec, optional
        Default :func:`formation_spec`.
    progress, on_event : callable, optional
    dropout : float
        Probability that a marker is hidden in a frame (occlusions, missed detections):
        what tells the identity methods apart.
    record : RecordChoice, optional
        Record the flight (``--record``) and/or show it live (``--live``).

    Raises
    ------
    InputError
        Unknown pattern, a drone count out of range, or a plan that cannot keep the
        separation in the arena (the message says why).
    """
    if pattern not in PATTERNS:
        raise InputError(f"unknown pattern {pattern!r} (one of {', '.join(PATTERNS)})")
    if seconds is not None and not 1.0 <= seconds <= 600.0:
        raise InputError(f"--seconds must be within 1..600, got {seconds}")
    if not 0.0 <= dropout <= 0.5:
        raise InputError(f"--dropout must be within 0..0.5, got {dropout}")
    if arena is None:
        arena = formation_arena(DEFAULT_DRONES[pattern] if drones is None else drones)
    elif drones is not None and drones != len(arena.drones):
        raise InputError(
            f"--drones {drones}: the arena file has {len(arena.drones)} start positions"
        )
    n = len(arena.drones)
    spec = spec or formation_spec(pattern, n, seconds)
    safety = arena.safety_config()
    starts = np.array([d.start_m for d in arena.drones], dtype=np.float64)
    try:
        plan = spec.plan(starts, bounds_min_m=safety.bounds_min_m, bounds_max_m=safety.bounds_max_m)
    except FormationError as err:
        raise InputError(f"formation {pattern} with {n} drones: {err}") from err
    expected = plan.duration_s + 8.0
    with publishing(record, arena=arena, command="navlab demo formation", seed=seed) as observer:
        log = fly_lockstep(
            arena,
            plan.missions(),
            seed=seed,
            max_seconds=plan.duration_s + 45.0,
            progress=None if progress is None else (lambda t: progress(t, expected)),
            on_event=on_event,
            dropout=dropout,
            observer=observer,
        )
    swaps = id_swaps(log.truth_m, log.observed_m)
    base, base_s = replay_nearest(starts, log.observations)
    base_swaps = id_swaps(log.truth_m, base)
    window = _formation_window(log, plan)
    rms = formation_rms(log.truth_m, log.setpoint_m, window)
    slot_err = log.truth_m - log.setpoint_m
    xy = np.hypot(slot_err[..., 0], slot_err[..., 1])
    hold_xy = tuple(
        float(np.sqrt(np.mean(xy[window, i] ** 2))) if window.any() else None for i in range(n)
    )
    lost = tuple(
        sorted({i for i, e in log.events if e.kind == "land" and "marker lost" in e.detail})
    )
    radius = arena.sim_params().drone.radius_m
    bumps = collisions(log.truth_m, radius)
    figures: list[Path] = []
    log_path = None
    if out is not None:
        figures = [
            save_figure(fig, Path(out) / name) for name, fig in formation_figures(log, plan).items()
        ]
        log_path = write_flight_log(log, Path(out) / "log.csv")
    done = len({i for i, e in log.events if e.kind == "done"}) == n
    completed = tuple(
        sorted({i for i, e in log.events if e.kind == "land" and e.detail == "mission complete"})
    )
    ok = (
        done
        and len(completed) == n
        and not any(log.crashed)
        and not any(log.armed_end)
        and bumps == 0
    )
    return FormationDemoResult(
        plan=plan,
        seed=seed,
        dropout=dropout,
        log=log,
        id_swaps=tuple(int(v) for v in swaps),
        baseline_id_swaps=tuple(int(v) for v in base_swaps),
        baseline_identify_ms=1e3 * base_s,
        formation_rms_m=rms,
        hold_rms_xy_m=hold_xy,
        min_separation_m=min_separation(log.truth_m),
        collisions=bumps,
        lost_drones=lost,
        completed=completed,
        latency_ms=log.latency_ms(),
        figures=tuple(figures),
        log_path=log_path,
        ok=ok,
    )


def _formation_window(log: FlightLog, plan: FormationPlan) -> NDArray[np.bool_]:
    """Frames of the formation: every drone flying, after the first settle."""
    flying = np.all(log.phase == "fly", axis=1)
    window: NDArray[np.bool_] = flying & (log.t_s >= plan.formed_s + FORMATION_SETTLE_S)
    return window


def formation_figures(log: FlightLog, plan: FormationPlan) -> dict[str, Figure]:
    """``formation.png`` (top view with the setpoints) and ``errors.png`` (per drone)."""
    window = _formation_window(log, plan)
    title = f"{plan.spec.pattern} formation, {plan.n} drones"
    return {
        "formation.png": formation_top_figure(log.truth_m, log.setpoint_m, title=title),
        "errors.png": formation_error_figure(
            log.t_s, log.truth_m - log.setpoint_m, window, title=title
        ),
    }
