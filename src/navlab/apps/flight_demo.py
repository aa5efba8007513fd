"""``navlab demo hover|waypoints``: fly the paper's experiments in lockstep and measure them.

The default arena is the paper's set-up: a 640×480 camera at 120 fps about 3 m above
the floor with a wide-angle lens, 55/20 mm markers, Wi-Fi with 40 ± 10 ms latency and
1 % loss, and a drone whose accelerometer is 1° off level (it drifts away without
external control, as the paper's did). Each run writes ``metrics.json``-ready figures,
the figures of error against time, and a CSV log of every frame.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.figure import Figure

from navlab.apps.record import RecordChoice, publishing
from navlab.apps.report import HOLD_SETTLE_S, trace_from_log
from navlab.config import ArenaConfig, CameraConfig, DroneConfig, MarkerConfig
from navlab.control.sample_time import sample_time_s
from navlab.errors import InputError
from navlab.files import write_atomic
from navlab.missions import MissionEvent, MissionSpec
from navlab.runtime.flight import Fault, FlightLog, fly_lockstep
from navlab.runtime.flight_metrics import FlightMetrics, flight_metrics
from navlab.sim.fleet import grid_positions
from navlab.viz.figures import save_figure
from navlab.viz.report import flight_figures as demo_figures

__all__ = [
    "HOLD_SETTLE_S",
    "FlightDemoResult",
    "flight_figures",
    "paper_arena",
    "run_flight_demo",
    "write_flight_log",
]

DemoKind = Literal["hover", "waypoints"]


def paper_arena(drones: int = 1) -> ArenaConfig:
    """The paper's geometry: 640×480 at 120 fps, 3 m up, 95° lens, 55/20 mm markers.

    ``drones`` start 0.6 m apart on the floor around the origin.
    """
    if not 1 <= drones <= 10:
        raise InputError(f"--drones must be within 1..10 for the flight demos, got {drones}")
    starts = grid_positions(drones, spacing_m=0.6)
    return ArenaConfig(
        name="paper",
        marker=MarkerConfig(outer_m=0.055, inner_m=0.020),
        drones=tuple(DroneConfig(start_m=(float(x), float(y), 0.0)) for x, y, _ in starts),
        cameras=(
            CameraConfig(
                width=640,
                height=480,
                fps=120.0,
                height_m=3.0,
                hfov_deg=95.0,
                distortion="plumb_bob",
                coefficients=(-0.25, 0.06, 0.0, 0.0, 0.0),
            ),
        ),
    )


@dataclass(frozen=True, slots=True)
class FlightDemoResult:
    """Outcome of a flight demo (``to_json`` field names are a contract).

    Attributes
    ----------
    kind : str
    seed : int
    log : FlightLog
    metrics : tuple of FlightMetrics
        One per drone.
    latency_ms : dict of str to float
        Median per stage (see :data:`~navlab.runtime.flight.LATENCY_STAGES`), ms.
    sample_time_s : float
        The paper's loop sample time: 1/FPS + PID time + buffer (the rest of the
        measured compute), s.
    figures : tuple of Path
    log_path : Path or None
    ok : bool
        Every drone finished its mission and landed without crashing.
    """

    kind: str
    seed: int
    log: FlightLog
    metrics: tuple[FlightMetrics, ...]
    latency_ms: dict[str, float]
    sample_time_s: float
    figures: tuple[Path, ...]
    log_path: Path | None
    ok: bool

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures of drone 0, with per-drone figures under ``drones``."""
        first = self.metrics[0]
        out: dict[str, Any] = {"kind": self.kind, "seed": self.seed}
        out.update(_metrics_json(first, self.kind))
        out["latency_ms"] = self.latency_ms
        out["sample_time_s"] = round(self.sample_time_s, 5)
        out["seconds"] = round(self.log.seconds, 2)
        out["frames"] = len(self.log.t_s)
        if len(self.metrics) > 1:
            out["drones"] = [_metrics_json(m, self.kind) for m in self.metrics]
        out["events"] = [
            {"drone": i, "t_s": round(e.t_s, 3), "kind": e.kind, "detail": e.detail}
            for i, e in self.log.events
        ]
        out["figures"] = [str(p) for p in self.figures]
        out["log"] = None if self.log_path is None else str(self.log_path)
        out["ok"] = self.ok
        return out


def _r(value: float, digits: int = 4) -> float | None:
    return None if not math.isfinite(value) else round(value, digits)


def _metrics_json(m: FlightMetrics, kind: str) -> dict[str, Any]:
    out: dict[str, Any] = {
        "hold_rms_xy_m": _r(m.hold_rms_xy_m),
        "hold_rms_z_m": _r(m.hold_rms_z_m),
        "loc_err_mean_m": _r(m.loc_err_mean_m),
        "loc_err_p95_m": _r(m.loc_err_p95_m),
        "loc_err_xy_mean_m": _r(m.loc_err_xy_mean_m),
        "loc_err_z_mean_m": _r(m.loc_err_z_mean_m),
        "camera_err_mean_m": _r(m.camera_err_mean_m),
        "hold_s": round(m.hold_s, 2),
    }
    if kind == "waypoints":
        out["steps"] = [s.to_json() for s in m.steps]
    return out


def _mission(kind: DemoKind, seconds: float | None) -> MissionSpec:
    if kind == "hover":
        return MissionSpec.hover((0.0, 0.0, 1.0), seconds=20.0 if seconds is None else seconds)
    return MissionSpec.paper_steps()


