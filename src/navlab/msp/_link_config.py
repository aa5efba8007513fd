"""How a drone link streams and polls: :class:`LinkConfig`, within the firmware's budget.

RC rate, telemetry schedule, command budget (:data:`FC_COMMANDS_PER_S`, the firmware's
ceiling), timeouts, reconnection backoff, landing and modes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from navlab.msp.ids import MspId
from navlab.msp.rc import HeadingMode
from navlab.msp.variants import FirmwareVariant

__all__ = ["FC_COMMANDS_PER_S", "PROBES_PER_S", "LinkConfig"]


FC_COMMANDS_PER_S: Final = 1e6 / 3500.0
"""Firmware ceiling: one MSP command per 3.5 ms control loop."""

PROBES_PER_S: Final = 20.0
"""Round-trip probes a link sends at most, per second (counted in the budget)."""

_DEFAULT_TELEMETRY: Final = (
    MspId.ATTITUDE,
    MspId.ALTITUDE,
    MspId.STATUS,
    MspId.ATTITUDE,
    MspId.ALTITUDE,
    MspId.ANALOG,
    MspId.ATTITUDE,
    MspId.ALTITUDE,
    MspId.RC,
)


@dataclass(frozen=True, slots=True)
class LinkConfig:
    """How a :class:`DroneLink` streams and polls.

    Attributes
    ----------
    rate_hz : float
        RC stream rate, Hz (45; ≥ 5 so the firmware's 0.5 s RX signal timeout never trips).
    telemetry : tuple of MspId
        Round-robin schedule of telemetry requests.
    telemetry_per_cycle : int
        Requests sent per RC frame.
    budget_fraction : float
        Share of the firmware's ≈ 285 commands/s the stream may use.
    connect_timeout_s, identify_timeout_s : float
        Limits for the TCP connection and for the first MSP reply, s.
    liveness_timeout_s : float
        Requests unanswered for longer than this declare the connection dead, s (0.5:
        a Pluto answers within ~10 ms and is asked ~90 times a second, so 0.5 s is
        dozens of missed replies; it is also when a Pluto's receiver gives up on the
        stream, which then descends from 1.1 s and lands from 2.3 s). The connection is
        then reset (nothing queued in it is delivered later) and reopened with backoff.
    read_timeout_s : float
        How long the reader waits for bytes before checking for shutdown, s.
    write_timeout_s : float
        How long a frame the socket did not take whole may wait to be completed before
        the connection is declared dead, s. The writer never blocks on the socket.
    send_buffer_bytes : int
        Kernel send buffer of the socket, bytes (small, so a stalled path cannot queue
        seconds of stale sticks; Linux doubles it and keeps a floor of about 4.6 kB).
    user_timeout_s : float
        ``TCP_USER_TIMEOUT`` (Linux): the kernel aborts the connection when sent data
        stays unacknowledged this long, s (0: the system default, about 15 minutes).
    reconnect : bool
        Reconnect when the connection drops.
    backoff_initial_s, backoff_max_s : float
        Reconnection backoff, doubling from initial to max, s (≤ 1 s, so an attempt
        follows the path's return within a second, plus the connection set-up: on a
        real network up to ``connect_timeout_s`` when SYNs were lost).
    land_timeout_s : float
        How long :meth:`DroneLink.close` waits for the drone to land and disarm, s.
    disarm_hold_s : float
        How long disarm frames are streamed before the socket closes, s.
    alt_hold : bool
        Fly in altitude-hold mode (AUX3): the throttle stick commands a climb rate.
    heading : HeadingMode
        AUX1 heading mode.
    assume_variant : FirmwareVariant
        Decoders to use if the firmware does not identify itself.
    oneshot_per_cycle : int
        Queued commands and queries sent per RC frame.
    max_queued : int
        Queued commands and queries kept at most; older ones are dropped with a log line.
    stream_rc : bool
        Stream RC frames (False: a read-only monitor that never commands the drone,
        for looking at a drone someone else flies).
    """

    rate_hz: float = 45.0
    telemetry: tuple[MspId, ...] = _DEFAULT_TELEMETRY
    telemetry_per_cycle: int = 2
    budget_fraction: float = 0.6
    connect_timeout_s: float = 2.0
    identify_timeout_s: float = 2.0
    liveness_timeout_s: float = 0.5
    read_timeout_s: float = 0.05
    write_timeout_s: float = 0.5
    send_buffer_bytes: int = 4096
    user_timeout_s: float = 1.0
    reconnect: bool = True
    backoff_initial_s: float = 0.1
    backoff_max_s: float = 1.0
    land_timeout_s: float = 8.0
    disarm_hold_s: float = 0.3
    alt_hold: bool = True
    heading: HeadingMode = HeadingMode.FREE
    assume_variant: FirmwareVariant = FirmwareVariant.MAGIS
    oneshot_per_cycle: int = 1
    max_queued: int = 8
    stream_rc: bool = True

    def __post_init__(self) -> None:
        if not 5.0 <= self.rate_hz <= 100.0:
            raise ValueError(f"rate_hz must be within 5..100 Hz, got {self.rate_hz}")
        per_s = self.rate_hz * (1 + self.telemetry_per_cycle) + PROBES_PER_S
        budget = self.budget_fraction * FC_COMMANDS_PER_S
        if per_s > budget:
            raise ValueError(
                f"rate_hz={self.rate_hz} with telemetry_per_cycle={self.telemetry_per_cycle} sends "
                f"{per_s:.0f} commands/s, above the budget of {budget:.0f}/s "
                f"({self.budget_fraction:.0%} of the firmware's {FC_COMMANDS_PER_S:.0f}/s)"
            )
        if self.telemetry_per_cycle and not self.telemetry:
            raise ValueError("telemetry schedule is empty but telemetry_per_cycle > 0")
        for name in ("liveness_timeout_s", "read_timeout_s", "write_timeout_s"):
            value = getattr(self, name)
            if not 0.0 < value < 60.0:
                raise ValueError(f"{name} must be within 0..60 s, got {value}")
        if self.liveness_timeout_s < 3.0 / self.rate_hz:
            raise ValueError(
                f"liveness_timeout_s={self.liveness_timeout_s} s is shorter than three writer "
                f"ticks ({3.0 / self.rate_hz:.3f} s at {self.rate_hz} Hz)"
            )
        if self.max_queued < 1:
            raise ValueError(f"max_queued must be >= 1, got {self.max_queued}")
        if self.user_timeout_s < 0.0 or self.send_buffer_bytes < 0:
            raise ValueError("user_timeout_s and send_buffer_bytes must be >= 0")
