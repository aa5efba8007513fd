"""Stopping a flight from the keyboard or a script: land first, cut the motors if need be.

* the first Ctrl-C (or SIGTERM) sets :attr:`Interrupts.stop`: every drone lands, and
  the command says so;
* a second Ctrl-C, the ``e`` key in a terminal, or ``SIGUSR1`` (``kill -USR1 PID``)
  sets :attr:`Interrupts.emergency`: every drone's motors are cut at once (disarm);
* a third Ctrl-C quits at once.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from types import FrameType
from typing import Any

__all__ = ["EMERGENCY_KEY", "Interrupts", "flight_interrupts"]

EMERGENCY_KEY = "e"
"""Pressing this key in the terminal running ``navlab fly`` is an emergency stop."""


@dataclass(frozen=True, slots=True)
class Interrupts:
    """What the user asked for: ``stop`` (land and end), ``emergency`` (cut the motors)."""

    stop: threading.Event
    emergency: threading.Event


@contextlib.contextmanager
def flight_interrupts(what: str = "landing every drone") -> Iterator[Interrupts]:
    """Install the flight signal handlers (and the ``e`` key) for the ``with`` block.

    Handlers and terminal settings are restored on exit.
    """
    irq = Interrupts(threading.Event(), threading.Event())

    def emergency(source: str) -> None:
        if irq.emergency.is_set():
            return
        irq.emergency.set()
        _say(
            f"{source}: EMERGENCY STOP: cutting the motors of every drone "
            "(they fall from where they are)"
        )

    def handler(signum: int, frame: FrameType | None) -> None:
        if signum == signal.SIGUSR1:
            emergency("SIGUSR1")
            return
        if not irq.stop.is_set():
            irq.stop.set()
            name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
            _say(f"{name}: {what} (Ctrl-C again, or {EMERGENCY_KEY!r}: cut the motors)")
            return
        if signum != signal.SIGINT:
            return
        if not irq.emergency.is_set():
            emergency("Ctrl-C")
            return
        signal.signal(signal.SIGINT, signal.default_int_handler)
        raise KeyboardInterrupt

    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1)}
    for s in previous:
        signal.signal(s, handler)
    done = threading.Event()
    keys = _KeyReader(lambda: emergency(f"key {EMERGENCY_KEY!r}"), done)
    try:
        keys.start()
        yield irq
    finally:
        done.set()
        keys.stop()
        for s, h in previous.items():
            signal.signal(s, h)


def _say(text: str) -> None:
    """Write one line to stderr directly (safe in a signal handler).

    The handler may have interrupted another write to stderr, and buffered streams are
    not reentrant.
    """
    with contextlib.suppress(OSError):
        os.write(2, f"{text}\n".encode("utf-8", "replace"))


class _KeyReader:
    """Reads single keys from a terminal on stdin (cbreak mode) and calls back on the key."""

    def __init__(self, on_key: Any, done: threading.Event) -> None:
        self.on_key = on_key
        self.done = done
        self._saved: Any = None
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        try:
            fd = sys.stdin.fileno()
        except (AttributeError, OSError, ValueError):
            return
        if not os.isatty(fd):
            return
        import termios
        import tty

        try:
            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd, termios.TCSANOW)
        except termios.error:
            self._saved = None
            return
        self._thread = threading.Thread(target=self._run, args=(fd,), daemon=True, name="keys")
        self._thread.start()

    def _run(self, fd: int) -> None:
        while not self.done.is_set():
            ready, _, _ = select.select([fd], [], [], 0.1)
            if not ready:
                continue
            try:
                key = os.read(fd, 1)
            except OSError:
                return
            if key.decode("ascii", "ignore").lower() == EMERGENCY_KEY:
                self.on_key()

    def stop(self) -> None:
        if self._thread is not None:
            self._thread.join(timeout=0.5)
        if self._saved is not None:
            import termios

            with contextlib.suppress(termios.error, OSError, ValueError):
                termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self._saved)
