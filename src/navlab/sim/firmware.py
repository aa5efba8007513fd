"""The Pluto (Magis) flight-controller logic emulated by the simulator: settings and curves.

The per-loop logic runs in the numba kernel :mod:`navlab.sim._dynamics_kernels`
for all drones at once; this module holds its settings and the stick curve. What
the firmware does with the RC channels and commands it receives:

* arming by the ARM box (AUX4 1300..2100) with throttle below 1100, only after the
  switch has been seen off once; disarm as soon as the box goes off;
* angle mode: roll/pitch stick → tilt setpoint through the expo curve
  (rcRate 90, rcExpo 65) capped at 20°; yaw stick → yaw rate;
* altitude hold (AUX3): a climb rate of (rc − 1500)/4 cm/s outside the ±40 µs
  deadband, clamped to −1.0…+1.2 m/s; inside it a P loop (0.78 s⁻¹) on the
  latched altitude, computed from the drone's *own* altitude estimate;
* manual throttle: rc 1100..2000 → motor fraction 0..1;
* MSP_SET_COMMAND take-off (arms if the box is on, climbs 1.2 m) and land (throttle
  ``landThrottle`` 1200 in altitude hold: (1200 − 1500)/4 = −75 cm/s; disarms once
  the estimated descent stops after 2 s, or after 30 s);
* link loss, as Magis's receiver and failsafe do it: 0.5 s after the last SET_RAW_RC
  the RX signal is lost; the channels keep their last values 0.6 s more, then read
  the RX-fail values (roll, pitch, yaw 1500, throttle 1200, AUX switches held, so a
  drone in altitude hold starts down at 75 cm/s); 1.2 s later (200 ms + the
  ``failsafe_delay`` of 10 tenths) the failsafe issues LAND. A silent link therefore
  starts the descent 1.1 s after the last frame and lands from 2.3 s.

References
----------
.. [1] DronaAviation/Magis and MagisV2: ``mw.cpp``, ``io/rc_curves.cpp``,
   ``io/rc_controls.cpp``, ``flight/altitudehold.cpp``, ``command/command.cpp``,
   ``rx/rx.cpp`` (facts collected in ``shared/reference/pluto_and_msp.md`` §5).
.. [2] Link loss and landing, DronaAviation/Magis: ``rx/rx.cpp`` @3faa693 (signal
   deadline ``DELAY_5_HZ + 300000`` µs, L362; ``MAX_INVALID_PULS_TIME`` 600 ms, L85;
   RX-fail throttle 1200 in AUTO mode, L440), ``flight/failsafe.h`` @29fbe52
   (``PERIOD_RXDATA_FAILURE`` 200 ms), ``flight/failsafe.cpp`` @f523b3c
   (``rxDataFailurePeriod = 200 + failsafe_delay·100``, L126; armed and not receiving
   → LAND, L259–266), ``config/config.cpp`` @04eeb0a (``failsafe_delay`` 10, L591),
   ``command/command.cpp`` @98ae78a (``landThrottle`` 1200, L90; ``land()`` L143–192),
   ``flight/altitudehold.cpp`` @72c90fb (``setVelocity = (rc − 1500)/4``, L209).
   MagisV2 differs: no +300 ms on the signal deadline and ``landThrottle`` 1300.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["FirmwareParams", "pitch_roll_lookup", "stick_to_tilt_rad"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

RC_ROLL, RC_PITCH, RC_THROTTLE, RC_YAW, RC_AUX1, RC_AUX2, RC_AUX3, RC_AUX4 = range(8)


@dataclass(frozen=True, slots=True)
class FirmwareParams:
    """Flight-controller settings (Magis defaults).

    Attributes
    ----------
    rc_rate : int
        ``rcRate8`` (90): scale of the stick expo table.
    rc_expo : int
        ``rcExpo8`` (65): curvature of the stick expo table.
    max_tilt_rad : float
        ``max_angle_inclination`` 200 decidegrees = 20°.
    yaw_rate_per_us : float
        Yaw rate per µs of yaw stick, rad/s/µs (20/32 °/s per µs, unverified scaling).
    yaw_deadband_us : int
        Yaw stick deadband, µs.
    alt_deadband_us : int
        ``alt_hold_deadband`` 40 µs around 1500.
    climb_per_us : float
        Climb rate per µs of throttle outside the deadband, m/s/µs (1/4 cm/s).
    climb_min_m_s, climb_max_m_s : float
        Climb-rate clamp, m/s (−1.0, +1.2; MagisV2).
    alt_hold_gain : float
        P gain of the hold loop, 1/s (P8[PIDALT] 100 / 128 = 0.78).
    alt_hold_max_m_s : float
        Clamp of the hold loop's climb command, m/s.
    takeoff_height_m : float
        Climb of the take-off command above the arming altitude, m (120 cm).
    land_throttle_us : int
        ``landThrottle`` written into the throttle channel while landing (1200, Magis
        ``command.cpp``); in altitude hold a descent of (1500 − 1200)/4 = 75 cm/s
        (:attr:`land_speed_m_s`).
    land_min_s, land_max_s : float
        Land disarms after ``land_min_s`` once the descent stops, or at ``land_max_s``.
    rx_timeout_s : float
        Time without SET_RAW_RC after which the RX signal is lost, s (200 + 300 ms).
    rx_hold_s : float
        How long the channels keep their last values after that, s
        (``MAX_INVALID_PULS_TIME`` 600 ms); then the RX-fail values apply.
    rx_fail_period_s : float
        Invalid data for this long after that makes the failsafe land, s
        (``PERIOD_RXDATA_FAILURE`` 200 ms + ``failsafe_delay`` 10 × 100 ms).
    rxfail_throttle_us : int
        Throttle the receiver reports for a failed link (1200, AUTO mode).
    mincheck_us : int
        Throttle below this counts as low (1100).
    arm_min_us, arm_max_us : int
        ARM box range on AUX4 (1300..2100).
    baro_min_us, baro_max_us : int
        Altitude-hold box range on AUX3.
    dev_min_us, dev_max_us : int
        Developer-mode range on AUX2.
    mag_max_us, headfree_max_us : int
        AUX1 below ``mag_max_us`` is MAG hold, up to ``headfree_max_us`` HEADFREE.
    """

    rc_rate: int = 90
    rc_expo: int = 65
    max_tilt_rad: float = float(np.deg2rad(20.0))
    yaw_rate_per_us: float = float(np.deg2rad(20.0 / 32.0))
    yaw_deadband_us: int = 5
    alt_deadband_us: int = 40
    climb_per_us: float = 0.0025
    climb_min_m_s: float = -1.0
    climb_max_m_s: float = 1.2
    alt_hold_gain: float = 100.0 / 128.0
    alt_hold_max_m_s: float = 3.0
    takeoff_height_m: float = 1.2
    land_throttle_us: int = 1200
    land_min_s: float = 2.0
    land_max_s: float = 30.0
    rx_timeout_s: float = 0.5
    rx_hold_s: float = 0.6
    rx_fail_period_s: float = 1.2
    rxfail_throttle_us: int = 1200
    mincheck_us: int = 1100
    arm_min_us: int = 1300
    arm_max_us: int = 2100
    baro_min_us: int = 1300
    baro_max_us: int = 2100
    dev_min_us: int = 1450
    dev_max_us: int = 1550
    mag_max_us: int = 1300
    headfree_max_us: int = 1700

    @property
    def land_speed_m_s(self) -> float:
        """Descent rate of the land command in altitude hold, m/s (0.75 at 1200)."""
        climb = (self.land_throttle_us - 1500) * self.climb_per_us
        return -min(max(climb, self.climb_min_m_s), self.climb_max_m_s)

    @property
    def link_loss_land_s(self) -> float:
        """Time from the last SET_RAW_RC frame to the failsafe's LAND, s (2.3)."""
        return self.rx_timeout_s + self.rx_hold_s + self.rx_fail_period_s


