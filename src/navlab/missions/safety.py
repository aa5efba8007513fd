"""The safety supervisor every mission runs under.

:class:`SafetyMonitor` turns what the runtime knows about one drone (time since its
marker was last seen, estimated position, battery voltage, link state) into a
:class:`Verdict` with a short human reason:

- marker lost (no fix for more than ``lost_hold_s``) → ``HOLD``: neutral sticks with
  the firmware's altitude hold, until the marker comes back;
- marker lost for more than ``lost_land_s``, position outside the arena box, battery
  below ``battery_low_v`` for ``battery_debounce_s``, the link down, or the link's
  one-way latency above ``link_latency_max_s`` for ``link_latency_debounce_s`` → ``LAND``.

``LAND`` latches: once a drone lands for safety it keeps landing, whatever the next
checks say. The monitor is single-threaded and keeps no clock of its own; the caller
passes the time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["SafetyConfig", "SafetyMonitor", "SafetyStatus", "Verdict"]

_AXES = ("x", "y", "z")


@dataclass(frozen=True, slots=True)
class SafetyConfig:
    """Thresholds of the safety supervisor.

    Attributes
    ----------
    lost_hold_s : float
        Marker lost for longer than this → hold (neutral sticks, altitude hold), s.
        0.2 s is a few missed frames at 30–120 fps: shorter gaps coast on the estimator.
    lost_land_s : float
        Lost for longer than this → land, s. A 1 s occlusion holds and recovers, 5 s lands.
    bounds_min_m, bounds_max_m : tuple of 3 float
        Corners of the arena box in the world frame, m; an estimated position outside
        it lands the drone. The default box fits a 640×480, 95° camera 3 m up.
    battery_low_v : float
        Battery voltage under load below which the drone lands, V (one-cell LiPo).
        3.3 V matches the simulator's ``BatteryParams.low_v``; it sits above MagisV2's
        own warning (3.2 V) and well below a sagging but healthy pack (a 5 A draw on
        0.08 Ω sags ~0.4 V, so 3.5 V would land half-full packs).
    battery_debounce_s : float
        The voltage must stay low this long before it lands the drone, s, so a short
        sag under load (a climb) does not.
    link_latency_max_s : float
        One-way command-link latency (half the measured round trip) above which the
        position loop cannot hold the drone, s. 0.1 s: the loop is tuned for about 60 ms
        from capture to actuation; with 0–200 ms of Wi-Fi jitter (≈ 165 ms one way) the
        simulated hold error grows from 2 cm to 11 cm RMS (tests/runtime). A take-off is
        refused above it; in flight it lands the drone.
    link_latency_debounce_s : float
        The latency must be high this long (net of the time it was low again: an
        up/down timer, so a bursty link does not reset it) before it lands the drone, s.
    separation_guard_m : float
        Runtime separation guard: two airborne drones whose estimates come closer than
        this are each sent away from the other, whatever their missions say, m (0.2:
        below a formation's planned 0.25 m, so only a real conflict triggers it; 0
        disables the guard).
    """

    lost_hold_s: float = 0.2
    lost_land_s: float = 2.5
    bounds_min_m: tuple[float, float, float] = (-2.0, -1.6, -0.2)
    bounds_max_m: tuple[float, float, float] = (2.0, 1.6, 2.5)
    battery_low_v: float = 3.3
    battery_debounce_s: float = 1.0
    link_latency_max_s: float = 0.1
    link_latency_debounce_s: float = 2.0
    separation_guard_m: float = 0.2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.separation_guard_m) and self.separation_guard_m >= 0.0):
            raise ValueError(f"separation_guard_m must be >= 0 m, got {self.separation_guard_m}")
        if not (math.isfinite(self.lost_hold_s) and self.lost_hold_s >= 0.0):
            raise ValueError(f"lost_hold_s must be >= 0 s, got {self.lost_hold_s}")
        if not (math.isfinite(self.lost_land_s) and self.lost_land_s > self.lost_hold_s):
            raise ValueError(
                f"lost_land_s ({self.lost_land_s} s) must be longer than "
                f"lost_hold_s ({self.lost_hold_s} s)"
            )
        lo = tuple(float(v) for v in self.bounds_min_m)
        hi = tuple(float(v) for v in self.bounds_max_m)
        if len(lo) != 3 or len(hi) != 3:
            raise ValueError("bounds_min_m and bounds_max_m need 3 numbers each")
        for axis, a, b in zip(_AXES, lo, hi, strict=True):
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise ValueError(f"bounds on {axis}: min ({a}) must be below max ({b})")
        if not (math.isfinite(self.battery_low_v) and self.battery_low_v >= 0.0):
            raise ValueError(f"battery_low_v must be >= 0 V, got {self.battery_low_v}")
        if not (math.isfinite(self.battery_debounce_s) and self.battery_debounce_s >= 0.0):
            raise ValueError(f"battery_debounce_s must be >= 0 s, got {self.battery_debounce_s}")
        for name in ("link_latency_max_s", "link_latency_debounce_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0 s, got {value}")
        object.__setattr__(self, "bounds_min_m", lo)
        object.__setattr__(self, "bounds_max_m", hi)


class Verdict(StrEnum):
    """What the supervisor allows: go on, hold still, or land."""

    OK = "ok"
    HOLD = "hold"
    LAND = "land"


@dataclass(frozen=True, slots=True)
class SafetyStatus:
    """A verdict and why.

    Attributes
    ----------
    verdict : Verdict
        What the mission must do.
    reason : str or None
        Short human reason ("marker lost for 2.6 s"), None when ``OK``.
    """

    verdict: Verdict
    reason: str | None = None


_OK = SafetyStatus(Verdict.OK)


class SafetyMonitor:
    """Checks one drone's state against a :class:`SafetyConfig`; ``LAND`` latches.

    Parameters
    ----------
    config : SafetyConfig
        The thresholds.
    """

    def __init__(self, config: SafetyConfig) -> None:
        self._config = config
        self._latched: SafetyStatus | None = None
        self._low_since_s: float | None = None
        self._slow_s = 0.0
        self._slow_t_s: float | None = None
        self._no_position_since_s: float | None = None

    @property
    def config(self) -> SafetyConfig:
        """The thresholds."""
        return self._config

    @property
    def latched(self) -> SafetyStatus | None:
        """The ``LAND`` status once one was given, else None."""
        return self._latched

    def check(
        self,
        t_s: float,
        *,
        since_camera_s: float,
        position_m: ArrayLike | None,
        battery_v: float | None = None,
        link_ok: bool = True,
        link_latency_s: float | None = None,
    ) -> SafetyStatus:
        """The verdict for the drone's state at time ``t_s``.

        Parameters
        ----------
        t_s : float
            Time of the check, s (any monotonic clock; only differences matter).
        since_camera_s : float
            Time since the drone's marker was last seen by a camera, s (``inf`` if never).
        position_m : array_like of shape (3,) or None
            Estimated position in the world frame, m; None (or NaN) when there is none.
            Time without a position counts as marker loss, whatever ``since_camera_s``
            says.
        battery_v : float or None
            Battery voltage, V; None when no reading came (the low-battery timer
            neither starts nor resets).
        link_ok : bool
            False when the command link is down (a Pluto's firmware then descends from
            1.1 s and lands from 2.3 s after the last stick command, so the mission
            lands too).
        link_latency_s : float or None
            Measured one-way latency of the command link, s; None when not measured
            (the slow-link timer neither starts nor resets).

        Returns
        -------
        SafetyStatus
            ``LAND`` (latched: every later check returns the same), ``HOLD`` or ``OK``.
            ``LAND`` reasons take precedence over ``HOLD``: link, bounds, battery,
            then marker loss.
        """
        position = _position(position_m)
        battery_reason = self._battery(t_s, battery_v)
        slow_reason = self._slow(t_s, link_latency_s)
        if position is None:
            if self._no_position_since_s is None:
                self._no_position_since_s = t_s
            # without a position the drone is as lost as without a camera fix
            since_camera_s = max(since_camera_s, t_s - self._no_position_since_s)
        else:
            self._no_position_since_s = None
        if self._latched is not None:
            return self._latched
        cfg = self._config
        reason: str | None = None
        if not link_ok:
            reason = "command link lost"
        elif slow_reason is not None:
            reason = slow_reason
        elif (outside := self.outside(position)) is not None:
            reason = outside
        elif battery_reason is not None:
            reason = battery_reason
        elif since_camera_s > cfg.lost_land_s:
            reason = _lost(since_camera_s)
        if reason is not None:
            self._latched = SafetyStatus(Verdict.LAND, reason)
            return self._latched
        if since_camera_s > cfg.lost_hold_s:
            return SafetyStatus(Verdict.HOLD, _lost(since_camera_s))
        if position is None:
            return SafetyStatus(Verdict.HOLD, "no position estimate")
        return _OK

    def preflight(
        self,
        *,
        since_camera_s: float,
        position_m: ArrayLike | None,
        battery_v: float | None = None,
        link_ok: bool = True,
        link_latency_s: float | None = None,
    ) -> SafetyStatus:
        """Whether the drone may take off now; nothing latches.

        Parameters
        ----------
        since_camera_s, position_m, battery_v, link_ok, link_latency_s
            As in :meth:`check`.

        Returns
        -------
        SafetyStatus
            ``OK`` to take off; ``HOLD`` to wait (marker not seen yet, link down);
            ``LAND`` to refuse the flight (outside the arena, battery already low at rest).
        """
        position = _position(position_m)
        if (outside := self.outside(position)) is not None:
            return SafetyStatus(Verdict.LAND, outside)
        if battery_v is not None and battery_v < self._config.battery_low_v:
            return SafetyStatus(Verdict.LAND, f"battery low: {battery_v:.2f} V")
        if position is None or since_camera_s > self._config.lost_hold_s:
            return SafetyStatus(Verdict.HOLD, "marker not seen")
        if not link_ok:
            return SafetyStatus(Verdict.HOLD, "command link down")
        if link_latency_s is not None and link_latency_s > self._config.link_latency_max_s:
            return SafetyStatus(
                Verdict.HOLD, f"command link too slow: {1e3 * link_latency_s:.0f} ms one way"
            )
        return _OK

    def _slow(self, t_s: float, latency_s: float | None) -> str | None:
        """An up/down timer: time above the latency limit counts up, time below down."""
        cfg = self._config
        last, self._slow_t_s = self._slow_t_s, t_s
        if latency_s is None:
            return None
        dt = 0.0 if last is None else max(t_s - last, 0.0)
        above = latency_s > cfg.link_latency_max_s
        self._slow_s = max(self._slow_s + (dt if above else -dt), 0.0)
        if self._slow_s < cfg.link_latency_debounce_s:
            return None
        return f"command link too slow: {1e3 * latency_s:.0f} ms one way"

    def outside(self, position_m: ArrayLike | None) -> str | None:
        """Why a position is outside the arena box ("outside the arena: x=2.31 m"), or None.

        Parameters
        ----------
        position_m : array_like of shape (3,) or None
            Position in the world frame, m; None (or not finite) is not outside.
        """
        p = _position(position_m)
        if p is None:
            return None
        cfg = self._config
        for i, axis in enumerate(_AXES):
            if not (cfg.bounds_min_m[i] <= p[i] <= cfg.bounds_max_m[i]):
                return f"outside the arena: {axis}={p[i]:.2f} m"
        return None

    def _battery(self, t_s: float, battery_v: float | None) -> str | None:
        """Debounce the low-battery condition; the reason once it has lasted long enough."""
        if battery_v is None:
            return None
        if battery_v >= self._config.battery_low_v:
            self._low_since_s = None
            return None
        if self._low_since_s is None:
            self._low_since_s = t_s
        if t_s - self._low_since_s >= self._config.battery_debounce_s:
            return f"battery low: {battery_v:.2f} V"
        return None


def _lost(since_camera_s: float) -> str:
    if math.isinf(since_camera_s):
        return "marker not seen"
    return f"marker lost for {since_camera_s:.1f} s"


def _position(position_m: ArrayLike | None) -> tuple[float, float, float] | None:
    """A finite (3,) position as a tuple, None for None; NaN counts as unknown."""
    if position_m is None:
        return None
    p = np.asarray(position_m, dtype=np.float64)
    if p.shape != (3,):
        raise ValueError(f"position_m must have shape (3,), got {p.shape}")
    if not np.all(np.isfinite(p)):
        return None
    return (float(p[0]), float(p[1]), float(p[2]))
