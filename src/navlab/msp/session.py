"""The sans-IO core of a drone link: what to send each tick, what the replies mean.

:class:`MspSession` holds the streamed :class:`RcCommand`, queued one-shot commands
and queries, the round-robin telemetry schedule, the stream parser and the decoded
telemetry. It does no I/O and keeps no clock: callers pass ``now``. The threaded,
TCP :class:`~navlab.msp.link.DroneLink` wraps one under a lock; the lockstep
runtime drives one in simulated time. Both therefore send the same bytes and read
telemetry the same way.

The session also keeps what the link needs to stay safe on a bad network:

* **liveness**: :meth:`MspSession.silence_s` is how long requests have gone
  unanswered (the age of the newest valid reply while requests are outstanding);
* **identification gates the sticks**: after :meth:`MspSession.begin_identify` (a
  new connection) no RC frame is sent until the flight controller has answered
  MSP_FC_VARIANT, so a peer that does not speak MSP never gets a stick command, and
  a reconnection starts from a safe command (:meth:`MspSession.connection_opened`);
* **bounded one-shots**: at most ``LinkConfig.max_queued`` queued commands and
  queries; older ones are dropped with a log line, and a lost connection drops them
  all (a take-off queued before the loss is never replayed to a drone that may have
  rebooted);
* **parser bounds**: the parser refuses payloads longer than the identified
  firmware sends (:attr:`FirmwareVariant.max_payload`).
"""

from __future__ import annotations

import logging
import statistics
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