def pitch_roll_lookup(rc_rate: int, rc_expo: int) -> IntArray:
    """Cleanflight's 6-point roll/pitch expo table (``generatePitchRollCurve``).

    ``lookup[i] = (2500 + expo·(i² − 25))·i·rate / 2500`` for i = 0..5, integer
    arithmetic; with rate 90, expo 65 it is (0, 33, 81, 157, 275, 450).

    Returns
    -------
    ndarray of shape (6,), int64
    """
    i = np.arange(6, dtype=np.int64)
    out: NDArray[np.int64] = (2500 + rc_expo * (i * i - 25)) * i * rc_rate // 2500
    return out


def stick_to_tilt_rad(
    rc_us: NDArray[np.integer] | NDArray[np.floating], params: FirmwareParams
) -> FloatArray:
    """Angle-mode tilt setpoint for roll/pitch stick values.

    Parameters
    ----------
    rc_us : ndarray of any shape
        Stick values, µs.
    params : FirmwareParams
        Rates and the tilt limit.

    Returns
    -------
    ndarray, same shape, float64
        Tilt setpoint, rad; positive for sticks above 1500 (roll right, pitch forward).
    """
    lookup = pitch_roll_lookup(params.rc_rate, params.rc_expo)
    offset = np.asarray(rc_us, dtype=np.int64) - 1500
    d = np.minimum(np.abs(offset), 500)
    idx = np.minimum(d // 100, 4)
    command = lookup[idx] + (d - idx * 100) * (lookup[idx + 1] - lookup[idx]) // 100
    decideg = np.minimum(2 * command, np.rad2deg(params.max_tilt_rad) * 10.0)
    tilt: FloatArray = np.sign(offset) * np.deg2rad(decideg / 10.0)
    return tilt
