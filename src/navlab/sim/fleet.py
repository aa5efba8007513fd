"""N simulated Pluto drones: firmware emulation plus point-mass dynamics, stepped together.

:class:`Fleet` owns the arrays of every drone and a simulation clock. It is
single-threaded and deterministic; a server (:mod:`navlab.sim.server`) or a lockstep
runner drives it, and virtual Plutos talk to it through the
:class:`~navlab.sim.backend.DroneBackend` methods.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from navlab.msp.ids import PlutoCommand
from navlab.sim.backend import DroneReadout
from navlab.sim.dynamics import DroneParams, VehicleState, step
from navlab.sim.firmware import FirmwareOutput, FirmwareParams, FirmwareState

__all__ = ["BatteryParams", "Fleet", "FleetParams"]


@dataclass(frozen=True, slots=True)
class BatteryParams:
    """1S LiPo battery of a Pluto X.

    Attributes
    ----------
    capacity_mah : float
        600 mAh (specification).
    v_full, v_empty : float
        Open-circuit voltage full (4.2 V) and empty (3.0 V).
    r_internal_ohm : float
        Internal resistance, Ω (0.08, unverified).
    flight_current_a : float
        Average current while armed, A (600 mAh / 7 min ≈ 5 A, derived).
    idle_current_a : float
        Current while disarmed, A.
    low_v : float
        Warning threshold under load, V.
    """

    capacity_mah: float = 600.0
    v_full: float = 4.2
    v_empty: float = 3.0
    r_internal_ohm: float = 0.08
    flight_current_a: float = 5.0
    idle_current_a: float = 0.1
    low_v: float = 3.3


@dataclass(frozen=True, slots=True)
class FleetParams:
    """Everything that defines a simulated fleet.

    Attributes
    ----------
    firmware : FirmwareParams
    drone : DroneParams
    battery : BatteryParams
    dt_s : float
        Physics step, s (2 ms).
    """

    firmware: FirmwareParams = field(default_factory=FirmwareParams)
    drone: DroneParams = field(default_factory=DroneParams)
    battery: BatteryParams = field(default_factory=BatteryParams)
    dt_s: float = 0.002


class Fleet:
    """N drones with their firmware, advanced in fixed physics steps.

    Parameters
    ----------
    positions : array_like of shape (N, 3)
        Start positions in the world frame, m (z = 0: on the floor).
    params : FleetParams, optional
    headings : array_like of shape (N,), optional
        Start headings, rad, counter-clockwise from world x.
    """

    def __init__(
        self,
        positions: NDArray[np.float64] | list[list[float]],
        params: FleetParams | None = None,
        headings: NDArray[np.float64] | None = None,
    ) -> None:
        self.params = params or FleetParams()
        self.state = VehicleState.at_rest(np.asarray(positions, dtype=np.float64), headings)
        self.firmware = FirmwareState(len(self.state.pos), self.params.firmware)
        self.drawn_mah = np.zeros(self.n)
        self._t = 0.0
        self._last: FirmwareOutput | None = None

    @property
    def n(self) -> int:
        """Number of drones."""
        return len(self.state.pos)

    @property
    def time_s(self) -> float:
        """Simulation time, s."""
        return self._t

    # -- stepping -------------------------------------------------------------------
    def altitude_estimate(self) -> NDArray[np.float64]:
        """The firmwares' altitude estimates, m, shape (N,)."""
        return self.state.pos[:, 2].copy()

    def step(self) -> None:
        """Advance every drone by one physics step."""
        dt = self.params.dt_s
        z_est = self.altitude_estimate()
        vz_est = self.state.vel[:, 2].copy()
        level = self.state.on_ground & (np.abs(self.state.tilt).max(axis=1) < np.deg2rad(25.0))
        out = self.firmware.update(self._t, z_est, vz_est, level)
        step(self.state, out, self.params.drone, dt)
        touchdown = self.state.on_ground & out.armed & (self.firmware.command == PlutoCommand.LAND)
        if touchdown.any():
            self.firmware.disarm(touchdown)
        current = np.where(
            out.armed, self.params.battery.flight_current_a, self.params.battery.idle_current_a
        )
        self.drawn_mah += current * dt / 3.6
        self._last = out
        self._t += dt

    def run_until(self, t_s: float) -> int:
        """Step until the clock reaches ``t_s`` (s); returns the number of steps taken."""
        steps = 0
        while self._t + 0.5 * self.params.dt_s < t_s:
            self.step()
            steps += 1
        return steps

    # -- DroneBackend -----------------------------------------------------------------
    def receive_rc(self, index: int, channels: tuple[int, ...]) -> None:
        """Deliver a SET_RAW_RC frame to drone ``index`` now."""
        self.firmware.receive_rc(index, channels, self._t)

    def receive_command(self, index: int, code: int) -> bool:
        """Deliver MSP_SET_COMMAND to drone ``index``; False if ignored."""
        return self.firmware.receive_command(index, code, self._t, float(self.state.pos[index, 2]))

    def calibrate_acc(self, index: int) -> bool:
        """Accelerometer calibration: accepted (and trims reset) only while disarmed."""
        if self.firmware.armed[index]:
            return False
        self.firmware.acc_trim_dd[index] = 0
        return True

    def set_acc_trim(self, index: int, pitch_dd: int, roll_dd: int) -> None:
        """Store accelerometer trims for drone ``index``, decidegrees."""
        self.firmware.acc_trim_dd[index] = (pitch_dd, roll_dd)

    def battery_voltage(self) -> NDArray[np.float64]:
        """Terminal voltage under the present load, V, shape (N,)."""
        b = self.params.battery
        soc = np.clip(1.0 - self.drawn_mah / b.capacity_mah, 0.0, 1.0)
        v_oc = b.v_empty + (b.v_full - b.v_empty) * soc
        current = np.where(self.firmware.armed, b.flight_current_a, b.idle_current_a)
        return v_oc - current * b.r_internal_ohm

    def readout(self, index: int) -> DroneReadout:
        """What drone ``index`` reports over MSP now."""
        fw = self.firmware
        st = self.state
        volts = float(self.battery_voltage()[index])
        heading = float(np.mod(-st.psi[index], 2.0 * np.pi))  # north = world +x
        return DroneReadout(
            armed=bool(fw.armed[index]),
            alt_hold=bool(fw.alt_hold_box()[index]),
            mag_hold=bool(fw.mag_mode()[index]),
            headfree=bool(fw.headfree_mode()[index]),
            developer=bool(fw.developer_mode()[index]),
            roll_rad=float(st.tilt[index, 0]),
            pitch_rad=float(st.tilt[index, 1]),
            heading_rad=heading,
            altitude_m=float(self.altitude_estimate()[index]),
            vario_m_s=float(st.vel[index, 2]),
            battery_v=volts,
            drawn_mah=float(self.drawn_mah[index]),
            rc=tuple(int(v) for v in fw.rc[index]),
            command=int(fw.command[index]),
            command_status=int(fw.command_status[index]),
            signal_loss=bool(fw.signal_loss[index]),
            crashed=bool(fw.crashed[index]),
            low_battery=volts < self.params.battery.low_v,
            ok_to_arm=bool(st.on_ground[index] and not fw.crashed[index]),
            acc_trim=(int(fw.acc_trim_dd[index, 0]), int(fw.acc_trim_dd[index, 1])),
            cycle_time_us=3500,
        )