def run_flight_demo(
    kind: DemoKind,
    *,
    seed: int = 0,
    out: Path | None = None,
    drones: int = 1,
    arena: ArenaConfig | None = None,
    mission: MissionSpec | None = None,
    seconds: float | None = None,
    faults: tuple[Fault, ...] = (),
    progress: Callable[[float, float], None] | None = None,
    on_event: Callable[[int, MissionEvent], None] | None = None,
    record: RecordChoice | None = None,
) -> FlightDemoResult:
    """Take off, fly the hover or the A/B/C waypoint mission, land; measure everything.

    Parameters
    ----------
    kind : {"hover", "waypoints"}
    seed : int
    out : Path, optional
        Directory for the figures and ``log.csv``.
    drones : int
        Drones flying the same mission side by side (offset by their start positions);
        ignored when ``arena`` is given.
    arena : ArenaConfig, optional
        Default :func:`paper_arena`.
    mission : MissionSpec, optional
        Default: the hover (20 s at 1 m) or :meth:`MissionSpec.paper_steps`.
    seconds : float, optional
        Hover length, s.
    faults : tuple of Fault
    progress : callable, optional
        Called with (simulated time, expected total) after each frame.
    on_event : callable, optional
        Called with (drone index, event) as each mission event happens.
    record : RecordChoice, optional
        Record the flight (``--record``) and/or show it live (``--live``).

    Raises
    ------
    InputError
        Bad ``kind``, ``drones`` or ``seconds``.
    """
    if kind not in ("hover", "waypoints"):
        raise InputError(f"unknown flight demo {kind!r} (hover, waypoints)")
    if seconds is not None and not 1.0 <= seconds <= 600.0:
        raise InputError(f"--seconds must be within 1..600, got {seconds}")
    arena = arena or paper_arena(drones)
    spec = mission or _mission(kind, seconds)
    starts = [d.start_m for d in arena.drones]
    missions = [spec.offset(s[0] - starts[0][0], s[1] - starts[0][1], 0.0) for s in starts]
    expected = spec.expected_duration_s()
    with publishing(record, arena=arena, command=f"navlab demo {kind}", seed=seed) as observer:
        log = fly_lockstep(
            arena,
            missions,
            seed=seed,
            faults=faults,
            max_seconds=min(spec.max_duration_s + 15.0, 600.0),
            progress=None if progress is None else (lambda t: progress(t, expected)),
            on_event=on_event,
            observer=observer,
        )
    metrics = tuple(flight_metrics(log, i, settle_s=HOLD_SETTLE_S) for i in range(log.n))
    latency = log.latency_ms()
    fps = arena.cameras[0].fps
    pid = latency["control"] / 1e3
    buffer = (latency["total"] - latency["control"] - latency["capture"]) / 1e3
    figures: list[Path] = []
    log_path = None
    if out is not None:
        figures = _figures(kind, log, Path(out))
        log_path = write_flight_log(log, Path(out) / "log.csv")
    done = len({i for i, e in log.events if e.kind == "done"}) == log.n
    ok = done and not any(log.crashed) and not any(log.armed_end)
    return FlightDemoResult(
        kind=kind,
        seed=seed,
        log=log,
        metrics=metrics,
        latency_ms=latency,
        sample_time_s=sample_time_s(fps, pid, max(buffer, 0.0)),
        figures=tuple(figures),
        log_path=log_path,
        ok=ok,
    )


def flight_figures(kind: str, log: FlightLog, drone: int = 0) -> dict[str, Figure]:
    """The figures of a flight demo, by file name: ``hold.png`` (hover) or ``steps.png``.

    Drawn by :func:`navlab.viz.report.flight_figures` (as ``navlab report`` draws them
    from a recording). The hold figure shows the true position minus the setpoint over
    the frames the hold metrics use (:func:`~navlab.runtime.flight_metrics.hold_mask`,
    the same settling time), so its RMS values are ``hold_rms_xy_m`` and
    ``hold_rms_z_m``. The steps figure shows the setpoint, the truth and the estimate,
    with the firmware's take-off and land shaded.

    Parameters
    ----------
    kind : {"hover", "waypoints"}
    log : FlightLog
    drone : int
        Which drone to draw.
    """
    return demo_figures(trace_from_log(kind, log, HOLD_SETTLE_S), drone)


def _figures(kind: str, log: FlightLog, out: Path) -> list[Path]:
    return [save_figure(fig, out / name) for name, fig in flight_figures(kind, log).items()]


def write_flight_log(log: FlightLog, path: Path) -> Path:
    """Every frame's truth, estimate, camera position, setpoint, command and phase as CSV.

    One row per frame and drone; positions in metres (world frame), sticks in µs.
    """
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(
        [
            "t_s", "drone", "phase",
            "true_x", "true_y", "true_z",
            "est_x", "est_y", "est_z",
            "sigma_x", "sigma_y", "sigma_z",
            "cam_x", "cam_y", "cam_z",
            "set_x", "set_y", "set_z",
            "roll_us", "pitch_us", "throttle_us", "yaw_us",
        ]
    )  # fmt: skip
    for k in range(len(log.t_s)):
        for i in range(log.n):
            w.writerow(
                [
                    f"{log.t_s[k]:.4f}",
                    i,
                    log.phase[k, i],
                    *(f"{v:.5f}" for v in log.truth_m[k, i]),
                    *(f"{v:.5f}" for v in log.estimate_m[k, i]),
                    *(f"{v:.5f}" for v in log.sigma_m[k, i]),
                    *("" if not np.isfinite(v) else f"{v:.5f}" for v in log.observed_m[k, i]),
                    *("" if not np.isfinite(v) else f"{v:.4f}" for v in log.setpoint_m[k, i]),
                    *(int(v) for v in log.rc[k, i]),
                ]
            )
    return write_atomic(path, buf.getvalue())
