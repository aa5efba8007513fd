"""The two threads of a :class:`~navlab.msp.link.DroneLink`: the writer and the reader.

The writer ticks at the RC rate: it reconnects a lost connection (backoff), declares a
silent one dead (liveness), completes the unsent rest of a batch before anything new
(frames are never torn; an unstarted batch carries the newest sticks), and on an
internal error streams the last good command. The reader parses what arrives, and only
from the current connection. Session state is touched under the link's lock; the
writer's own bookkeeping (fault counters, the last good frame, the jitter histogram) is
written by the writer alone. Either loop that fails unexpectedly is reported and
restarted; :class:`DroneLink` inherits them.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

from navlab.msp.errors import LinkUnreachableError
from navlab.msp.session import MspSession
from navlab.msp.transport import DroneAddress, Transport

if TYPE_CHECKING:
    from navlab.msp._link_config import LinkConfig

__all__ = ["FAULT_FALLBACK_S", "LinkThreads", "RcJitter"]

_log = logging.getLogger("navlab.msp.link")

FAULT_FALLBACK_S = 1.0
"""A writer fault lasting this long switches from the last good command to neutral + land."""


class RcJitter:
    """How regular the RC stream is: |interval − period| of the frames sent, as histograms.

    Fixed memory (0.25 ms bins up to 100 ms, then one overflow bin) whatever the run's
    length; one histogram for the whole run and one per ``window_s`` (their 99th
    percentiles are kept, at most ``max_windows``).
    """

    BIN_S = 0.00025
    BINS = 400

    def __init__(self, period_s: float, *, window_s: float = 60.0, max_windows: int = 1440):
        self.period_s = period_s
        self.window_s = window_s
        self.max_windows = max_windows
        self.total = [0] * (self.BINS + 1)
        self._window = [0] * (self.BINS + 1)
        self._window_start: float | None = None
        self.window_p99_s: list[float] = []
        self._last: float | None = None

    def sent(self, t_s: float) -> None:
        """An RC frame went out at ``t_s`` (s)."""
        last, self._last = self._last, t_s
        if self._window_start is None:
            self._window_start = t_s
        if last is None:
            return
        k = min(int(abs(t_s - last - self.period_s) / self.BIN_S), self.BINS)
        self.total[k] += 1
        self._window[k] += 1
        if t_s - self._window_start >= self.window_s:
            p99 = self.p99(self._window)
            if p99 is not None and len(self.window_p99_s) < self.max_windows:
                self.window_p99_s.append(p99)
            self._window = [0] * (self.BINS + 1)
            self._window_start = t_s

    def gap(self) -> None:
        """The stream paused on purpose (no connection): the next interval is not jitter."""
        self._last = None

    @classmethod
    def p99(cls, counts: list[int]) -> float | None:
        """99th percentile of a histogram, s (the upper edge of its bin; None if empty)."""
        return cls.percentile(counts, 0.99)

    @classmethod
    def percentile(cls, counts: list[int], q: float) -> float | None:
        """The ``q`` quantile (0..1) of a histogram, s (upper edge of its bin; None if empty)."""
        n = sum(counts)
        if n == 0:
            return None
        need = q * n
        seen = 0
        for k, c in enumerate(counts):
            seen += c
            if seen >= need:
                return (k + 1) * cls.BIN_S
        return (cls.BINS + 1) * cls.BIN_S


class LinkThreads:
    """Writer and reader loops over the state a :class:`DroneLink` sets up."""

    address: DroneAddress
    config: LinkConfig
    _factory: Callable[[DroneAddress, float], Transport]
    _clock: Callable[[], float]
    _lock: threading.RLock
    _changed: threading.Condition
    _stop: threading.Event
    _transport: Transport | None
    _session: MspSession
    _reconnects: int
    _dead: int
    _fault: str | None
    _faults: int
    _fault_since: float | None
    _good_rc: bytes
    _fallback: bytes
    _fallback_land: bytes
    _jitter: RcJitter

    # -- threads --------------------------------------------------------------------
    def _write_loop(self) -> None:
        self._keep_running(self._write_forever, "writer")

    def _read_loop(self) -> None:
        self._keep_running(self._read_forever, "reader")

    def _keep_running(self, body: Callable[[], None], name: str) -> None:
        """Run a thread's loop; an unexpected error is reported and the loop restarted.

        A link thread must never die quietly: the writer is what keeps commanding the drone.
        """
        while not self._stop.is_set():
            try:
                body()
                return
            except Exception as err:
                self._faults += 1
                self._fault = f"{name}: {type(err).__name__}: {err}"
                _log.exception("link %s: %s thread failed; restarting it", self.address, name)
                self._stop.wait(0.02)

    def _write_forever(self) -> None:
        cfg = self.config
        period = 1.0 / cfg.rate_hz
        next_tick = self._clock()
        backoff = cfg.backoff_initial_s
        pending = b""  # the unsent rest of the current batch
        pending_since = 0.0
        fresh = False  # nothing of ``pending`` sent yet: its RC frame may be replaced
        rc_len = 0
        while not self._stop.is_set():
            transport = self._current()
            if transport is None:
                pending = b""
                self._jitter.gap()
                if not cfg.reconnect:
                    self._stop.wait(period)
                    continue
                if self._try_reconnect():
                    backoff = cfg.backoff_initial_s
                    next_tick = self._clock()
                else:
                    self._stop.wait(backoff)
                    backoff = min(2.0 * backoff, cfg.backoff_max_s)
                continue
            now = self._clock()
            try:
                with self._lock:
                    up_before = self._session.identifications > 0
                    silent = self._session.silence_s(now)
                if up_before and silent > cfg.liveness_timeout_s:
                    self._lost(transport, f"no reply for {silent:.2f} s", dead=True)
                    continue
                if pending and fresh and rc_len:
                    with self._lock:
                        newest = self._session.rc_bytes()
                    if len(newest) == rc_len:
                        pending = newest + pending[rc_len:]
                if not pending:
                    pending, rc_len = self._next_batch(now)
                    pending_since, fresh = now, True
                sent = transport.send(pending)
                if sent:
                    if fresh and rc_len:
                        self._jitter.sent(now)
                    pending = pending[sent:]
                    fresh = False
                if pending and now - pending_since > cfg.write_timeout_s:
                    self._lost(
                        transport,
                        f"the connection took no data for {now - pending_since:.2f} s",
                        dead=True,
                    )
                    continue
            except OSError as err:
                self._lost(transport, str(err) or type(err).__name__)
                continue
            next_tick += period
            delay = next_tick - self._clock()
            if delay < -period:  # fell behind (suspended?): do not burst to catch up
                next_tick = self._clock()
                delay = 0.0
            self._stop.wait(max(delay, 0.0))

    def _next_batch(self, now: float) -> tuple[bytes, int]:
        """The bytes of this tick and the length of the RC frame they start with (0: none).

        An internal error streams the last good command instead (and reports the
        fault); after ``FAULT_FALLBACK_S`` of errors, neutral sticks in altitude hold
        and (Pluto) the land command, both encoded when the link was made.
        """
        try:
            with self._lock:
                if not self._session.rc_enabled:
                    self._good_rc = b""  # never the sticks of a previous connection
                data = self._session.batch(now)
                rc = self._session.rc_bytes() if self.config.stream_rc else b""
        except Exception as err:  # a bug must never stop the stream: report it, keep streaming
            return self._faulty_batch(now, err)
        if self._fault_since is not None:
            _log.warning("link %s: writer recovered from %s", self.address, self._fault)
            self._fault_since = None
        if rc and data.startswith(rc):
            self._good_rc = rc
            return data, len(rc)
        return data, 0

    def _faulty_batch(self, now: float, err: Exception) -> tuple[bytes, int]:
        text = f"{type(err).__name__}: {err}"
        self._faults += 1
        if self._fault_since is None:
            self._fault_since = now
        if text != self._fault:
            _log.error("link %s: writer failed to build a batch", self.address, exc_info=err)
            self._fault = text
        if not self._good_rc:
            return b"", 0
        if now - self._fault_since > FAULT_FALLBACK_S:
            land = (
                self._fallback_land
                if self._session.variant.is_pluto and self._faults % 45 == 1
                else b""
            )
            return self._fallback + land, len(self._fallback)
        return self._good_rc, len(self._good_rc)

    def _try_reconnect(self) -> bool:
        try:
            transport = self._factory(self.address, self.config.connect_timeout_s)
        except LinkUnreachableError as err:
            _log.debug("reconnect to %s failed: %s", self.address, err)
            return False
        with self._lock:
            if self._stop.is_set():
                transport.close()
                return False
            self._transport = transport
            self._reconnects += 1
            self._session.connection_opened()
            self._good_rc = b""
            self._changed.notify_all()
        _log.info("link %s: reconnected; identifying the firmware before any stick", self.address)
        return True

    def _current(self) -> Transport | None:
        with self._lock:
            return self._transport

    def _lost(self, transport: Transport, why: str, *, dead: bool = False) -> None:
        """Drop ``transport``: reset it (nothing queued in it is delivered later)."""
        with self._lock:
            if self._transport is not transport:
                return
            self._transport = None
            if dead:
                self._dead += 1
            try:
                self._session.connection_lost(self._clock())
            finally:
                self._changed.notify_all()
                transport.abort()
        if not self._stop.is_set():
            state = "dead" if dead else "lost"
            _log.warning("link %s %s (%s): reset, reconnecting", self.address, state, why)

    def _read_forever(self) -> None:
        timeout = self.config.read_timeout_s
        while not self._stop.is_set():
            transport = self._current()
            if transport is None:
                with self._lock:
                    self._changed.wait(0.05)
                continue
            try:
                data = transport.recv(timeout)
            except OSError as err:
                self._lost(transport, str(err) or type(err).__name__)
                continue
            if not data:
                continue
            with self._lock:
                if self._transport is not transport:
                    continue  # bytes of a connection already replaced: never parsed
                before = self._session.identifications
                self._session.receive(data, self._clock())
                back = self._session.identifications > before > 0
                self._changed.notify_all()
            if back:
                _log.info("link %s: back (%s)", self.address, self._session.variant.name)
