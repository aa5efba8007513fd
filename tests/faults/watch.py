"""Watch a link's telemetry arrive: the receive times of its attitude samples."""

from __future__ import annotations

import itertools
import threading
import time
from types import TracebackType
from typing import Self

from navlab.msp import DroneLink

__all__ = ["AttitudeTimes"]


class AttitudeTimes:
    """A thread that records each new attitude sample's receive time (s) while in a ``with``.

    Parameters
    ----------
    link : DroneLink
    poll_s : float
        How often the telemetry is looked at, s.
    """

    def __init__(self, link: DroneLink, *, poll_s: float = 0.002) -> None:
        self.link = link
        self.poll_s = poll_s
        self.times: list[float] = []
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        last = None
        while not self._done.is_set():
            att = self.link.telemetry.attitude
            if att is not None and att.t_s != last:
                last = att.t_s
                self.times.append(att.t_s)
            time.sleep(self.poll_s)

    def __enter__(self) -> Self:
        self._thread.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._done.set()
        self._thread.join()

    def gaps(
        self, *, after_s: float = -float("inf"), before_s: float = float("inf")
    ) -> list[float]:
        """Intervals between consecutive samples received within (after_s, before_s), s."""
        t = [x for x in self.times if after_s <= x < before_s]
        return [b - a for a, b in itertools.pairwise(t)]
