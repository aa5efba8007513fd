"""N simulated Pluto drones: the firmware loop and point-mass physics, stepped together.

:class:`Fleet` owns the state arrays of every drone (positions, velocities, attitude,
sensor errors, firmware state, battery) and advances them with the numba kernel of
:mod:`navlab.sim._dynamics_kernels` (no per-drone Python loop). RC frames reach a
drone through a timed mailbox, so a link model can deliver them late; everything
random is drawn from the :class:`numpy.random.Generator` passed in, so the same seed
gives the same trajectory bit for bit.

The per-drone MSP-facing methods (``receive_rc``, ``receive_command``, ``readout``, ...)
make a fleet a :class:`~navlab.sim.backend.DroneBackend` for virtual Plutos.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.msp.ids import PlutoCommand, PlutoCommandStatus
from navlab.sim import _dynamics_kernels as K  # noqa: N812 (K: the kernel's column names)
from navlab.sim.backend import DroneReadout
from navlab.sim.params import SimParams

__all__ = ["MAILBOX_SIZE", "Fleet", "grid_positions"]

MAILBOX_SIZE = 64
"""RC frames that can be in flight to one drone."""


def _param_vector(params: SimParams) -> NDArray[np.float64]:
    fw, d, s, b = params.firmware, params.drone, params.sensors, params.battery
    p = np.zeros(K.N_P)
    values = {
        K.P_RC_RATE: fw.rc_rate, K.P_RC_EXPO: fw.rc_expo, K.P_MAX_TILT: fw.max_tilt_rad,
        K.P_YAW_RATE_PER_US: fw.yaw_rate_per_us, K.P_YAW_DEADBAND: fw.yaw_deadband_us,
        K.P_ALT_DEADBAND: fw.alt_deadband_us, K.P_CLIMB_PER_US: fw.climb_per_us,
        K.P_CLIMB_MIN: fw.climb_min_m_s, K.P_CLIMB_MAX: fw.climb_max_m_s,
        K.P_ALT_HOLD_GAIN: fw.alt_hold_gain, K.P_ALT_HOLD_MAX: fw.alt_hold_max_m_s,
        K.P_TAKEOFF_H: fw.takeoff_height_m, K.P_LAND_SPEED: fw.land_speed_m_s,
        K.P_LAND_MIN: fw.land_min_s, K.P_LAND_MAX: fw.land_max_s, K.P_RX_TIMEOUT: fw.rx_timeout_s,
        K.P_RX_HOLD: fw.rx_hold_s, K.P_RX_FAIL_PERIOD: fw.rx_fail_period_s,
        K.P_RXFAIL_THR: fw.rxfail_throttle_us,
        K.P_MINCHECK: fw.mincheck_us, K.P_ARM_MIN: fw.arm_min_us, K.P_ARM_MAX: fw.arm_max_us,
        K.P_BARO_MIN: fw.baro_min_us, K.P_BARO_MAX: fw.baro_max_us, K.P_MAG_MAX: fw.mag_max_us,
        K.P_HEADFREE_MAX: fw.headfree_max_us,
        K.P_TAU_ATT: d.tau_att_s, K.P_DRAG_LIN: d.drag_linear, K.P_DRAG_QUAD: d.drag_quadratic,
        K.P_DRAG_VERT: d.drag_vertical, K.P_TAU_Z: d.tau_z_s, K.P_TAU_VZ_INT: d.tau_vz_int_s,
        K.P_TW: d.thrust_to_weight, K.P_TAU_MOTOR: d.tau_motor_s,
        K.P_YAW_HOLD_GAIN: d.yaw_hold_gain,
        K.P_PROP_R: d.prop_radius_m, K.P_GE_COEFF: d.ground_effect_coeff,
        K.P_GE_CLIP: d.ground_effect_h_clip_m, K.P_DW_ACCEL: d.downwash_accel,
        K.P_DW_DZ: d.downwash_dz_m, K.P_DW_WIDTH: d.downwash_width_m,
        K.P_DW_SPREAD: d.downwash_spread,
        K.P_RADIUS: d.radius_m, K.P_CRASH_TILT: d.crash_tilt_rad,
        K.P_ACC_WALK: s.acc_level_walk_rad_sqrt_s, K.P_GYRO_WALK: s.gyro_drift_walk_rad_s_sqrt_s,
        K.P_MAG_WALK: s.mag_error_walk_rad_sqrt_s, K.P_ALT_NOISE_SIGMA: s.alt_noise_sigma_m,
        K.P_ALT_NOISE_TAU: s.alt_noise_tau_s, K.P_ALT_BIAS_WALK: s.alt_bias_walk_m_sqrt_s,
        K.P_VZ_NOISE: s.vz_noise_sigma_m_s,
        K.P_CAPACITY: b.capacity_mah, K.P_V_FULL: b.v_full, K.P_V_EMPTY: b.v_empty,
        K.P_V_NOM: b.v_nominal, K.P_R_INT: b.r_internal_ohm, K.P_I_FLIGHT: b.flight_current_a,
        K.P_I_IDLE: b.idle_current_a,
        K.P_TURB_XY: d.turbulence_sigma_m_s2, K.P_TURB_Z: d.turbulence_z_sigma_m_s2,
        K.P_TURB_TAU: d.turbulence_tau_s,
    }  # fmt: skip
    for index, value in values.items():
        p[index] = float(value)
    return p


class Fleet:
    """N drones with their firmware, advanced in fixed physics steps.

    Parameters
    ----------
    positions : array_like of shape (N, 3)
        Start positions in the world frame, m (z = 0: standing on the floor).
    params : SimParams, optional
    headings : array_like of shape (N,), optional
        Start headings, rad, counter-clockwise from world +x.
    rng : numpy.random.Generator, optional
        Source of every random number (per-flight sensor errors, noise). Default:
        ``numpy.random.default_rng(0)``.
    """

    def __init__(
        self,
        positions: ArrayLike,
        params: SimParams | None = None,
        *,
        headings: ArrayLike | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        pos = np.array(positions, dtype=np.float64).reshape(-1, 3)
        n = len(pos)
        self.params = params or SimParams()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._p = _param_vector(self.params)
        self.fx = np.zeros((n, K.N_FX))
        self.ix = np.zeros((n, K.N_IX), dtype=np.int64)
        self.rc = np.tile(
            np.array([1500, 1500, 1000, 1500, 1800, 1000, 1000, 1000], np.int64), (n, 1)
        )
        self.fx[:, K.PX : K.PZ + 1] = pos
        if headings is not None:
            self.fx[:, K.PSI] = np.asarray(headings, dtype=np.float64).reshape(n)
        self.fx[:, K.RC_DEADLINE] = -np.inf
        sens = self.params.sensors
        self.fx[:, K.ACC_ERR_R : K.ACC_ERR_P + 1] = (
            self.rng.normal(0.0, 1.0, (n, 2)) * sens.acc_level_sigma_rad
        )
        self.fx[:, K.ALT_BIAS] = self.rng.normal(0.0, 1.0, n) * sens.alt_bias_sigma_m
        self.fx[:, K.Z_EST] = pos[:, 2] + self.fx[:, K.ALT_BIAS]
        self.ix[:, K.ON_GROUND] = pos[:, 2] <= 1e-9
        self.mb_t = np.zeros((n, MAILBOX_SIZE))
        self.mb_rc = np.zeros((n, MAILBOX_SIZE, 8), dtype=np.int64)
        self.mb_head = np.zeros(n, dtype=np.int64)
        self.mb_count = np.zeros(n, dtype=np.int64)
        self.surfaces = np.zeros((0, 8))
        self._t = 0.0
        self._steps = 0
        self._compile()

    def _compile(self) -> None:
        """Run the kernel for zero steps: numba compiles (or loads its cache) now, not mid-flight.

        The first run after installation compiles for several seconds; a server must not
        hold its lock that long while clients wait for replies.
        """
        K.advance(
            0, self.params.dt_s, self._t, self.fx, self.ix, self.rc, self.mb_t, self.mb_rc,
            self.mb_head, self.mb_count, self._p, np.zeros((0, self.n, K.N_NOISE)), self.surfaces,
        )  # fmt: skip

    # -- views ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of drones."""
        return int(self.fx.shape[0])

    @property
    def time_s(self) -> float:
        """Simulation time, s."""
        return self._t

    @property
    def pos(self) -> NDArray[np.float64]:
        """True positions, world frame, m, shape (N, 3) (a view)."""
        return self.fx[:, K.PX : K.PZ + 1]

    @property
    def vel(self) -> NDArray[np.float64]:
        """True velocities, m/s, shape (N, 3) (a view)."""
        return self.fx[:, K.VX : K.VZ + 1]

    @property
    def tilt(self) -> NDArray[np.float64]:
        """The firmware's attitude estimate (roll, pitch), rad, shape (N, 2) (a view)."""
        return self.fx[:, K.ROLL : K.PITCH + 1]

    @property
    def true_tilt(self) -> NDArray[np.float64]:
        """True attitude (roll, pitch) including the accelerometer level error, rad, (N, 2)."""
        armed = self.armed[:, None]
        return self.tilt + np.where(armed, self.fx[:, K.ACC_ERR_R : K.ACC_ERR_P + 1], 0.0)

    @property
    def psi(self) -> NDArray[np.float64]:
        """True headings, rad, counter-clockwise from world +x, shape (N,) (a view)."""
        return self.fx[:, K.PSI]

    @property
    def armed(self) -> NDArray[np.bool_]:
        """Armed drones, shape (N,)."""
        out: NDArray[np.bool_] = self.ix[:, K.ARMED] == 1
        return out

    @property
    def crashed(self) -> NDArray[np.bool_]:
        """Drones marked crashed (collision or excessive tilt), shape (N,)."""
        out: NDArray[np.bool_] = self.ix[:, K.CRASHED] == 1
        return out

    @property
    def on_ground(self) -> NDArray[np.bool_]:
        """Drones resting on the floor or a deck, shape (N,)."""
        out: NDArray[np.bool_] = self.ix[:, K.ON_GROUND] == 1
        return out

    @property
    def altitude_estimate(self) -> NDArray[np.float64]:
        """The firmwares' own altitude estimates (baro with bias and noise), m, shape (N,)."""
        return self.fx[:, K.Z_EST]

    @property
    def rc_frames(self) -> NDArray[np.int64]:
        """SET_RAW_RC frames each firmware has received, shape (N,)."""
        return self.ix[:, K.RC_FRAMES]

    def world_R_body(self) -> NDArray[np.float64]:
        """True body orientation (yaw, then pitch nose-down, roll right-down), shape (N, 3, 3).

        Body axes: x forward, y left, z up.
        """
        tilt = self.true_tilt
        roll, pitch, psi = tilt[:, 0], tilt[:, 1], self.psi
        cr, sr, cp, sp, cy, sy = (
            np.cos(roll),
            np.sin(roll),
            np.cos(pitch),
            np.sin(pitch),
            np.cos(psi),
            np.sin(psi),
        )
        n = self.n
        rz = np.zeros((n, 3, 3))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = cy, -sy, sy, cy, 1.0
        # pitch > 0 is nose down: rotation about body y (left) by +pitch
        ry = np.zeros((n, 3, 3))
        ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = cp, sp, 1.0, -sp, cp
        # roll > 0 is right side down: rotation about body x (forward) by +roll
        rx = np.zeros((n, 3, 3))
        rx[:, 0, 0], rx[:, 1, 1], rx[:, 1, 2], rx[:, 2, 1], rx[:, 2, 2] = 1.0, cr, -sr, sr, cr
        out: NDArray[np.float64] = rz @ ry @ rx
        return out

    # -- stepping ---------------------------------------------------------------------
    def advance(self, n_steps: int) -> None:
        """Advance every drone by ``n_steps`` physics steps."""
        if n_steps <= 0:
            return
        dt = self.params.dt_s
        noise = self.rng.standard_normal((n_steps, self.n, K.N_NOISE))
        K.advance(
            n_steps, dt, self._t, self.fx, self.ix, self.rc, self.mb_t, self.mb_rc,
            self.mb_head, self.mb_count, self._p, noise, self.surfaces,
        )  # fmt: skip
        self._steps += n_steps
        self._t = self._steps * dt
        if len(self.surfaces):
            self.surfaces[:, 0:2] += self.surfaces[:, 2:4] * n_steps * dt

    def step(self) -> None:
        """Advance by one physics step."""
        self.advance(1)

    def run_until(self, t_s: float) -> int:
        """Step until the clock reaches ``t_s`` (s); returns the number of steps taken."""
        n_steps = max(0, math.ceil((t_s - self._t) / self.params.dt_s - 1e-9))
        self.advance(n_steps)
        return n_steps

    def set_surfaces(self, surfaces: ArrayLike) -> None:
        """Raised surfaces drones can stand on (robot decks).

        Parameters
        ----------
        surfaces : array_like of shape (S, 8)
            Rows ``x, y, vx, vy, yaw, half_x, half_y, z`` (m, m/s, rad) at the current time.
        """
        arr = np.array(surfaces, dtype=np.float64).reshape(-1, 8)
        self.surfaces = arr

    # -- RC delivery ------------------------------------------------------------------
    def deliver_rc(self, index: int, channels: tuple[int, ...] | list[int], at_s: float) -> bool:
        """Queue a SET_RAW_RC frame that reaches drone ``index`` at time ``at_s`` (s).

        Frames must be queued in delivery order. Returns False (frame lost) if the
        mailbox is full. Missing channels read 0, as in the firmware.
        """
        if self.mb_count[index] >= MAILBOX_SIZE:
            return False
        slot = (self.mb_head[index] + self.mb_count[index]) % MAILBOX_SIZE
        row = np.zeros(8, np.int64)
        values = list(channels)[:8]
        row[: len(values)] = values
        self.mb_rc[index, slot] = row
        self.mb_t[index, slot] = max(at_s, self._t)
        self.mb_count[index] += 1
        return True

    # -- DroneBackend -----------------------------------------------------------------
    def receive_rc(self, index: int, channels: tuple[int, ...]) -> None:
        """A SET_RAW_RC frame reaching drone ``index`` now (applied at the next step)."""
        self.deliver_rc(index, channels, self._t)

    def receive_command(self, index: int, code: int) -> bool:
        """MSP_SET_COMMAND for drone ``index`` now; False if the firmware ignores it."""
        fx, ix, p = self.fx, self.ix, self.params.firmware
        self._apply_pending_rc(index)
        if (
            ix[index, K.COMMAND] == PlutoCommand.LAND
            and ix[index, K.COMMAND_STATUS] == PlutoCommandStatus.RUNNING
        ):
            return False
        if code == PlutoCommand.TAKE_OFF:
            aux4 = self.rc[index, 7]
            if not p.arm_min_us <= aux4 <= p.arm_max_us or ix[index, K.CRASHED]:
                return False
            if not ix[index, K.ARMED]:
                ix[index, K.ARMED] = 1
                ix[index, K.SWITCH_SEEN_OFF] = 0
                fx[index, K.PSI_HOLD] = fx[index, K.PSI]
                fx[index, K.PSI_REF] = fx[index, K.PSI]
            ix[index, K.THR_STICK_ARMED] = 1
            fx[index, K.CMD_TARGET] = fx[index, K.Z_EST] + p.takeoff_height_m
        elif code == PlutoCommand.LAND:
            if not ix[index, K.ARMED]:
                return False
        elif code != PlutoCommand.NONE:
            return False  # flips are not emulated
        ix[index, K.COMMAND] = code
        ix[index, K.COMMAND_STATUS] = (
            PlutoCommandStatus.RUNNING if code else PlutoCommandStatus.FINISHED
        )
        fx[index, K.CMD_T0] = self._t
        return True

    def _apply_pending_rc(self, index: int) -> None:
        """Apply mailbox frames already due (a command must see the latest sticks)."""
        K.mailbox(
            index, self._t, self.fx, self.ix, self.rc, self.mb_t, self.mb_rc, self.mb_head,
            self.mb_count, self._p,
        )  # fmt: skip

    def calibrate_acc(self, index: int) -> bool:
        """Accelerometer calibration: accepted only while disarmed (levels out the error)."""
        if self.ix[index, K.ARMED]:
            return False
        self.ix[index, K.TRIM_P : K.TRIM_R + 1] = 0
        return True

    def set_acc_trim(self, index: int, pitch_dd: int, roll_dd: int) -> None:
        """Store accelerometer trims for drone ``index``, decidegrees.

        Trims shift the firmware's level reference, so they cancel the level error:
        the change of trim since the last call is subtracted from the error.
        """
        old_p, old_r = self.ix[index, K.TRIM_P], self.ix[index, K.TRIM_R]
        self.ix[index, K.TRIM_P], self.ix[index, K.TRIM_R] = pitch_dd, roll_dd
        self.fx[index, K.ACC_ERR_P] -= math.radians((pitch_dd - old_p) / 10.0)
        self.fx[index, K.ACC_ERR_R] -= math.radians((roll_dd - old_r) / 10.0)

    def battery_voltage(self) -> NDArray[np.float64]:
        """Terminal voltage under the present load, V, shape (N,)."""
        b = self.params.battery
        soc = np.clip(1.0 - self.fx[:, K.DRAWN_MAH] / b.capacity_mah, 0.0, 1.0)
        v_oc = b.v_empty + (b.v_full - b.v_empty) * soc
        current = np.where(self.armed, b.flight_current_a, b.idle_current_a)
        volts: NDArray[np.float64] = v_oc - current * b.r_internal_ohm
        return volts

    def readout(self, index: int) -> DroneReadout:
        """What drone ``index`` reports over MSP now (SI units)."""
        fx, ix, fw = self.fx[index], self.ix[index], self.params.firmware
        rc = self.rc[index]
        volts = float(self.battery_voltage()[index])
        return DroneReadout(
            armed=bool(ix[K.ARMED]),
            alt_hold=bool(fw.baro_min_us <= rc[6] <= fw.baro_max_us),
            mag_hold=bool(rc[4] <= fw.mag_max_us),
            headfree=bool(fw.mag_max_us < rc[4] <= fw.headfree_max_us),
            developer=bool(fw.dev_min_us <= rc[5] <= fw.dev_max_us),
            roll_rad=float(fx[K.ROLL]),
            pitch_rad=float(fx[K.PITCH]),
            heading_rad=float(np.mod(-fx[K.PSI], 2.0 * np.pi)),  # clockwise from north = world +x
            altitude_m=float(fx[K.Z_EST]),
            vario_m_s=float(fx[K.VZ_EST]),
            battery_v=volts,
            drawn_mah=float(fx[K.DRAWN_MAH]),
            rc=tuple(int(v) for v in rc),
            command=int(ix[K.COMMAND]),
            command_status=int(ix[K.COMMAND_STATUS]),
            signal_loss=bool(ix[K.SIGNAL_LOSS]),
            crashed=bool(ix[K.CRASHED]),
            low_battery=volts < self.params.battery.low_v,
            ok_to_arm=bool(ix[K.ON_GROUND] and not ix[K.CRASHED]),
            acc_trim=(int(ix[K.TRIM_P]), int(ix[K.TRIM_R])),
            cycle_time_us=3500,
        )


def grid_positions(n: int, spacing_m: float = 0.5) -> np.ndarray:
    """Start positions for ``n`` drones on the floor: a square grid, centred, shape (n, 3)."""
    cols = max(1, int(np.ceil(np.sqrt(n))))
    idx = np.arange(n)
    xy = np.stack((idx % cols, idx // cols), axis=1).astype(float) * spacing_m
    xy -= xy.mean(axis=0) if n else 0.0
    return np.column_stack((xy, np.zeros(n)))
