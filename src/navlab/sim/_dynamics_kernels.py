"""Numba kernels: the Pluto firmware loop and point-mass dynamics for N drones.

One call of :func:`advance` runs ``n_steps`` physics steps for every drone, with the
firmware's per-loop logic (RC delivery from a timed mailbox, arming, failsafe,
angle mode, altitude hold, take-off/land progress) and the physics (tilt response,
drag, thrust, ground effect, downwash, floor and deck contact, collisions, battery).
All state lives in a few arrays with named columns (below) so the Python side can
expose views; every random number comes in through ``noise`` from a seeded
generator, so a run is bit-for-bit reproducible.

The Python wrapper is :class:`navlab.sim.fleet.Fleet`; readable scalar semantics are
documented there and in :mod:`navlab.sim.firmware`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# -- float state columns (fx) ------------------------------------------------------------
PX, PY, PZ, VX, VY, VZ = 0, 1, 2, 3, 4, 5
ROLL, PITCH, PSI, THRUST, VZ_INT = 6, 7, 8, 9, 10
ACC_ERR_R, ACC_ERR_P, GYRO_DRIFT, MAG_ERR, ALT_BIAS, ALT_NOISE = 11, 12, 13, 14, 15, 16
Z_EST, VZ_EST, RC_DEADLINE, CMD_T0, CMD_TARGET, Z_HOLD = 17, 18, 19, 20, 21, 22
DRAWN_MAH, PSI_HOLD, PSI_REF, SURFACE_Z = 23, 24, 25, 26
TURB_X, TURB_Y, TURB_Z = 27, 28, 29
N_FX = 30

# -- int state columns (ix) --------------------------------------------------------------
ARMED, SWITCH_SEEN_OFF, THR_STICK_ARMED, COMMAND, COMMAND_STATUS = 0, 1, 2, 3, 4
SIGNAL_LOSS, CRASHED, ON_GROUND, IN_DEADBAND, RC_FRAMES, TRIM_P, TRIM_R = 5, 6, 7, 8, 9, 10, 11
N_IX = 12

# -- parameter vector (p) ----------------------------------------------------------------
(
    P_RC_RATE,
    P_RC_EXPO,
    P_MAX_TILT,
    P_YAW_RATE_PER_US,
    P_YAW_DEADBAND,
    P_ALT_DEADBAND,
    P_CLIMB_PER_US,
    P_CLIMB_MIN,
    P_CLIMB_MAX,
    P_ALT_HOLD_GAIN,
    P_ALT_HOLD_MAX,
    P_TAKEOFF_H,
    P_LAND_SPEED,
    P_LAND_MIN,
    P_LAND_MAX,
    P_RX_TIMEOUT,
    P_MINCHECK,
    P_ARM_MIN,
    P_ARM_MAX,
    P_BARO_MIN,
    P_BARO_MAX,
    P_MAG_MAX,
    P_HEADFREE_MAX,
    P_TAU_ATT,
    P_DRAG_LIN,
    P_DRAG_QUAD,
    P_DRAG_VERT,
    P_TAU_Z,
    P_TAU_VZ_INT,
    P_TW,
    P_TAU_MOTOR,
    P_YAW_HOLD_GAIN,
    P_PROP_R,
    P_GE_COEFF,
    P_GE_CLIP,
    P_DW_ACCEL,
    P_DW_DZ,
    P_DW_WIDTH,
    P_DW_SPREAD,
    P_RADIUS,
    P_CRASH_TILT,
    P_ACC_WALK,
    P_GYRO_WALK,
    P_MAG_WALK,
    P_ALT_NOISE_SIGMA,
    P_ALT_NOISE_TAU,
    P_ALT_BIAS_WALK,
    P_VZ_NOISE,
    P_CAPACITY,
    P_V_FULL,
    P_V_EMPTY,
    P_V_NOM,
    P_R_INT,
    P_I_FLIGHT,
    P_I_IDLE,
    P_TURB_XY,
    P_TURB_Z,
    P_TURB_TAU,
    P_RX_HOLD,
    P_RX_FAIL_PERIOD,
    P_RXFAIL_THR,
) = range(61)
N_P = 61

N_NOISE = 10  # acc walk r, p, gyro walk, mag walk, alt noise, alt bias walk, vz noise, turb x, y, z

CMD_NONE, CMD_TAKE_OFF, CMD_LAND = 0, 1, 2
ST_FINISHED, ST_RUNNING = 0, 1
RC_ROLL, RC_PITCH, RC_THROTTLE, RC_YAW, RC_AUX1, RC_AUX2, RC_AUX3, RC_AUX4 = range(8)
GRAVITY = 9.80665


@njit(cache=True)
def _expo(d: float, rate: float, expo: float) -> float:
    # Cleanflight generatePitchRollCurve + linear interpolation (integer arithmetic)
    i = min(int(d) // 100, 4)
    lo = (2500 + int(expo) * (i * i - 25)) * i * int(rate) // 2500
    j = i + 1
    hi = (2500 + int(expo) * (j * j - 25)) * j * int(rate) // 2500
    return float(lo + (int(d) - i * 100) * (hi - lo) // 100)


@njit(cache=True)
def stick_tilt(rc: int, p: np.ndarray) -> float:
    """Angle-mode tilt setpoint (rad) for one roll/pitch stick value (µs)."""
    off = rc - 1500
    d = min(abs(off), 500)
    command = _expo(d, p[P_RC_RATE], p[P_RC_EXPO])
    decideg = min(2.0 * command, p[P_MAX_TILT] * 1800.0 / math.pi)
    s = 1.0 if off > 0 else (-1.0 if off < 0 else 0.0)
    return float(s * decideg / 10.0 * math.pi / 180.0)


@njit(cache=True)
def _disarm(ix: np.ndarray, i: int) -> None:
    ix[i, ARMED] = 0
    if ix[i, COMMAND] == CMD_LAND:
        ix[i, COMMAND_STATUS] = ST_FINISHED
    ix[i, COMMAND] = CMD_NONE


@njit(cache=True)
def _surface_under(
    x: float, y: float, t: float, surfaces: np.ndarray
) -> tuple[float, float, float]:
    # surfaces rows: x0, y0, vx, vy, yaw, half_x, half_y, z  (positions at the batch start)
    best_z = 0.0
    svx = 0.0
    svy = 0.0
    for k in range(surfaces.shape[0]):
        cx = surfaces[k, 0] + surfaces[k, 2] * t
        cy = surfaces[k, 1] + surfaces[k, 3] * t
        c = math.cos(surfaces[k, 4])
        s = math.sin(surfaces[k, 4])
        dx = x - cx
        dy = y - cy
        lx = c * dx + s * dy
        ly = -s * dx + c * dy
        if abs(lx) <= surfaces[k, 5] and abs(ly) <= surfaces[k, 6] and surfaces[k, 7] > best_z:
            best_z = surfaces[k, 7]
            svx = surfaces[k, 2]
            svy = surfaces[k, 3]
    return best_z, svx, svy


@njit(cache=True)
def _firmware(
    i: int, t: float, fx: np.ndarray, ix: np.ndarray, rc: np.ndarray, p: np.ndarray
) -> tuple[float, float, float, float, int, float]:
    """One firmware pass for drone i: returns roll, pitch, yaw-rate, climb, alt_mode, throttle."""
    late = t - fx[i, RC_DEADLINE]  # > 0: the RX signal is lost (no SET_RAW_RC)
    alive = late <= 0.0
    if late > p[P_RX_HOLD]:  # channels held this long, then the RX-fail values (AUX held)
        rc[i, RC_ROLL] = 1500
        rc[i, RC_PITCH] = 1500
        rc[i, RC_YAW] = 1500
        rc[i, RC_THROTTLE] = int(p[P_RXFAIL_THR])
    aux4 = rc[i, RC_AUX4]
    box = aux4 >= p[P_ARM_MIN] and aux4 <= p[P_ARM_MAX]
    thr = rc[i, RC_THROTTLE]
    low = thr < p[P_MINCHECK]

    failed = late > p[P_RX_HOLD] + p[P_RX_FAIL_PERIOD]
    if failed and ix[i, ARMED] == 1 and ix[i, SIGNAL_LOSS] == 0:
        ix[i, SIGNAL_LOSS] = 1
        if ix[i, COMMAND] != CMD_LAND:
            ix[i, COMMAND] = CMD_LAND
            ix[i, COMMAND_STATUS] = ST_RUNNING
            fx[i, CMD_T0] = t
    if alive:
        ix[i, SIGNAL_LOSS] = 0
        if not box:
            ix[i, SWITCH_SEEN_OFF] = 1
            if ix[i, ARMED] == 1:
                _disarm(ix, i)
        level = ix[i, ON_GROUND] == 1 and abs(fx[i, ROLL]) < 0.436 and abs(fx[i, PITCH]) < 0.436
        if (
            box
            and ix[i, ARMED] == 0
            and low
            and ix[i, SWITCH_SEEN_OFF] == 1
            and level
            and ix[i, CRASHED] == 0
        ):
            ix[i, ARMED] = 1
            ix[i, THR_STICK_ARMED] = 0
            ix[i, SWITCH_SEEN_OFF] = 0
            fx[i, PSI_HOLD] = fx[i, PSI]
            fx[i, PSI_REF] = fx[i, PSI]

    armed = ix[i, ARMED] == 1
    z_est = fx[i, Z_EST]
    if not armed:
        fx[i, Z_HOLD] = z_est
        ix[i, IN_DEADBAND] = 0
        return 0.0, 0.0, 0.0, 0.0, 0, 0.0

    roll = stick_tilt(rc[i, RC_ROLL], p)
    pitch = stick_tilt(rc[i, RC_PITCH], p)
    aux1 = rc[i, RC_AUX1]
    if aux1 > p[P_MAG_MAX] and aux1 <= p[P_HEADFREE_MAX]:  # headfree: rotate by heading change
        delta = fx[i, PSI_REF] - fx[i, PSI]
        fwd = pitch
        left = -roll
        fwd_b = math.cos(delta) * fwd - math.sin(delta) * left
        left_b = math.sin(delta) * fwd + math.cos(delta) * left
        pitch = fwd_b
        roll = -left_b
    yaw_off = rc[i, RC_YAW] - 1500
    if abs(yaw_off) <= p[P_YAW_DEADBAND]:
        yaw_off = 0
    yaw_rate = yaw_off * p[P_YAW_RATE_PER_US]

    if thr > 1500:
        ix[i, THR_STICK_ARMED] = 1
    offset = thr - 1500
    in_band = abs(offset) <= p[P_ALT_DEADBAND]
    if in_band and ix[i, IN_DEADBAND] == 0:
        fx[i, Z_HOLD] = z_est
    ix[i, IN_DEADBAND] = 1 if in_band else 0
    if in_band:
        climb = p[P_ALT_HOLD_GAIN] * (fx[i, Z_HOLD] - z_est)
        climb = min(max(climb, -p[P_ALT_HOLD_MAX]), p[P_ALT_HOLD_MAX])
    else:
        climb = min(max(offset * p[P_CLIMB_PER_US], p[P_CLIMB_MIN]), p[P_CLIMB_MAX])
    aux3 = rc[i, RC_AUX3]
    alt_mode = 1 if (aux3 >= p[P_BARO_MIN] and aux3 <= p[P_BARO_MAX]) else 0
    if ix[i, THR_STICK_ARMED] == 0:
        climb = p[P_CLIMB_MIN]

    command = ix[i, COMMAND]
    if command == CMD_TAKE_OFF and ix[i, COMMAND_STATUS] == ST_RUNNING:
        err = fx[i, CMD_TARGET] - z_est
        climb = min(max(2.0 * p[P_ALT_HOLD_GAIN] * err, 0.2), p[P_CLIMB_MAX])
        alt_mode = 1
        if err < 0.05:
            ix[i, COMMAND_STATUS] = ST_FINISHED
            fx[i, Z_HOLD] = fx[i, CMD_TARGET]
            ix[i, IN_DEADBAND] = 1  # centred throttle now holds the take-off height
    elif command == CMD_LAND:
        climb = -p[P_LAND_SPEED]
        alt_mode = 1
        elapsed = t - fx[i, CMD_T0]
        stopped = elapsed > p[P_LAND_MIN] and fx[i, VZ_EST] > -0.08
        if stopped or elapsed > p[P_LAND_MAX]:
            _disarm(ix, i)
            return 0.0, 0.0, 0.0, 0.0, 0, 0.0

    throttle = 0.0
    if alt_mode == 0:
        throttle = min(max((thr - p[P_MINCHECK]) / (2000.0 - p[P_MINCHECK]), 0.0), 1.0)
    return roll, pitch, yaw_rate, climb, alt_mode, throttle


@njit(cache=True)
def mailbox(
    i: int,
    t: float,
    fx: np.ndarray,
    ix: np.ndarray,
    rc: np.ndarray,
    mb_t: np.ndarray,
    mb_rc: np.ndarray,
    mb_head: np.ndarray,
    mb_count: np.ndarray,
    p: np.ndarray,
) -> None:
    """Apply drone ``i``'s mailbox frames due by time ``t``; each refreshes the RX deadline."""
    q = mb_t.shape[1]
    while mb_count[i] > 0 and mb_t[i, mb_head[i]] <= t:
        h = mb_head[i]
        for c in range(8):
            rc[i, c] = mb_rc[i, h, c]
        fx[i, RC_DEADLINE] = mb_t[i, h] + p[P_RX_TIMEOUT]
        ix[i, RC_FRAMES] += 1
        mb_head[i] = (h + 1) % q
        mb_count[i] -= 1


