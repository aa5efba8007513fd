"""Firmware emulation against the numbers in the Magis source (reference §5).

The rules are checked on the readable numpy reference (tests/sim/reference_firmware.py),
and the numba kernel is checked against that reference on random RC sequences.
"""

from __future__ import annotations

import numpy as np
import pytest

from navlab.msp.ids import PlutoCommand
from navlab.sim import Fleet, SimParams
from navlab.sim import _dynamics_kernels as K  # noqa: N812
from navlab.sim.firmware import FirmwareParams, pitch_roll_lookup, stick_to_tilt_rad
from navlab.sim.fleet import _param_vector
from tests.sim.reference_firmware import FirmwareState

P = FirmwareParams()
DISARMED = (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1000)
ARMING = (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1500)


def _update(fw: FirmwareState, t: float, z: float = 0.0, vz: float = 0.0, level: bool = True):  # type: ignore[no-untyped-def]
    n = fw.n
    return fw.update(t, np.full(n, z), np.full(n, vz), np.full(n, level))


def test_expo_table_matches_cleanflight() -> None:
    """RcRate 90 / rcExpo 65 give the table 0, 33, 81, 157, 275, 450."""
    assert pitch_roll_lookup(90, 65).tolist() == [0, 33, 81, 157, 275, 450]


@pytest.mark.parametrize(
    ("rc", "deg"),
    [
        (1500, 0.0),
        (1550, 3.2),
        (1600, 6.6),
        (1650, 11.4),
        (1700, 16.2),
        (1725, 20.0),
        (1800, 20.0),
        (1400, -6.6),
    ],
)
def test_stick_to_tilt(rc: int, deg: float) -> None:
    """Stick offsets map to the derived tilt table and saturate at 20°."""
    assert np.rad2deg(stick_to_tilt_rad(np.array([rc]), P))[0] == pytest.approx(deg, abs=0.05)


def test_arming_needs_switch_off_first_and_low_throttle() -> None:
    """A drone powered with the ARM switch on does not arm until it has seen it off."""
    fw = FirmwareState(1, P)
    fw.receive_rc(0, ARMING, 0.0)
    assert not _update(fw, 0.01).armed[0]
    fw.receive_rc(0, DISARMED, 0.02)
    _update(fw, 0.03)
    fw.receive_rc(0, (*ARMING[:2], 1500, *ARMING[3:]), 0.04)  # throttle high: no switch arming
    assert not _update(fw, 0.05).armed[0]
    fw.receive_rc(0, ARMING, 0.06)
    assert _update(fw, 0.07).armed[0]
    fw.receive_rc(0, DISARMED, 0.08)
    assert not _update(fw, 0.09).armed[0]


def test_alt_hold_climb_rate_formula_and_clamps() -> None:
    """Outside the ±40 µs deadband the climb rate is (rc − 1500)/4 cm/s within −1.0…+1.2 m/s."""
    fw = FirmwareState(1, P)
    fw.receive_rc(0, DISARMED, 0.0)
    _update(fw, 0.0)
    fw.receive_rc(0, ARMING, 0.01)
    _update(fw, 0.01)
    for thr, expected in [(1700, 0.5), (1600, 0.25), (1300, -0.5), (2000, 1.2), (1000, -1.0)]:
        fw.receive_rc(0, (1500, 1500, thr, 1500, 1800, 1000, 1500, 1500), 0.02)
        out = _update(fw, 0.02, z=1.0)
        assert out.alt_mode[0]
        assert out.climb_m_s[0] == pytest.approx(expected)


def test_deadband_holds_latched_altitude() -> None:
    """Inside the deadband the firmware pulls back to the altitude latched on entry (0.78 s⁻¹)."""
    fw = FirmwareState(1, P)
    fw.receive_rc(0, DISARMED, 0.0)
    _update(fw, 0.0)
    fw.receive_rc(0, ARMING, 0.01)
    _update(fw, 0.01)
    fw.receive_rc(0, (1500, 1500, 1700, 1500, 1800, 1000, 1500, 1500), 0.02)
    _update(fw, 0.02, z=0.5)
    fw.receive_rc(0, (1500, 1500, 1530, 1500, 1800, 1000, 1500, 1500), 0.03)
    _update(fw, 0.03, z=1.0)  # enters the band at 1.0 m
    out = _update(fw, 0.04, z=0.9)
    assert out.climb_m_s[0] == pytest.approx(0.78125 * 0.1)


