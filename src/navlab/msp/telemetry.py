"""Timestamped telemetry and link-health values reported by a :class:`DroneLink`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from navlab.msp.messages import (
    Altitude,
    Analog,
    Attitude,
    CommandState,
    FlightStatus,
    RcChannels,
    Status,
)
from navlab.msp.variants import FirmwareVariant

__all__ = ["LinkHealth", "Sample", "Telemetry"]

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Sample(Generic[T]):
    """A decoded value and the time it was received.

    Attributes
    ----------
    value : T
    t_s : float
        Receive time on the link's clock (``time.monotonic`` by default), s.
    """

    value: T
    t_s: float


@dataclass(frozen=True, slots=True)
class Telemetry:
    """The latest of each telemetry message from one drone (None until first received)."""

    attitude: Sample[Attitude] | None = None
    altitude: Sample[Altitude] | None = None
    analog: Sample[Analog] | None = None
    rc: Sample[RcChannels] | None = None
    status: Sample[Status] | None = None
    command: Sample[CommandState] | None = None
    flight_status: Sample[FlightStatus] | None = None

    @property
    def armed(self) -> bool | None:
        """Armed according to the latest MSP_STATUS (None before one arrived)."""
        return None if self.status is None else self.status.value.armed

    @property
    def battery_v(self) -> float | None:
        """Latest battery voltage, V."""
        return None if self.analog is None else self.analog.value.voltage_v

    @property
    def altitude_m(self) -> float | None:
        """Latest altitude estimate of the drone, m."""
        return None if self.altitude is None else self.altitude.value.altitude_m


@dataclass(frozen=True, slots=True)
class LinkHealth:
    """State and counters of one link.

    Attributes
    ----------
    connected : bool
        A connection is open and the firmware on it has identified itself.
    variant : FirmwareVariant
        Firmware identified at connection.
    last_reply_age_s : float or None
        Time since the last valid frame from the drone, s.
    frames_sent, frames_received : int
        MSP frames written / parsed since the link was created.
    bad_frames : int
        Frames rejected by the parser plus error replies (``$M!``).
    acks : int
        Empty replies acknowledging commands.
    rtt_s : float or None
        Median round trip of the last 10 probes (identity requests, one in flight per id), s.
    reconnects : int
        Successful reconnections after a lost connection.
    rc_rate_hz : float
        Configured RC stream rate, Hz.
    silence_s : float
        How long requests have gone unanswered, s (beyond ``liveness_timeout_s`` the
        connection is declared dead).
    dead_connections : int
        Connections reset because they went silent or stopped taking data.
    dropped_commands : int
        Queued one-shot commands and queries dropped (overflow, lost connection).
    fault : str or None
        The latest internal error of the writer (it then streamed the last good
        command), None if there was none.
    faults : int
        Writer ticks that failed internally.
    rc_jitter_p99_s : float or None
        99th percentile of |interval − period| between the RC frames sent, s (the
        firmware's view of the stream's regularity; 0.25 ms resolution).
    rc_jitter_p99_per_window_s : tuple of float
        The same per minute of streaming.
    rc_jitter_p95_s : float or None
        The 95th percentile of the same, s.
    """

    connected: bool
    variant: FirmwareVariant
    last_reply_age_s: float | None
    frames_sent: int
    frames_received: int
    bad_frames: int
    acks: int
    rtt_s: float | None
    reconnects: int
    rc_rate_hz: float
    silence_s: float = 0.0
    dead_connections: int = 0
    dropped_commands: int = 0
    fault: str | None = None
    faults: int = 0
    rc_jitter_p99_s: float | None = None
    rc_jitter_p99_per_window_s: tuple[float, ...] = ()
    rc_jitter_p95_s: float | None = None
