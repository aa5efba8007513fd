"""Point-mass dynamics of N Pluto-class drones under their firmware's setpoints.

State arrays have shape ``(N, k)``; :func:`step` advances all drones at once
(no per-drone loop), in the spirit of python-control's ``updfcn(t, x, u, params)``.
World frame: x, y horizontal, z up, metres. Yaw ``psi`` is the heading of the
body x axis, counter-clockwise from world x, rad.

Effects, one function each: first-order tilt response, acceleration from tilt
with linear and quadratic drag, yaw from the yaw-rate setpoint, the vertical axis
(first-order climb-rate tracking in alt-hold, thrust with motor lag otherwise),
and the floor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from navlab.sim.firmware import FirmwareOutput

__all__ = ["GRAVITY", "DroneParams", "VehicleState", "step"]

GRAVITY = 9.80665
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DroneParams:
    """Physical parameters of a Pluto X class drone.

    Attributes
    ----------
    mass_kg : float
        0.048 kg (Pluto X specification).
    tau_att_s : float
        Closed-loop tilt time constant, s (0.10; range 0.05–0.20, derived).
    drag_linear : float
        Linear drag, 1/s (0.5; with ``drag_quadratic`` 20° tilt gives ≈ 3 m/s).
    drag_quadratic : float
        Quadratic drag, 1/m (0.25).
    tau_z_s : float
        Vertical-speed loop time constant in alt-hold, s (0.15, derived).
    thrust_to_weight : float
        Full-throttle thrust over weight (2.0, unverified).
    tau_motor_s : float
        Motor lag, s (0.03; PyFlyt/RotorPy Crazyflie range 0.01–0.07).
    drag_vertical : float
        Vertical linear drag, 1/s.
    radius_m : float
        Collision radius, m (9 × 9 cm frame).
    """

    mass_kg: float = 0.048
    tau_att_s: float = 0.10
    drag_linear: float = 0.5
    drag_quadratic: float = 0.25
    tau_z_s: float = 0.15
    thrust_to_weight: float = 2.0
    tau_motor_s: float = 0.03
    drag_vertical: float = 0.3
    radius_m: float = 0.06


@dataclass(slots=True)
class VehicleState:
    """Mutable physical state of N drones (arrays updated in place by :func:`step`).

    Attributes
    ----------
    pos : ndarray of shape (N, 3)
        Position in the world frame, m.
    vel : ndarray of shape (N, 3)
        Velocity in the world frame, m/s.
    tilt : ndarray of shape (N, 2)
        Actual (roll, pitch), rad; roll > 0 right side down, pitch > 0 nose down.
    psi : ndarray of shape (N,)
        Heading, rad, counter-clockwise from world x.
    thrust : ndarray of shape (N,)
        Manual-mode thrust as a fraction of full thrust (after motor lag).
    on_ground : ndarray of shape (N,), bool
        Resting on the floor.
    """

    pos: FloatArray
    vel: FloatArray
    tilt: FloatArray
    psi: FloatArray
    thrust: FloatArray
    on_ground: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))

    @classmethod
    def at_rest(cls, positions: FloatArray, headings: FloatArray | None = None) -> VehicleState:
        """Drones standing still at ``positions`` (shape (N, 3)) with ``headings`` (rad)."""
        pos = np.array(positions, dtype=np.float64).reshape(-1, 3)
        n = len(pos)
        psi = np.zeros(n) if headings is None else np.array(headings, dtype=np.float64).reshape(n)
        return cls(
            pos=pos,
            vel=np.zeros((n, 3)),
            tilt=np.zeros((n, 2)),
            psi=psi,
            thrust=np.zeros(n),
            on_ground=pos[:, 2] <= 1e-9,
        )


def _tilt_response(state: VehicleState, out: FirmwareOutput, p: DroneParams, dt: float) -> None:
    target = np.stack((out.roll_rad, out.pitch_rad), axis=1)
    alpha = min(dt / p.tau_att_s, 1.0)
    state.tilt += alpha * (target - state.tilt)


def _horizontal_accel(state: VehicleState, p: DroneParams) -> FloatArray:
    roll, pitch = state.tilt[:, 0], state.tilt[:, 1]
    forward = GRAVITY * np.tan(pitch)
    left = -GRAVITY * np.tan(roll)
    c, s = np.cos(state.psi), np.sin(state.psi)
    ax = c * forward - s * left
    ay = s * forward + c * left
    v = state.vel[:, :2]
    speed = np.hypot(v[:, 0], v[:, 1])
    drag = p.drag_linear * v + p.drag_quadratic * speed[:, None] * v
    return np.stack((ax, ay), axis=1) - drag


def _vertical_accel(
    state: VehicleState, out: FirmwareOutput, p: DroneParams, dt: float
) -> FloatArray:
    state.thrust += min(dt / p.tau_motor_s, 1.0) * (out.throttle - state.thrust)
    tracking = (out.climb_m_s - state.vel[:, 2]) / p.tau_z_s
    tilt_cos = np.cos(state.tilt[:, 0]) * np.cos(state.tilt[:, 1])
    manual = (
        GRAVITY * (p.thrust_to_weight * state.thrust * tilt_cos - 1.0)
        - p.drag_vertical * state.vel[:, 2]
    )
    falling = -GRAVITY - p.drag_vertical * state.vel[:, 2]
    return np.where(out.armed, np.where(out.alt_mode, tracking, manual), falling)


def step(state: VehicleState, out: FirmwareOutput, params: DroneParams, dt: float) -> None:
    """Advance all drones by ``dt`` seconds under the firmware setpoints ``out`` (in place).

    Parameters
    ----------
    state : VehicleState
        Arrays of shape (N, ...), updated in place.
    out : FirmwareOutput
        Setpoints from :meth:`navlab.sim.firmware.FirmwareState.update`.
    params : DroneParams
        Physical parameters.
    dt : float
        Time step, s (2 ms is the simulator's default).
    """
    _tilt_response(state, out, params, dt)
    state.psi -= out.yaw_rate_rad_s * dt
    a_h = _horizontal_accel(state, params)
    a_z = _vertical_accel(state, out, params, dt)
    airborne = ~(state.on_ground & (a_z <= 0.0))
    a_h = np.where(airborne[:, None], a_h, 0.0)
    state.vel[:, :2] = np.where(airborne[:, None], state.vel[:, :2] + a_h * dt, 0.0)
    state.vel[:, 2] += a_z * dt
    state.pos += state.vel * dt
    below = state.pos[:, 2] <= 0.0
    state.pos[below, 2] = 0.0
    state.vel[below & (state.vel[:, 2] < 0.0), 2] = 0.0
    state.vel[below, :2] = 0.0
    state.on_ground = below