def test_link_loss_failsafe_lands_then_disarms() -> None:
    """0.5 s without SET_RAW_RC while armed starts a landing that disarms once stopped."""
    fw = FirmwareState(1, P)
    fw.receive_rc(0, DISARMED, 0.0)
    _update(fw, 0.0)
    fw.receive_rc(0, ARMING, 0.01)
    assert _update(fw, 0.01).armed[0]
    out = _update(fw, 0.4, z=1.0, vz=0.0)
    assert fw.command[0] == PlutoCommand.NONE
    out = _update(fw, 0.6, z=1.0, vz=0.0)
    assert fw.signal_loss[0]
    assert fw.command[0] == PlutoCommand.LAND
    assert out.climb_m_s[0] == pytest.approx(-P.land_speed_m_s)
    assert _update(fw, 1.5, z=0.6, vz=-0.4).armed[0]  # still descending
    assert not _update(fw, 3.0, z=0.0, vz=0.0).armed[0]


def test_takeoff_command_arms_and_targets_height() -> None:
    """SET_COMMAND take-off with the ARM box on arms and climbs 1.2 m above the start."""
    fw = FirmwareState(1, P)
    fw.receive_rc(0, (1500, 1500, 1500, 1500, 1800, 1000, 1500, 1500), 0.0)
    assert fw.receive_command(0, PlutoCommand.TAKE_OFF, 0.0, 0.1)
    out = _update(fw, 0.01, z=0.1)
    assert out.armed[0]
    assert out.climb_m_s[0] > 0.0
    assert fw.command_target_m[0] == pytest.approx(1.3)


def test_takeoff_refused_without_arm_box_and_land_ignored_while_landing() -> None:
    """Take-off needs the ARM box; a second command during landing is ignored."""
    fw = FirmwareState(1, P)
    fw.receive_rc(0, DISARMED, 0.0)
    assert not fw.receive_command(0, PlutoCommand.TAKE_OFF, 0.0, 0.0)
    fw.receive_rc(0, (1500, 1500, 1500, 1500, 1800, 1000, 1500, 1500), 0.0)
    assert fw.receive_command(0, PlutoCommand.TAKE_OFF, 0.0, 0.0)
    assert fw.receive_command(0, PlutoCommand.LAND, 0.1, 1.0)
    assert not fw.receive_command(0, PlutoCommand.TAKE_OFF, 0.2, 1.0)


def test_vectorised_drones_are_independent() -> None:
    """Each of N drones follows only its own channels."""
    fw = FirmwareState(3, P)
    for i in range(3):
        fw.receive_rc(i, DISARMED, 0.0)
    _update(fw, 0.0)
    fw.receive_rc(1, ARMING, 0.01)
    out = _update(fw, 0.02)
    assert out.armed.tolist() == [False, True, False]


def test_kernel_matches_reference_firmware() -> None:
    """The numba firmware pass equals the numpy reference on random RC sequences."""
    rng = np.random.default_rng(7)
    n = 6
    ref = FirmwareState(n, P)
    fleet = Fleet(np.zeros((n, 3)), SimParams().noise_free())
    p = _param_vector(fleet.params)
    choices = {
        0: [1300, 1450, 1500, 1560, 1700, 1900],
        1: [1250, 1500, 1540, 1620, 2000],
        2: [1000, 1050, 1300, 1480, 1500, 1530, 1600, 1900],
        3: [1400, 1500, 1503, 1650],
        4: [1200, 1500, 1800],
        5: [1000, 1500],
        6: [1000, 1500],
        7: [1000, 1000, 1500, 1500, 1500],
    }
    for step in range(400):
        t = step * 0.01
        z = rng.uniform(0.0, 2.0, n)
        vz = rng.uniform(-0.5, 0.5, n)
        level = rng.random(n) < 0.8
        for i in range(n):
            if rng.random() < 0.9:
                channels = tuple(int(rng.choice(choices[c])) for c in range(8))
                ref.receive_rc(i, channels, t)
                fleet.rc[i] = channels
                fleet.fx[i, K.RC_DEADLINE] = t + P.rx_timeout_s
        out = ref.update(t, z, vz, level)
        fleet.fx[:, K.Z_EST] = z
        fleet.fx[:, K.VZ_EST] = vz
        fleet.ix[:, K.ON_GROUND] = level
        for i in range(n):
            roll, pitch, _, climb, alt_mode, throttle = K._firmware(
                i, t, fleet.fx, fleet.ix, fleet.rc, p
            )
            assert bool(fleet.ix[i, K.ARMED]) == bool(out.armed[i]), (step, i)
            assert roll == pytest.approx(out.roll_rad[i])
            assert pitch == pytest.approx(out.pitch_rad[i])
            if out.armed[i]:
                assert bool(alt_mode) == bool(out.alt_mode[i]), (step, i)
                if out.alt_mode[i]:
                    assert climb == pytest.approx(out.climb_m_s[i]), (step, i)
                else:
                    assert throttle == pytest.approx(out.throttle[i])
