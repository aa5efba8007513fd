"""The simulated fleet: firmware plus dynamics, stepped together."""

from __future__ import annotations

import numpy as np
import pytest

from navlab.msp.ids import PlutoCommand
from navlab.sim import Fleet, SimParams

QUIET = SimParams().noise_free()

DISARMED = (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1000)


def _fly(fleet: Fleet, channels: tuple[int, ...], seconds: float, index: int = 0) -> None:
    end = fleet.time_s + seconds
    while fleet.time_s < end:
        fleet.receive_rc(index, channels)
        fleet.run_until(fleet.time_s + 0.022)


def _airborne(fleet: Fleet) -> None:
    _fly(fleet, DISARMED, 0.1)
    _fly(fleet, (1500, 1500, 1500, 1500, 1800, 1000, 1500, 1500), 0.05)
    assert fleet.receive_command(0, PlutoCommand.TAKE_OFF)
    _fly(fleet, (1500, 1500, 1500, 1500, 1800, 1000, 1500, 1500), 4.0)


def test_takeoff_reaches_about_1_2_m_and_holds() -> None:
    """The take-off command lifts the drone to ≈ 1.2 m where alt-hold keeps it."""
    fleet = Fleet([[0.0, 0.0, 0.0]], QUIET)
    _airborne(fleet)
    assert fleet.readout(0).armed
    assert fleet.pos[0, 2] == pytest.approx(1.2, abs=0.08)


def test_full_forward_stick_reaches_about_3_m_s() -> None:
    """Full pitch (20° tilt) ends near the ≈ 3 m/s terminal speed of the drag model."""
    fleet = Fleet([[0.0, 0.0, 0.0]])
    _airborne(fleet)
    _fly(fleet, (1500, 2000, 1500, 1500, 1800, 1000, 1500, 1500), 8.0)
    vx = fleet.vel[0, 0]
    assert 2.5 <= vx <= 3.5


def test_stopping_the_stream_lands_and_disarms() -> None:
    """With no RC for longer than the failsafe the drone lands by itself and disarms."""
    fleet = Fleet([[0.0, 0.0, 0.0]])
    _airborne(fleet)
    fleet.run_until(fleet.time_s + 8.0)
    r = fleet.readout(0)
    assert not r.armed
    assert fleet.pos[0, 2] == pytest.approx(0.0, abs=1e-9)


def test_readout_reports_si_units() -> None:
    """Readouts carry the heading clockwise from north (world +x) and battery volts."""
    fleet = Fleet([[0.0, 0.0, 0.0]], headings=np.array([np.pi / 2]))
    r = fleet.readout(0)
    assert r.heading_rad == pytest.approx(1.5 * np.pi)
    assert 3.0 < r.battery_v <= 4.2
    assert r.ok_to_arm
