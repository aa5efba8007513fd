"""``navlab demo drift``: a drone left with neutral sticks and no external control.

The paper observed that a Pluto in altitude hold, with centred sticks, drifts
away within seconds: its accelerometer's level error tilts it slightly and nothing
on board measures horizontal position. This demo arms and takes off one simulated
drone through the modelled Wi-Fi link (real MSP bytes, lockstep time), then streams
neutral sticks and records how far it wanders from the take-off point.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from navlab.errors import InputError
from navlab.msp import PlutoCommandStatus, RcCommand
from navlab.runtime.lockstep import SimTimeLink
from navlab.sim.params import SimParams
from navlab.sim.world import World, WorldSpec
from navlab.viz.figures import drift_figure, save_figure

__all__ = ["DriftResult", "drift_demo_figure", "run_drift_demo"]


@dataclass(frozen=True, slots=True)
class DriftResult:
    """Outcome of the drift demo (``to_json`` field names are a contract).

    Attributes
    ----------
    seconds : float
        Length of the uncontrolled hover, s.
    seed : int
    max_drift_m : float
        Largest horizontal distance from the take-off point, m.
    final_drift_m : float
        Horizontal distance at the end, m.
    left_radius_s : float or None
        Time until the drone first left a 0.5 m radius, s (None if it never did).
    t_s : ndarray of shape (T,)
    error_m : ndarray of shape (T, 3)
        Position minus the take-off point, m.
    figure : Path or None
    radius_m : float
        The "left the spot" radius, m.
    """

    seconds: float
    seed: int
    max_drift_m: float
    final_drift_m: float
    left_radius_s: float | None
    t_s: NDArray[np.float64]
    error_m: NDArray[np.float64]
    figure: Path | None
    radius_m: float = 0.5

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {
            "seconds": self.seconds,
            "seed": self.seed,
            "max_drift_m": round(self.max_drift_m, 4),
            "final_drift_m": round(self.final_drift_m, 4),
            "left_radius_s": None if self.left_radius_s is None else round(self.left_radius_s, 3),
            "figure": None if self.figure is None else str(self.figure),
        }


def run_drift_demo(
    *,
    seconds: float = 10.0,
    seed: int = 0,
    params: SimParams | None = None,
    out: Path | None = None,
    radius_m: float = 0.5,
) -> DriftResult:
    """Take off, then hover on neutral sticks for ``seconds`` without external control.

    Raises
    ------
    InputError
        ``seconds`` outside (0, 600].
    """
    if not 0.0 < seconds <= 600.0:
        raise InputError(f"--seconds must be within (0, 600], got {seconds}")
    world = World(WorldSpec(), params or SimParams(), seed=seed)
    link = SimTimeLink(world, 0)
    tick = 0.005

    def run_for(duration: float) -> None:
        end = world.time_s + duration
        while world.time_s < end - world.time_tolerance_s:
            link.pump()
            world.run_until(min(world.time_s + tick, end))

    run_for(0.3)  # the firmware sees the disarmed stream (switch off) first
    link.takeoff()
    run_for(0.2)
    while world.readout(0).command_status == PlutoCommandStatus.RUNNING and world.time_s < 8.0:
        run_for(0.1)
    link.set_rc(RcCommand.armed_neutral())
    start = world.fleet.pos[0].copy()
    t0 = world.time_s
    times: list[float] = []
    errors: list[NDArray[np.float64]] = []
    sample = 0.02
    while world.time_s < t0 + seconds - 1e-9:
        run_for(sample)
        times.append(world.time_s - t0)
        errors.append(world.fleet.pos[0] - start)
    t = np.asarray(times)
    err = np.asarray(errors).reshape(-1, 3)
    horizontal = np.hypot(err[:, 0], err[:, 1])
    outside = np.flatnonzero(horizontal > radius_m)
    result = DriftResult(
        seconds=seconds,
        seed=seed,
        max_drift_m=float(horizontal.max()) if len(horizontal) else 0.0,
        final_drift_m=float(horizontal[-1]) if len(horizontal) else 0.0,
        left_radius_s=float(t[outside[0]]) if len(outside) else None,
        t_s=t,
        error_m=err,
        figure=None,
        radius_m=radius_m,
    )
    if out is None:
        return result
    path = save_figure(drift_demo_figure(result), Path(out) / "drift.png")
    return dataclasses.replace(result, figure=path)


def drift_demo_figure(result: DriftResult) -> Figure:
    """The figure ``drift.png`` of a drift run: drift per axis and horizontally, against time.

    Parameters
    ----------
    result : DriftResult
    """
    return drift_figure(result.t_s, result.error_m, radius_m=result.radius_m)
