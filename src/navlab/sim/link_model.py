"""The Wi-Fi link in simulated time: MSP bytes through a latency/jitter/loss model.

:class:`ModelledLink` connects a client (anything that produces and consumes MSP
bytes, e.g. an :class:`~navlab.msp.session.MspSession`) to one virtual Pluto of a
:class:`~navlab.sim.world.World`, in memory. Every frame the client sends is parsed
by the real codec, lost with ``drop_probability`` or delivered after
``latency ± jitter``, in order, at the exact physics step of its arrival; the
firmware's replies come back the same way. A lost RC frame simply leaves the
previous one in force, as on the drone.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from navlab.msp.parser import Parser
from navlab.sim.params import LinkModelParams
from navlab.sim.virtual_pluto import PlutoIdentity, VirtualPluto
from navlab.sim.world import World

__all__ = ["LinkStats", "ModelledLink"]


@dataclass(frozen=True, slots=True)
class LinkStats:
    """Counters of a modelled link (frames)."""

    sent: int
    lost_up: int
    delivered: int
    replies: int
    lost_down: int


class ModelledLink:
    """In-memory MSP between a client and drone ``index`` of ``world``.

    Parameters
    ----------
    world : World
    index : int
        Which drone.
    params : LinkModelParams, optional
        Latency, jitter, loss (default: the world's ``params.link``).
    rng : numpy.random.Generator, optional
        Default: the world's link generator.
    identity : PlutoIdentity, optional
        What the virtual Pluto reports.
    """

    def __init__(
        self,
        world: World,
        index: int,
        params: LinkModelParams | None = None,
        *,
        rng: np.random.Generator | None = None,
        identity: PlutoIdentity | None = None,
    ) -> None:
        self.world = world
        self.index = index
        self.params = params or world.params.link
        self.rng = rng if rng is not None else world.link_rng
        self.pluto = VirtualPluto(world, index, identity)
        self._up = Parser(max_payload=255)
        self._down = Parser(max_payload=4096)
        self._last_up = -np.inf
        self._last_down = -np.inf
        self._inbox: list[tuple[float, bytes]] = []
        self._sent = self._lost_up = self._delivered = self._replies = self._lost_down = 0

    def _delay(self, last: float) -> float | None:
        p = self.params
        if p.drop_probability > 0.0 and self.rng.random() < p.drop_probability:
            return None
        jitter = self.rng.uniform(-p.jitter_s, p.jitter_s) if p.jitter_s > 0.0 else 0.0
        return max(last, self.world.time_s + max(p.latency_s + jitter, 0.0))

    def send(self, data: bytes) -> None:
        """Client → drone: bytes sent now (simulation time)."""
        for frame in self._up.feed(data):
            self._sent += 1
            at = self._delay(self._last_up)
            if at is None:
                self._lost_up += 1
                continue
            self._last_up = at
            raw = frame.encode()
            self.world.schedule(at, partial(self._arrive, raw))

    def _arrive(self, raw: bytes) -> None:
        self._delivered += 1
        reply = self.pluto.handle(raw)
        if not reply:
            return
        for frame in self._down.feed(reply):
            self._replies += 1
            at = self._delay(self._last_down)
            if at is None:
                self._lost_down += 1
                continue
            self._last_down = at
            self._inbox.append((at, frame.encode()))

    def receive(self) -> bytes:
        """Drone → client: the reply bytes that have arrived by now."""
        now = self.world.time_s
        due = [data for at, data in self._inbox if at <= now + 1e-12]
        if due:
            self._inbox = [(at, data) for at, data in self._inbox if at > now + 1e-12]
        return b"".join(due)

    @property
    def stats(self) -> LinkStats:
        """Frame counters."""
        return LinkStats(self._sent, self._lost_up, self._delivered, self._replies, self._lost_down)
