"""DroneLink: one drone over MSP v1, with a fixed-rate RC stream and telemetry.

The layering follows cflib: a transport chosen by the address
(:mod:`navlab.msp.transport`), one reader thread that parses replies into
:class:`~navlab.msp.telemetry.Telemetry`, and one writer thread that, at a fixed
rate (45 Hz by default), sends the latest :class:`~navlab.msp.rc.RcCommand`,
at most one queued command and a round-robin share of telemetry requests, so the
firmware's ceiling of one MSP command per 3.5 ms loop (≈ 285/s) is never
approached. Control code only replaces the latest command; it never blocks on
the network.

Safety:

* No stick command is sent before the flight controller has answered
  MSP_FC_VARIANT, so a peer that does not speak MSP never receives RC.
* The stream starts with a disarmed frame and never stops while the link is open.
* **Liveness**: Wi-Fi fails by going silent, not by resetting. When requests stay
  unanswered beyond ``liveness_timeout_s`` (0.5 s) the connection is declared dead
  and reset (``SO_LINGER`` 0), so the RC frames queued in it are discarded instead
  of reaching the drone in a burst when the path returns. The writer reconnects with
  backoff, identifies the firmware again and resumes from a safe command (armed
  neutral in altitude hold, or disarmed); queued one-shots (take-off, land) are
  dropped with a log line, never replayed (one already in the unsent rest of a batch
  dies with its connection); a landing decided before the loss is decided again.
* The writer never blocks on the socket and never tears a frame (the unsent rest of
  a batch is completed first, and a batch not started yet carries the newest
  sticks). On an internal error it streams the last good command and reports the
  fault (:attr:`LinkHealth.fault`); if the error persists for a second it streams
  neutral sticks in altitude hold and, on a Pluto, the land command.
* :meth:`DroneLink.close` (and leaving a ``with`` block, also by an exception)
  sends neutral sticks, lands, waits for the drone to disarm, streams disarm frames
  and only then closes the socket.

Every link owns its own parser, buffers and state; any number of links can run
in one process.

:class:`LinkConfig` (and :data:`FC_COMMANDS_PER_S`) lives in ``_link_config``, re-exported
from this module.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from functools import partial
from types import TracebackType
from typing import Self

from navlab.msp._link_config import FC_COMMANDS_PER_S as FC_COMMANDS_PER_S  # noqa: PLC0414 (re-export)
from navlab.msp._link_config import LinkConfig
from navlab.msp._link_threads import LinkThreads, RcJitter
from navlab.msp.errors import LinkError, LinkUnreachableError
from navlab.msp.ids import MspId, PlutoCommand
from navlab.msp.messages import (
    ApiVersion,
    Message,
    RawMessage,
    SetCommand,
    command_frame,
    rc_frame,
)
from navlab.msp.rc import RcCommand
from navlab.msp.session import LAND_THROTTLE_US, MspSession
from navlab.msp.telemetry import LinkHealth, Telemetry
from navlab.msp.transport import DroneAddress, TcpTransport, Transport, parse_address
from navlab.msp.variants import FirmwareVariant

__all__ = ["DroneLink", "LinkConfig", "TransportFactory"]

_log = logging.getLogger(__name__)

TransportFactory = Callable[[DroneAddress, float], Transport]
"""Opens a transport to an address within a timeout (s); raises LinkUnreachableError."""


def _tcp_factory(address: DroneAddress, timeout_s: float, *, config: LinkConfig) -> Transport:
    return TcpTransport.connect(
        address,
        timeout_s,
        send_buffer_bytes=config.send_buffer_bytes,
        user_timeout_s=config.user_timeout_s,
    )


class DroneLink(LinkThreads):
    """A link to one drone: connect, stream RC, read telemetry, land safely on close.

    Parameters
    ----------
    address : str or DroneAddress
        ``tcp://host:port``, ``host:port`` or ``host`` (port 23).
    config : LinkConfig, optional
    transport_factory : callable, optional
        Opens the transport (default: TCP).
    initial_rc : RcCommand, optional
        First command streamed (default: disarmed). Use an armed-neutral frame to take
        over a drone that is already flying without disarming it.
    clock : callable, optional
        Monotonic time source, s.

    Examples
    --------
    >>> with DroneLink("127.0.0.1:2323") as link:  # doctest: +SKIP
    ...     link.takeoff()
    ...     link.set_rc(pitch=1550)
    """

    def __init__(
        self,
        address: str | DroneAddress,
        config: LinkConfig | None = None,
        *,
        transport_factory: TransportFactory | None = None,
        initial_rc: RcCommand | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.address = address if isinstance(address, DroneAddress) else parse_address(address)
        self.config = config or LinkConfig()
        self._factory = transport_factory or partial(_tcp_factory, config=self.config)
        self._clock = clock
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._emergency = threading.Event()
        self._transport: Transport | None = None
        self._session = MspSession(
            self.config, initial_rc, name=str(self.address), rc_enabled=False
        )
        self._reconnects = 0
        self._dead = 0
        self._fault: str | None = None
        self._faults = 0
        self._fault_since: float | None = None
        self._good_rc = b""
        neutral = RcCommand.armed_neutral(alt_hold=True, heading=self.config.heading)
        self._fallback = rc_frame(neutral)
        self._fallback_land = command_frame(SetCommand(PlutoCommand.LAND))
        self._jitter = RcJitter(1.0 / self.config.rate_hz)
        self._opened = False
        self._closed = False
        self._writer: threading.Thread | None = None
        self._reader: threading.Thread | None = None
        self.fc_variant: str | None = None
        self.api_version: ApiVersion | None = None

    # -- lifecycle ------------------------------------------------------------------
    def open(self) -> Self:
        """Connect, start streaming (disarmed frames by default) and identify the firmware.

        Raises
        ------
        LinkUnreachableError
            Refused, unreachable, timed out, or the peer does not answer MSP.
        """
        if self._opened:
            return self
        transport = self._factory(self.address, self.config.connect_timeout_s)
        with self._lock:
            self._transport = transport
            self._opened = True
            self._session.begin_identify()
        self._writer = threading.Thread(
            target=self._write_loop, name=f"msp-writer {self.address}", daemon=True
        )
        self._reader = threading.Thread(
            target=self._read_loop, name=f"msp-reader {self.address}", daemon=True
        )
        self._reader.start()
        self._writer.start()
        try:
            self._identify()
        except BaseException:
            self._shutdown()
            raise
        return self

    def __enter__(self) -> Self:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is not None:
            _log.warning("leaving link to %s on %s: landing", self.address, exc_type.__name__)
        self.close()

    def close(self, *, land: bool = True) -> None:
        """Bring the drone down safely, then close the connection.

        With ``land`` (the default) an armed drone gets neutral sticks and the land
        command, and the link waits (up to ``land_timeout_s``) until it reports
        disarmed. Then disarm frames are streamed for ``disarm_hold_s`` before the
        socket closes. A read-only monitor just closes. Idempotent.
        """
        if not self._opened or self._closed:
            return
        if not self.config.stream_rc:
            self._shutdown()
            return
        try:
            if land and not self._emergency.is_set() and self.connected and self._maybe_armed():
                self._land_and_wait(self.config.land_timeout_s)
            self.set_rc(self._disarmed())
            self._stop.wait(self.config.disarm_hold_s)
        finally:
            self._shutdown()

    def emergency_stop(self) -> None:
        """Cut the motors now: disarm frames from the next writer tick, nothing queued sent.

        Safe to call from any thread (a signal handler, a key reader). A landing in
        progress is abandoned (:meth:`wait_for` returns at once) and :meth:`close` no
        longer lands; the drone falls from where it is.
        """
        if not self.config.stream_rc or self._emergency.is_set():
            return
        with self._lock:
            session = self._session
            session.landing = False
            session.emergency = True
            session.arm_requested = False
            session.drop_queued("by the emergency stop")
            session.set_rc(self._disarmed())
            self._fallback = rc_frame(self._disarmed())  # even a writer fault now disarms
            self._fallback_land = b""
            self._good_rc = self._fallback
            self._emergency.set()
            self._changed.notify_all()
        _log.warning("link %s: EMERGENCY STOP: motors cut (disarm)", self.address)

    @property
    def emergency(self) -> bool:
        """:meth:`emergency_stop` was called."""
        return self._emergency.is_set()

    def _shutdown(self) -> None:
        self._closed = True
        self._stop.set()
        for thread in (self._writer, self._reader):
            if thread is not None and thread is not threading.current_thread():
                thread.join(timeout=2.0)
        with self._lock:
            if self._transport is not None:
                self._transport.close()
                self._transport = None
            self._changed.notify_all()

    # -- identity -------------------------------------------------------------------
    def _identify(self) -> None:
        timeout = self.config.identify_timeout_s
        deadline = self._clock() + timeout
        with self._lock:
            session = self._session
            while not session.identified and not self._stop.is_set():
                remaining = deadline - self._clock()
                if remaining <= 0:
                    break
                self._changed.wait(min(remaining, 0.05))
            if not session.identified:
                if session.last_rx_s is None:
                    raise LinkUnreachableError(
                        f"{self.address} accepted the connection but sent no MSP reply within "
                        f"{timeout:g} s: is it a flight controller speaking MSP v1? "
                        "(no stick command was sent)"
                    )
                session.accept_unidentified()
            self.fc_variant = session.fc_identifier
        api = self._request(MspId.API_VERSION, timeout)
        if isinstance(api, ApiVersion):
            self.api_version = api
        _log.info("link %s: firmware %s (%s)", self.address, self.fc_variant, self.variant.name)

    @property
    def variant(self) -> FirmwareVariant:
        """The firmware family, as identified at connection (or ``assume_variant``)."""
        return self._session.variant

    def set_rc_listener(self, listener: Callable[[float, RcCommand], None] | None) -> None:
        """Call ``listener(t, rc)`` for every RC frame the writer sends (``t``: monotonic, s).

        It runs on the writer's thread at the stream rate: it must only hand the values
        on (a recorder's queue), never block.
        """
        with self._lock:
            self._session.rc_listener = listener

    # -- commands -------------------------------------------------------------------
    def _disarmed(self) -> RcCommand:
        return RcCommand.disarmed(alt_hold=self.config.alt_hold, heading=self.config.heading)

    @property
    def rc(self) -> RcCommand:
        """The command currently streamed."""
        with self._lock:
            return self._session.rc

    def set_rc(
        self,
        rc: RcCommand | None = None,
        *,
        roll: int | None = None,
        pitch: int | None = None,
        throttle: int | None = None,
        yaw: int | None = None,
    ) -> RcCommand:
        """Replace the streamed command (whole, or just the given sticks); returns it."""
        self._require_stream()
        with self._lock:
            base = self._session.rc if rc is None else rc
            new = base.with_sticks(roll=roll, pitch=pitch, throttle=throttle, yaw=yaw)
            if self._emergency.is_set() and new.arm_switch:
                return self._session.rc  # after an emergency stop nothing re-arms the drone
            self._session.set_rc(new)
            return new

    def _require_stream(self) -> None:
        if not self.config.stream_rc:
            raise LinkError(f"link to {self.address} is a read-only monitor (stream_rc=False)")

    def send(self, message: Message) -> None:
        """Queue one message (sent once, in the next free writer slot; none after an emergency)."""
        self._require_stream()
        with self._lock:
            if self._emergency.is_set() and isinstance(message, SetCommand):
                return
            self._session.queue_message(message)

    def query(self, cmd: MspId | int, timeout_s: float = 1.0) -> Message | RawMessage:
        """Request one message and wait for its reply.

        Raises
        ------
        LinkError
            No reply within ``timeout_s``, or the firmware answered with an error.
        """
        reply = self._request(int(cmd), timeout_s)
        if reply is None:
            raise LinkError(
                f"{self.address} gave no valid reply to MSP {cmd} within {timeout_s:g} s"
            )
        return reply

    def _request(self, cmd: int, timeout_s: float) -> Message | RawMessage | None:
        with self._lock:
            seq = self._session.queue_request(cmd)
            deadline = self._clock() + timeout_s
            while not self._stop.is_set():
                done, value = self._session.reply_after(cmd, seq)
                if done:
                    return value
                remaining = deadline - self._clock()
                if remaining <= 0:
                    return None
                self._changed.wait(min(remaining, 0.05))
        return None

    def arm(self, *, wait: bool = True, timeout_s: float = 2.0) -> bool:
        """Arm by switch: ARM box on with throttle low. Returns whether STATUS confirms it."""
        with self._lock:
            self._session.landing = False
        self.set_rc(RcCommand.arming(alt_hold=self.config.alt_hold, heading=self.config.heading))
        return not wait or self.wait_for(lambda t: t.armed is True, timeout_s)

    def disarm(self, *, wait: bool = True, timeout_s: float = 2.0) -> bool:
        """ARM box off (the firmware disarms at once). Returns whether STATUS confirms it."""
        self.set_rc(self._disarmed())
        ok = not wait or self.wait_for(lambda t: t.armed is False, timeout_s)
        if ok:
            with self._lock:
                self._session.arm_requested = False
        return ok

    def takeoff(self, *, wait: bool = False, timeout_s: float = 5.0) -> bool:
        """Pluto take-off: ARM box on, sticks centred, MSP_SET_COMMAND take-off (sent once).

        The firmware arms itself and climbs about 1.2 m, then holds altitude.
        Returns whether the drone reports armed (immediately True unless ``wait``).

        Raises
        ------
        LinkError
            The firmware is not Pluto's (it has no take-off command).
        """
        if not self.variant.is_pluto:
            raise LinkError(
                f"{self.address} runs {self.variant.name}, which has no take-off command; "
                "arm() and raise the throttle instead"
            )
        with self._lock:
            self._session.landing = False
        self.set_rc(RcCommand.armed_neutral(alt_hold=True, heading=self.config.heading))
        self.send(SetCommand(PlutoCommand.TAKE_OFF))
        return not wait or self.wait_for(lambda t: t.armed is True, timeout_s)

    def land(self, *, wait: bool = False, timeout_s: float | None = None) -> bool:
        """Land: neutral sticks and the land command (Pluto) or a slow descent (others).

        With ``wait``, block until the drone reports disarmed (or ``timeout_s``,
        default ``land_timeout_s``) and return whether it did.
        """
        timeout = self.config.land_timeout_s if timeout_s is None else timeout_s
        if wait:
            return self._land_and_wait(timeout)
        self._start_landing()
        return True

    def _start_landing(self) -> None:
        neutral = RcCommand.armed_neutral(alt_hold=True, heading=self.config.heading)
        with self._lock:
            self._session.landing = True
        if self.variant.is_pluto:
            self.set_rc(neutral)
            self.send(SetCommand(PlutoCommand.LAND))
        else:
            self.set_rc(neutral.with_sticks(throttle=LAND_THROTTLE_US))

    def _land_and_wait(self, timeout_s: float) -> bool:
        start = self._clock()
        self._start_landing()

        def down(t: Telemetry) -> bool:
            st = t.status
            return st is not None and st.t_s > start and not st.value.armed

        landed = self.wait_for(down, timeout_s)
        if not landed:
            _log.warning(
                "drone at %s did not report disarmed within %.1f s of landing",
                self.address,
                timeout_s,
            )
        return landed

    def _maybe_armed(self) -> bool:
        with self._lock:
            return self._session.arm_requested or self._session.telemetry.armed is True

    # -- state ----------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        """A connection is open and its firmware has identified itself."""
        with self._lock:
            return self._transport is not None and self._session.identified

    @property
    def telemetry(self) -> Telemetry:
        """The latest telemetry (a consistent snapshot)."""
        with self._lock:
            return self._session.telemetry

    def wait_for(self, predicate: Callable[[Telemetry], bool], timeout_s: float) -> bool:
        """Block until ``predicate(telemetry)`` holds or ``timeout_s`` passes."""
        deadline = self._clock() + timeout_s
        with self._lock:
            while True:
                if predicate(self._session.telemetry):
                    return True
                remaining = deadline - self._clock()
                if remaining <= 0 or self._stop.is_set() or self._emergency.is_set():
                    return False
                self._changed.wait(min(remaining, 0.05))

    @property
    def health(self) -> LinkHealth:
        """Connection state and counters."""
        with self._lock:
            s = self._session
            last = s.last_rx_s
            return LinkHealth(
                connected=self._transport is not None and s.identified,
                variant=s.variant,
                last_reply_age_s=None if last is None else self._clock() - last,
                frames_sent=s.frames_sent,
                frames_received=s.frames_received,
                bad_frames=s.bad_frames,
                acks=s.acks,
                rtt_s=s.rtt_s,
                reconnects=self._reconnects,
                rc_rate_hz=self.config.rate_hz,
                silence_s=s.silence_s(self._clock()),
                dead_connections=self._dead,
                dropped_commands=s.dropped_oneshots,
                fault=self._fault,
                faults=self._faults,
                rc_jitter_p99_s=RcJitter.p99(self._jitter.total),
                rc_jitter_p95_s=RcJitter.percentile(self._jitter.total, 0.95),
                rc_jitter_p99_per_window_s=tuple(self._jitter.window_p99_s),
            )