from navlab.msp._link_config import PROBES_PER_S
from navlab.msp.errors import MspDecodeError
from navlab.msp.framing import Frame, encode
from navlab.msp.ids import MspId, PlutoCommand
from navlab.msp.messages import (
    Altitude,
    Analog,
    Attitude,
    CommandState,
    FcVariant,
    FlightStatus,
    Message,
    RawMessage,
    RcChannels,
    SetCommand,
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

LAND_THROTTLE_US = 1300
"""Throttle of a landing on firmware without a land command (altitude hold: a slow descent)."""

_PROBES = tuple(int(m) for m in (MspId.API_VERSION, MspId.FC_VARIANT, MspId.FC_VERSION))
"""Round-trip probes: requests every firmware answers, of ids the telemetry never polls,
each with at most one in flight, so its reply is unambiguous (MSP has no sequence
numbers; matching pipelined telemetry replies to requests under- or overestimates the
round trip on a slow or lossy link)."""

_PROBE_EVERY_S = 1.0 / PROBES_PER_S
"""At most one probe this often, s (20/s, counted in the link's command budget)."""

_LOST_AFTER_S = 1.0
"""A probe unanswered this long was lost: that id is probed again, s."""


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
        self,
        config: LinkConfig,
        initial_rc: RcCommand | None = None,
        *,
        name: str = "drone",
        rc_enabled: bool = True,
    ) -> None:
        self.config = config
        self.name = name
        self.rc = initial_rc or RcCommand.disarmed(alt_hold=config.alt_hold, heading=config.heading)
        self.arm_requested = self.rc.arm_switch
        self.landing = False
        self.emergency = False
        self.variant = config.assume_variant
        self.telemetry = Telemetry()
        self.parser = Parser(max_payload=self.variant.max_payload)
        self.rc_enabled = rc_enabled
        self.identified = rc_enabled
        self.identifications = 0
        self.fc_identifier: str | None = None
        self.frames_sent = 0
        self.frames_received = 0
        self.error_replies = 0
        self.acks = 0
        self.dropped_oneshots = 0
        self.last_rx_s: float | None = None
        self._identifying = False
        self._unanswered_since: float | None = None
        self._oneshots: deque[tuple[bytes, int | None, str]] = deque()
        self._schedule_pos = 0
        self._replies: dict[int, tuple[int, Message | RawMessage | None]] = {}
        self._probe_sent: dict[int, float] = {}
        self._probe_last = -float("inf")
        self._probe_next = 0
        self._rtts: deque[float] = deque(maxlen=10)  # about the last 0.5 s of probes
        self.rc_listener: Callable[[float, RcCommand], None] | None = None
        """Called with (time, command) for every RC frame a batch carries (a recorder's
        hook: it runs on the writer's thread, so it must only hand the values on)."""

    # -- what to send ---------------------------------------------------------------
    def set_rc(self, rc: RcCommand) -> None:
        """Replace the streamed command.

        The ARM box of the command is what a new connection resumes with: a drone whose
        motors were cut by a disarmed frame (a touchdown on a moving deck) is not
        re-armed by a reconnection.
        """
        self.rc = rc
        self.arm_requested = rc.arm_switch

    def queue_message(self, message: Message) -> None:
        """Send ``message`` once, in the next free slot."""
        self._queue(command_frame(message, self.variant), None, _describe(message))

    def queue_request(self, cmd: int) -> int:
        """Ask once for message ``cmd``; returns the reply sequence number to wait past."""
        seq = self._replies.get(cmd, (0, None))[0]
        self._queue(encode(cmd), cmd, f"request {_name(cmd)}")
        return seq

    def _queue(self, frame: bytes, cmd: int | None, what: str) -> None:
        if len(self._oneshots) >= self.config.max_queued:
            _, _, oldest = self._oneshots.popleft()
            self.dropped_oneshots += 1
            _log.warning(
                "link %s: %d one-shot commands already queued: dropped the oldest (%s)",
                self.name,
                self.config.max_queued,
                oldest,
            )
        self._oneshots.append((frame, cmd, what))

    def drop_queued(self, why: str) -> int:
        """Forget every queued command and query (logged with ``why``); returns how many."""
        dropped = [what for _, _, what in self._oneshots]
        self._oneshots.clear()
        if dropped:
            self.dropped_oneshots += len(dropped)
            _log.warning(
                "link %s: dropped %d queued %s (%s) %s",
                self.name,
                len(dropped),
                "command" if len(dropped) == 1 else "commands",
                ", ".join(dropped),
                why,
            )
        return len(dropped)

    def begin_identify(self) -> None:
        """Hold the sticks until the flight controller answers MSP_FC_VARIANT.

        Until then a batch carries requests only (no RC frame). The reply sets the
        variant (and the parser's payload bound) and enables the RC stream.
        """
        self.rc_enabled = False
        self.identified = False
        self._identifying = True
        self._queue(encode(MspId.FC_VARIANT), int(MspId.FC_VARIANT), "request FC_VARIANT")

    def accept_unidentified(self) -> None:
        """The peer speaks MSP but will not say which firmware: stream as ``assume_variant``."""
        self._identified(self.variant)

    def _identified(self, variant: FirmwareVariant) -> None:
        self._identifying = False
        self.identified = True
        self.identifications += 1
        self.set_variant(variant)
        self.rc_enabled = self.config.stream_rc
        if self.identifications > 1 and self.landing and self.variant.is_pluto:
            # Landing was decided before the connection dropped: decide it again, fresh.
            self._queue(command_frame(SetCommand(PlutoCommand.LAND), self.variant), None, "land")

    def connection_opened(self) -> None:
        """A new connection: resume from a safe command and identify the firmware again.

        The streamed command becomes :meth:`safe_rc`; nothing queued on the old connection
        is sent.
        """
        self.parser.reset()
        self._unanswered_since = None
        self._probe_sent.clear()
        self.drop_queued("on reconnecting: never replayed to a drone that may have rebooted")
        self.rc = self.safe_rc()
        self.begin_identify()

    def safe_rc(self) -> RcCommand:
        """What to stream on a new connection or when nothing better is known.

        Disarmed after an emergency stop or when the drone was never armed; otherwise
        neutral sticks in altitude hold, or (landing a non-Pluto drone) the slow descent.
        """
        heading = self.config.heading
        disarmed = RcCommand.disarmed(alt_hold=self.config.alt_hold, heading=heading)
        if self.emergency or not self.arm_requested:
            return disarmed
        neutral = RcCommand.armed_neutral(alt_hold=True, heading=heading)
        if self.landing and not self.variant.is_pluto:
            return neutral.with_sticks(throttle=LAND_THROTTLE_US)
        return neutral

    def silence_s(self, now: float) -> float:
        """How long requests have gone unanswered, s (0 when nothing is outstanding).

        The clock starts at the first request sent after the newest valid reply.
        """
        since = self._unanswered_since
        return 0.0 if since is None else max(now - since, 0.0)

    def rc_bytes(self) -> bytes:
        """The RC frame of the current command (what a batch starts with), or b"" if held."""
        return rc_frame(self.rc) if self.rc_enabled else b""

    def reply_after(self, cmd: int, seq: int) -> tuple[bool, Message | RawMessage | None]:
        """Whether a reply to ``cmd`` newer than ``seq`` arrived, and its value (None: error)."""
        got = self._replies.get(cmd)
        if got is None or got[0] <= seq:
            return False, None
        return True, got[1]

    def batch(self, now: float) -> bytes:
        """The bytes of one writer tick: RC frame, ≤ ``oneshot_per_cycle`` queued, telemetry."""
        cfg = self.config
        parts = [rc_frame(self.rc)] if cfg.stream_rc and self.rc_enabled else []
        if parts and self.rc_listener is not None:
            self.rc_listener(now, self.rc)
        requests = 0
        for frame, cmd in self._next_oneshots(cfg.oneshot_per_cycle):
            parts.append(frame)
            if cmd is not None:
                requests += 1
        for _ in range(cfg.telemetry_per_cycle):
            cmd = int(cfg.telemetry[self._schedule_pos % len(cfg.telemetry)])
            self._schedule_pos += 1
            parts.append(encode(cmd))
            requests += 1
        if self.identified and now - self._probe_last >= _PROBE_EVERY_S:
            probe = _PROBES[self._probe_next % len(_PROBES)]
            sent = self._probe_sent.get(probe)
            if sent is None or now - sent > _LOST_AFTER_S:  # one in flight per id
                parts.append(encode(probe))
                self._probe_sent[probe] = self._probe_last = now
                self._probe_next += 1
                requests += 1
        if requests and self._unanswered_since is None:
            self._unanswered_since = now
        self.frames_sent += len(parts)
        return b"".join(parts)

    def _next_oneshots(self, n: int) -> list[tuple[bytes, int | None]]:
        """Pop up to ``n`` queued one-shots; while identifying, only the identification request.

        A take-off or a query queued on a connection whose firmware has not answered yet
        waits for the answer (or is dropped with the connection): of the queued one-shots
        only MSP_FC_VARIANT reaches a peer before it has said what it is (the telemetry
        polls go on; they only read).
        """
        if not self._identifying:
            n = min(n, len(self._oneshots))
            return [self._oneshots.popleft()[:2] for _ in range(n)]
        picked = [e for e in self._oneshots if e[1] == MspId.FC_VARIANT][:n]
        for entry in picked:
            self._oneshots.remove(entry)
        return [e[:2] for e in picked]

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
        """The transport closed: drop partial frames, outstanding requests and queued one-shots."""
        for frame in self.parser.flush():
            self._handle(frame, now)
        self._probe_sent.clear()
        self._unanswered_since = None
        self.identified = False
        self.drop_queued("with the lost connection")

    @property
    def rtt_s(self) -> float | None:
        """Median round trip of the last 10 probes (about 0.5 s of them), s."""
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
        self._unanswered_since = None
        probe_sent = self._probe_sent.pop(frame.cmd, None)
        if probe_sent is not None:
            self._rtts.append(now - probe_sent)
        count = self._replies.get(frame.cmd, (0, None))[0] + 1
        if frame.direction == "!":
            self.error_replies += 1
            self._replies[frame.cmd] = (count, None)
            if self._identifying and frame.cmd == MspId.FC_VARIANT:
                self._identified(self.variant)  # speaks MSP, will not say which firmware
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
        if self._identifying and isinstance(message, FcVariant):
            self.fc_identifier = message.identifier
            known = message.variant
            self._identified(self.variant if known is FirmwareVariant.UNKNOWN else known)
        self.telemetry = _updated(self.telemetry, message, now)

    def set_variant(self, variant: FirmwareVariant) -> None:
        """Decode replies as ``variant`` from now on, and bound the parser to its payloads."""
        self.variant = variant
        self.parser.max_payload = variant.max_payload


def _name(cmd: int) -> str:
    try:
        return MspId(cmd).name
    except ValueError:
        return str(cmd)


def _describe(message: Message) -> str:
    if isinstance(message, SetCommand):
        try:
            return PlutoCommand(message.command).name.lower().replace("_", "-")
        except ValueError:
            return f"SET_COMMAND {message.command}"
    return type(message).__name__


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