@njit(cache=True)
def advance(
    n_steps: int,
    dt: float,
    t0: float,
    fx: np.ndarray,
    ix: np.ndarray,
    rc: np.ndarray,
    mb_t: np.ndarray,
    mb_rc: np.ndarray,
    mb_head: np.ndarray,
    mb_count: np.ndarray,
    p: np.ndarray,
    noise: np.ndarray,
    surfaces: np.ndarray,
) -> None:
    """Advance all drones by ``n_steps`` steps of ``dt`` seconds from time ``t0`` (in place).

    ``noise`` has shape (n_steps, N, N_NOISE), standard normal; ``surfaces`` has shape
    (S, 8) with positions at ``t0``.
    """
    n = fx.shape[0]
    sqdt = math.sqrt(dt)
    ax = np.zeros(n)
    ay = np.zeros(n)
    dw = np.zeros(n)
    for k in range(n_steps):
        t = t0 + k * dt
        tk = k * dt
        # downwash on each drone from every drone above it (clamped, capped)
        for i in range(n):
            dw[i] = 0.0
        if p[P_DW_ACCEL] > 0.0:
            for i in range(n):
                if ix[i, ON_GROUND] == 1:
                    continue
                acc = 0.0
                for j in range(n):
                    if j == i or ix[j, ARMED] == 0:
                        continue
                    dz = fx[j, PZ] - fx[i, PZ]
                    if dz <= 0.0 or dz > 2.0:
                        continue
                    dx = fx[j, PX] - fx[i, PX]
                    dy = fx[j, PY] - fx[i, PY]
                    w = p[P_DW_WIDTH] + p[P_DW_SPREAD] * dz
                    peak = p[P_DW_ACCEL] * min(1.0, (p[P_DW_DZ] / dz) ** 2)
                    acc += peak * math.exp(-0.5 * (dx * dx + dy * dy) / (w * w))
                dw[i] = -GRAVITY * min(acc, p[P_DW_ACCEL])

        for i in range(n):
            mailbox(i, t, fx, ix, rc, mb_t, mb_rc, mb_head, mb_count, p)
            # sensors (random walks and band-limited noise)
            fx[i, ACC_ERR_R] += p[P_ACC_WALK] * sqdt * noise[k, i, 0]
            fx[i, ACC_ERR_P] += p[P_ACC_WALK] * sqdt * noise[k, i, 1]
            fx[i, GYRO_DRIFT] += p[P_GYRO_WALK] * sqdt * noise[k, i, 2]
            fx[i, MAG_ERR] += p[P_MAG_WALK] * sqdt * noise[k, i, 3]
            tau_n = p[P_ALT_NOISE_TAU]
            a_n = dt / tau_n
            fx[i, ALT_NOISE] += (
                -a_n * fx[i, ALT_NOISE]
                + p[P_ALT_NOISE_SIGMA] * math.sqrt(2.0 * a_n) * noise[k, i, 4]
            )
            fx[i, ALT_BIAS] += p[P_ALT_BIAS_WALK] * sqdt * noise[k, i, 5]
            fx[i, Z_EST] = fx[i, PZ] + fx[i, ALT_BIAS] + fx[i, ALT_NOISE]
            fx[i, VZ_EST] = fx[i, VZ] + p[P_VZ_NOISE] * noise[k, i, 6]
            # air turbulence: band-limited disturbance acceleration (world frame)
            a_t = min(dt / max(p[P_TURB_TAU], 1e-9), 1.0)
            g_t = math.sqrt(2.0 * a_t)
            fx[i, TURB_X] += -a_t * fx[i, TURB_X] + p[P_TURB_XY] * g_t * noise[k, i, 7]
            fx[i, TURB_Y] += -a_t * fx[i, TURB_Y] + p[P_TURB_XY] * g_t * noise[k, i, 8]
            fx[i, TURB_Z] += -a_t * fx[i, TURB_Z] + p[P_TURB_Z] * g_t * noise[k, i, 9]

            roll_c, pitch_c, yaw_rate, climb, alt_mode, throttle = _firmware(i, t, fx, ix, rc, p)
            armed = ix[i, ARMED] == 1

            # attitude: first order toward the setpoint; the true tilt includes the level error
            alpha = min(dt / p[P_TAU_ATT], 1.0)
            fx[i, ROLL] += alpha * (roll_c - fx[i, ROLL])
            fx[i, PITCH] += alpha * (pitch_c - fx[i, PITCH])
            roll_true = fx[i, ROLL] + (fx[i, ACC_ERR_R] if armed else 0.0)
            pitch_true = fx[i, PITCH] + (fx[i, ACC_ERR_P] if armed else 0.0)

            # heading: MAG hold keeps the latched heading (plus the magnetic error indoors);
            # otherwise the yaw rate integrates with the gyro's drifting bias
            if armed:
                if rc[i, RC_AUX1] <= p[P_MAG_MAX]:
                    if yaw_rate != 0.0:
                        fx[i, PSI] -= yaw_rate * dt
                        fx[i, PSI_HOLD] = fx[i, PSI]
                    else:
                        err = fx[i, PSI_HOLD] + fx[i, MAG_ERR] - fx[i, PSI]
                        err = math.atan2(math.sin(err), math.cos(err))
                        fx[i, PSI] += p[P_YAW_HOLD_GAIN] * err * dt
                else:
                    fx[i, PSI] += (-yaw_rate + fx[i, GYRO_DRIFT]) * dt

            # battery
            soc = min(max(1.0 - fx[i, DRAWN_MAH] / p[P_CAPACITY], 0.0), 1.0)
            v_oc = p[P_V_EMPTY] + (p[P_V_FULL] - p[P_V_EMPTY]) * soc
            current = p[P_I_FLIGHT] if armed else p[P_I_IDLE]
            volts = v_oc - current * p[P_R_INT]
            fx[i, DRAWN_MAH] += current * dt / 3.6
            tw = p[P_TW] * (volts / p[P_V_NOM]) ** 2

            # surface below and ground effect
            surf_z, svx, svy = _surface_under(fx[i, PX], fx[i, PY], tk, surfaces)
            fx[i, SURFACE_Z] = surf_z
            h = max(fx[i, PZ] - surf_z, p[P_GE_CLIP])
            ge = p[P_GE_COEFF] * (p[P_PROP_R] / (4.0 * h)) ** 2
            tilt_cos = math.cos(roll_true) * math.cos(pitch_true)

            # vertical
            if armed and alt_mode == 1:
                e_v = climb - fx[i, VZ]
                fx[i, VZ_INT] += e_v * dt
                a_z = (
                    e_v / p[P_TAU_Z] + fx[i, VZ_INT] / (p[P_TAU_Z] * p[P_TAU_VZ_INT]) + GRAVITY * ge
                )
                a_max = GRAVITY * (tw * tilt_cos * (1.0 + ge) - 1.0)
                a_z = min(a_z, a_max)
                fx[i, THRUST] = 1.0 / max(tw, 1e-6)
            elif armed:
                fx[i, THRUST] += min(dt / p[P_TAU_MOTOR], 1.0) * (throttle - fx[i, THRUST])
                a_z = (
                    GRAVITY * (tw * fx[i, THRUST] * tilt_cos * (1.0 + ge) - 1.0)
                    - p[P_DRAG_VERT] * fx[i, VZ]
                )
            else:
                fx[i, THRUST] = 0.0
                fx[i, VZ_INT] = 0.0
                a_z = -GRAVITY - p[P_DRAG_VERT] * fx[i, VZ]
            a_z += dw[i]
            if armed and ix[i, ON_GROUND] == 0:
                a_z += fx[i, TURB_Z]

            # horizontal: tilt in the body frame rotated by heading, minus drag
            forward = GRAVITY * math.tan(pitch_true) if armed else 0.0
            left = -GRAVITY * math.tan(roll_true) if armed else 0.0
            c = math.cos(fx[i, PSI])
            s = math.sin(fx[i, PSI])
            vx = fx[i, VX]
            vy = fx[i, VY]
            speed = math.sqrt(vx * vx + vy * vy)
            ax[i] = c * forward - s * left - p[P_DRAG_LIN] * vx - p[P_DRAG_QUAD] * speed * vx
            ay[i] = s * forward + c * left - p[P_DRAG_LIN] * vy - p[P_DRAG_QUAD] * speed * vy
            if armed and ix[i, ON_GROUND] == 0:
                ax[i] += fx[i, TURB_X]
                ay[i] += fx[i, TURB_Y]

            resting = ix[i, ON_GROUND] == 1 and a_z <= 0.0
            if resting:
                fx[i, VX] = svx
                fx[i, VY] = svy
                fx[i, VZ] = 0.0
                fx[i, VZ_INT] = 0.0
            else:
                fx[i, VX] += ax[i] * dt
                fx[i, VY] += ay[i] * dt
                fx[i, VZ] += a_z * dt
            fx[i, PX] += fx[i, VX] * dt
            fx[i, PY] += fx[i, VY] * dt
            fx[i, PZ] += fx[i, VZ] * dt
            if fx[i, PZ] <= surf_z:
                fx[i, PZ] = surf_z
                fx[i, VZ] = max(fx[i, VZ], 0.0)
                fx[i, VX] = svx
                fx[i, VY] = svy
                ix[i, ON_GROUND] = 1
                if armed and ix[i, COMMAND] == CMD_LAND:
                    _disarm(ix, i)  # touchdown ends a landing
            else:
                ix[i, ON_GROUND] = 0
            if abs(roll_true) > p[P_CRASH_TILT] or abs(pitch_true) > p[P_CRASH_TILT]:
                ix[i, CRASHED] = 1
                _disarm(ix, i)

        # collisions between drones (sphere-sphere), not while both rest on the ground
        r2 = (2.0 * p[P_RADIUS]) ** 2
        for i in range(n):
            for j in range(i + 1, n):
                if ix[i, ON_GROUND] == 1 and ix[j, ON_GROUND] == 1:
                    continue
                dx = fx[i, PX] - fx[j, PX]
                dy = fx[i, PY] - fx[j, PY]
                dz = fx[i, PZ] - fx[j, PZ]
                if dx * dx + dy * dy + dz * dz < r2:
                    for m in (i, j):
                        ix[m, CRASHED] = 1
                        _disarm(ix, m)
