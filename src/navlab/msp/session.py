"""The sans-IO core of a drone link: what to send each tick, what the replies mean.

:class:`MspSession` holds the streamed :class:`RcCommand`, queued one-shot commands
and queries, the round-robin telemetry schedule, the stream parser and the decoded
telemetry. It does no I/O and keeps no clock: callers pass ``now``. The threaded,
TCP :class:`~navlab.msp.link.DroneLink` wraps one under a lock; the lockstep
runtime drives one in simulated time. Both therefore send the same bytes and read
telemetry the same way.
"""

from __future__ import annotations

import logging
import statistics
from collections import deque
from dataclasses import replace
from typing import TYPE_CHECKING

from navlab.msp.errors import MspDecodeError
from navlab.msp.framing import Frame, encode
from navlab.msp.messages import (
    Altitude,
    Analog,
    Attitude,
    CommandState,
    FlightStatus,
    Message,
    RawMessage,
    RcChannels,
    Status,
    command_frame,
    decode,
    rc_frame,
)
from navlab.msp.parser import Parser
from navlab.msp.rc import RcCommand
from navlab.msp.telemetry import Sample, Telemetry
from navlab.msp.variants import FirmwareVariant

if TYPE_CHECKING:
    from navlab.msp.link import LinkConfig

__all__ = ["MspSession"]

_log = logging.getLogger(__name__)


class MspSession:
    """Protocol state of one link, without I/O.

    Parameters
    ----------
    config : LinkConfig
        Rates, telemetry schedule, modes.
    initial_rc : RcCommand, optional
        First command streamed (default: disarmed).
    name : str, optional
        For log messages.
    """

    def __init__(
        self, config: LinkConfig, initial_rc: RcCommand | None = None, *, name: str = "drone"
    ) -> None:
        self.config = config
        self.name = name
        self.rc = initial_rc or RcCommand.disarmed(alt_hold=config.alt_hold, heading=config.heading)
        self.arm_requested = self.rc.arm_switch
        self.variant = config.assume_variant
        self.telemetry = Telemetry()
        self.parser = Parser()
        self.frames_sent = 0
        self.frames_received = 0
        self.error_replies = 0
        self.acks = 0
        self.last_rx_s: float | None = None
        self._oneshots: deque[tuple[bytes, int | None]] = deque()
        self._schedule_pos = 0
        self._replies: dict[int, tuple[int, Message | RawMessage | None]] = {}
        self._outstanding: dict[int, float] = {}
        self._rtts: deque[float] = deque(maxlen=64)

    # -- what to send ---------------------------------------------------------------
    def set_rc(self, rc: RcCommand) -> None:
        """Replace the streamed command."""
        self.rc = rc
        if rc.arm_switch:
            self.arm_requested = True

    def queue_message(self, message: Message) -> None:
        """Send ``message`` once, in the next free slot."""
        self._oneshots.append((command_frame(message, self.variant), None))

    def queue_request(self, cmd: int) -> int:
        """Ask once for message ``cmd``; returns the reply sequence number to wait past."""
        seq = self._replies.get(cmd, (0, None))[0]
        self._oneshots.append((encode(cmd), cmd))
        return seq

    def reply_after(self, cmd: int, seq: int) -> tuple[bool, Message | RawMessage | None]:
        """Whether a reply to ``cmd`` newer than ``seq`` arrived, and its value (None: error)."""
        got = self._replies.get(cmd)
        if got is None or got[0] <= seq:
            return False, None
        return True, got[1]

    def batch(self, now: float) -> bytes:
        """The bytes of one writer tick: RC frame, ≤ ``oneshot_per_cycle`` queued, telemetry."""
        cfg = self.config
        parts = [rc_frame(self.rc)] if cfg.stream_rc else []
        for _ in range(min(cfg.oneshot_per_cycle, len(self._oneshots))):
            frame, cmd = self._oneshots.popleft()
            parts.append(frame)
            if cmd is not None:
                self._outstanding.setdefault(cmd, now)
        for _ in range(cfg.telemetry_per_cycle):
            cmd = int(cfg.telemetry[self._schedule_pos % len(cfg.telemetry)])
            self._schedule_pos += 1
            sent = self._outstanding.get(cmd)
            if sent is None or now - sent > 1.0:
                self._outstanding[cmd] = now
            parts.append(encode(cmd))
        self.frames_sent += len(parts)
        return b"".join(parts)

    # -- what came back ---------------------------------------------------------------
    def receive(self, data: bytes, now: float) -> int:
        """Parse received bytes; returns the number of frames handled."""
        frames = self.parser.feed(data)
        for frame in frames:
            try:
                self._handle(frame, now)
            except Exception:  # isolate one bad frame: log, count, go on
                self.error_replies += 1
                _log.exception("link %s: failed to handle %s", self.name, frame)
        return len(frames)

    def connection_lost(self, now: float) -> None:
        """The transport closed: drop partial frames and forget outstanding requests."""
        for frame in self.parser.flush():
            self._handle(frame, now)
        self._outstanding.clear()

    @property
    def rtt_s(self) -> float | None:
        """Median round trip of recent requests, s."""
        return statistics.median(self._rtts) if self._rtts else None

    @property
    def bad_frames(self) -> int:
        """Parser rejections plus error replies."""
        return self.parser.stats.bad_frames + self.error_replies

    def _handle(self, frame: Frame, now: float) -> None:
        if frame.direction == "<":
            return  # an echo of a request: not from the flight controller
        self.frames_received += 1
        self.last_rx_s = now
        sent = self._outstanding.pop(frame.cmd, None)
        if sent is not None:
            self._rtts.append(now - sent)
        count = self._replies.get(frame.cmd, (0, None))[0] + 1
        if frame.direction == "!":
            self.error_replies += 1
            self._replies[frame.cmd] = (count, None)
            return
        if not frame.payload and frame.cmd >= 200:
            self.acks += 1
            return
        try:
            message = decode(frame.cmd, frame.payload, self.variant)
        except MspDecodeError as err:
            self.error_replies += 1
            _log.debug("link %s: %s", self.name, err)
            return
        self._replies[frame.cmd] = (count, message)
        self.telemetry = _updated(self.telemetry, message, now)

    def set_variant(self, variant: FirmwareVariant) -> None:
        """Decode replies as ``variant`` from now on."""
        self.variant = variant


def _updated(tel: Telemetry, message: Message | RawMessage, now: float) -> Telemetry:
    if isinstance(message, Attitude):
        return replace(tel, attitude=Sample(message, now))
    if isinstance(message, Altitude):
        return replace(tel, altitude=Sample(message, now))
    if isinstance(message, Analog):
        return replace(tel, analog=Sample(message, now))
    if isinstance(message, RcChannels):
        return replace(tel, rc=Sample(message, now))
    if isinstance(message, Status):
        return replace(tel, status=Sample(message, now))
    if isinstance(message, CommandState):
        return replace(tel, command=Sample(message, now))
    if isinstance(message, FlightStatus):
        return replace(tel, flight_status=Sample(message, now))
    return tel
