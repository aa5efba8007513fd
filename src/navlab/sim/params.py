"""Every parameter of the simulated drones, in one place, with its source.

:class:`SimParams` groups the firmware settings (:class:`FirmwareParams`), the
airframe (:class:`DroneParams`), the sensors (:class:`SensorParams`), the battery
(:class:`BatteryParams`) and the Wi-Fi link (:class:`LinkModelParams`). All are
frozen dataclasses; arena/sim YAML files set any field by name (see
:func:`sim_params_from_dict`), and nothing else holds a default.

Sources: ``shared/reference/sim_swarm_planning.md`` §5.1–5.3 (firmware constants
from DronaAviation/Magis and MagisV2; parameter table) and §1.3 (gym-pybullet-drones
aerodynamic terms). Values marked *unverified* are plausible, not measured on a Pluto.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any, TypeVar, get_type_hints

from pydantic import TypeAdapter, ValidationError

from navlab.errors import InputError, unknown_field
from navlab.sim.firmware import FirmwareParams

T = TypeVar("T")

__all__ = [
    "BatteryParams",
    "DroneParams",
    "LinkModelParams",
    "SensorParams",
    "SimParams",
    "dataclass_from_dict",
    "sim_params_from_dict",
]


@dataclass(frozen=True, slots=True)
class DroneParams:
    """Airframe and aerodynamics of a Pluto X class drone.

    Attributes
    ----------
    mass_kg : float
        0.048 kg (Pluto X specification; the marker adds a little, unverified).
    radius_m : float
        Collision radius, m (frame 9 × 9 cm → 0.06 m with propellers).
    tau_att_s : float
        Closed-loop tilt time constant, s (0.10; range 0.05–0.20, derived from the
        Magis level gain and Crazyflie attitude loop).
    drag_linear : float
        Horizontal linear drag, 1/s (0.5; with ``drag_quadratic`` 20° gives ≈ 3 m/s,
        the specified top speed; prototype measured 2.91 m/s).
    drag_quadratic : float
        Horizontal quadratic drag, 1/m (0.25).
    drag_vertical : float
        Vertical linear drag, 1/s (0.3, unverified).
    tau_z_s : float
        Time constant of the firmware's vertical-speed loop in alt-hold, s (0.15,
        derived from P8[PIDVEL] = 120 and T/W ≈ 2).
    tau_vz_int_s : float
        Integral time of that loop, s (0.6; Magis I = 45/8192 per loop, derived): it
        hides battery sag and ground effect until the thrust margin runs out.
    thrust_to_weight : float
        Full-throttle thrust over weight at nominal voltage (2.0, unverified).
    tau_motor_s : float
        Motor lag in manual-throttle mode, s (0.03; Crazyflie models 0.01–0.07).
    yaw_hold_gain : float
        Heading-hold gain in MAG mode, 1/s (2.0, unverified).
    prop_radius_m : float
        Propeller radius, m (0.023, as the Crazyflie's 0.0231348 m; Pluto similar).
    ground_effect_coeff : float
        Ground-effect coefficient C_ge in T·(1 + C_ge·(r/(4h))²) (11.37, gym-pybullet-drones
        after Shi et al. 2019).
    ground_effect_h_clip_m : float
        Height below which ground effect stops growing, m (0.0375, same source).
    downwash_accel : float
        Peak downward acceleration on a drone right below another, in g (0.5: the
        clamp the reference recommends instead of gym's singular 1/Δz² term).
    downwash_dz_m : float
        Vertical distance at which the downwash peak starts to fall off as (dz₀/Δz)², m.
    downwash_width_m : float
        Gaussian width of the downwash cone at zero separation, m.
    downwash_spread : float
        Growth of the cone width per metre of vertical separation.
    crash_tilt_rad : float
        Tilt beyond which the firmware declares a crash (70°, Magis crash detection).
    turbulence_sigma_m_s2 : float
        Horizontal disturbance acceleration while airborne, 1σ per axis, m/s², band-limited
        (first-order, ``turbulence_tau_s``): air currents, recirculating prop wash, motor
        and propeller imbalance. 0.3 m/s² is the acceleration of a 1.7° tilt error; it
        makes a held drone wander by centimetres as real nano drones do. Unverified.
    turbulence_z_sigma_m_s2 : float
        The same vertically, 1σ, m/s² (unverified).
    turbulence_tau_s : float
        Correlation time of the disturbance, s (unverified).
    """

    mass_kg: float = 0.048
    radius_m: float = 0.06
    tau_att_s: float = 0.10
    drag_linear: float = 0.5
    drag_quadratic: float = 0.25
    drag_vertical: float = 0.3
    tau_z_s: float = 0.15
    tau_vz_int_s: float = 0.6
    thrust_to_weight: float = 2.0
    tau_motor_s: float = 0.03
    yaw_hold_gain: float = 2.0
    prop_radius_m: float = 0.023
    ground_effect_coeff: float = 11.37
    ground_effect_h_clip_m: float = 0.0375
    downwash_accel: float = 0.5
    downwash_dz_m: float = 0.3
    downwash_width_m: float = 0.08
    downwash_spread: float = 0.15
    crash_tilt_rad: float = 1.2217
    turbulence_sigma_m_s2: float = 0.3
    turbulence_z_sigma_m_s2: float = 0.15
    turbulence_tau_s: float = 0.3


@dataclass(frozen=True, slots=True)
class SensorParams:
    """What the drone's own sensors get wrong.

    Attributes
    ----------
    acc_level_sigma_rad : float
        Per-flight accelerometer level error, 1σ per axis, rad (1°; 0.3–2°): the
        firmware levels a tilted estimate, so the drone drifts with neutral sticks
        (prototype: ≈ 1 m median drift in 5 s). Unverified against the paper.
    acc_level_walk_rad_sqrt_s : float
        Random walk of that error, rad/√s (0.02°/√s, unverified).
    gyro_drift_walk_rad_s_sqrt_s : float
        Random walk of the yaw-rate bias when not in MAG hold, rad/s/√s
        (≈ 1°/min drift scale, unverified).
    mag_error_walk_rad_sqrt_s : float
        Random walk of the magnetic heading error indoors in MAG hold, rad/√s.
    alt_noise_sigma_m : float
        Band-limited noise of the barometric altitude estimate, 1σ, m (0.03, unverified).
    alt_noise_tau_s : float
        Correlation time of that noise, s.
    alt_bias_sigma_m : float
        Initial altitude-estimate bias, 1σ, m.
    alt_bias_walk_m_sqrt_s : float
        Random walk of the altitude bias, m/√s (baro drift).
    vz_noise_sigma_m_s : float
        Noise of the firmware's vertical-speed estimate, 1σ, m/s.
    """

    acc_level_sigma_rad: float = 0.01745
    acc_level_walk_rad_sqrt_s: float = 0.00035
    gyro_drift_walk_rad_s_sqrt_s: float = 0.0003
    mag_error_walk_rad_sqrt_s: float = 0.0005
    alt_noise_sigma_m: float = 0.03
    alt_noise_tau_s: float = 0.5
    alt_bias_sigma_m: float = 0.05
    alt_bias_walk_m_sqrt_s: float = 0.005
    vz_noise_sigma_m_s: float = 0.02


@dataclass(frozen=True, slots=True)
class BatteryParams:
    """1S LiPo of a Pluto X.

    Attributes
    ----------
    capacity_mah : float
        600 mAh (specification).
    v_full, v_empty : float
        Open-circuit voltage full (4.2 V) and empty (3.0 V) (plutocontrol constants).
    v_nominal : float
        Voltage at which ``thrust_to_weight`` holds, V (3.7).
    r_internal_ohm : float
        Internal resistance, Ω (0.08; 0.04–0.15, unverified).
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
    v_nominal: float = 3.7
    r_internal_ohm: float = 0.08
    flight_current_a: float = 5.0
    idle_current_a: float = 0.1
    low_v: float = 3.3


@dataclass(frozen=True, slots=True)
class LinkModelParams:
    """The Wi-Fi link between laptop and drone (both directions).

    Attributes
    ----------
    latency_s : float
        Mean one-way latency, s (0.04; 20–100 ms, unverified: measure on hardware).
    jitter_s : float
        Uniform jitter added to the latency, ± s.
    drop_probability : float
        Chance that one frame is lost (0.01).
    """

    latency_s: float = 0.04
    jitter_s: float = 0.01
    drop_probability: float = 0.01


@dataclass(frozen=True, slots=True)
class SimParams:
    """Everything that defines the simulated drones.

    Attributes
    ----------
    firmware : FirmwareParams
    drone : DroneParams
    sensors : SensorParams
    battery : BatteryParams
    link : LinkModelParams
    dt_s : float
        Physics step, s (2 ms; the firmware loop is 3.5 ms).
    marker_height_m : float
        Height of the drone's marker above its centre of mass, m.
    """

    firmware: FirmwareParams = field(default_factory=FirmwareParams)
    drone: DroneParams = field(default_factory=DroneParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    battery: BatteryParams = field(default_factory=BatteryParams)
    link: LinkModelParams = field(default_factory=LinkModelParams)
    dt_s: float = 0.002
    marker_height_m: float = 0.02

    def noise_free(self) -> SimParams:
        """The same drones with perfect sensors and a perfect link (for tests and checks)."""
        return SimParams(
            firmware=self.firmware,
            drone=replace(self.drone, turbulence_sigma_m_s2=0.0, turbulence_z_sigma_m_s2=0.0),
            sensors=SensorParams(
                0.0, 0.0, 0.0, 0.0, 0.0, self.sensors.alt_noise_tau_s, 0.0, 0.0, 0.0
            ),
            battery=self.battery,
            link=LinkModelParams(0.0, 0.0, 0.0),
            dt_s=self.dt_s,
            marker_height_m=self.marker_height_m,
        )


def sim_params_from_dict(data: dict[str, Any] | None, *, source: str = "sim config") -> SimParams:
    """Build :class:`SimParams` from a mapping (as read from YAML), validating every field.

    Parameters
    ----------
    data : dict or None
        Nested mapping with any subset of the fields, e.g.
        ``{"sensors": {"acc_level_sigma_rad": 0.0}, "dt_s": 0.001}``.
    source : str
        Name of the file or section, used in error messages.

    Raises
    ------
    InputError
        Unknown field or a value of the wrong type; the message names the field.
    """
    return dataclass_from_dict(SimParams, data or {}, source=source)


def dataclass_from_dict(cls: type[T], data: Any, *, source: str, prefix: str = "") -> T:
    """Build a (nested) frozen dataclass from a mapping; unknown keys and bad values raise.

    Each leaf value is validated by pydantic against the field's annotation; omitted
    fields keep the dataclass default, so defaults live only in the dataclass.
    """
    if not isinstance(data, dict):
        raise InputError(
            f"{source}: '{prefix or cls.__name__}' must be a mapping, got {type(data).__name__}"
        )
    hints = get_type_hints(cls)
    names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        where = f"{prefix}.{key}" if prefix else str(key)
        if key not in names:
            raise InputError(f"{source}: {unknown_field(where, names)}")
        hint = hints[key]
        if is_dataclass(hint):
            kwargs[key] = dataclass_from_dict(hint, value, source=source, prefix=where)  # type: ignore[arg-type]
            continue
        try:
            kwargs[key] = TypeAdapter(hint).validate_python(value, strict=False)
        except ValidationError as err:
            raise InputError(f"{source}: field '{where}': {err.errors()[0]['msg']}") from err
    return cls(**kwargs)
