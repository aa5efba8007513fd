"""``navlab demo link``: the link layer end to end, against in-process virtual Plutos.

Starts N virtual drones on loopback TCP ports, opens one :class:`DroneLink` per drone,
takes them all off, gives each its own stick command, reads telemetry back, and lands
them by closing the links. Reports per drone whether it armed, how high it climbed,
how far it moved under its command, and the link counters.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from navlab.errors import InputError
from navlab.msp import DroneLink, LinkConfig
from navlab.sim import Fleet, PlutoServer
from navlab.sim.fleet import grid_positions

__all__ = ["DroneLinkReport", "LinkDemoResult", "run_link_demo"]


@dataclass(frozen=True, slots=True)
class DroneLinkReport:
    """One drone's part of the link demo."""

    port: int
    armed: bool
    max_altitude_m: float
    moved_m: float
    commanded_pitch_us: int
    landed: bool
    frames_sent: int
    frames_received: int
    bad_frames: int
    rtt_ms: float | None


@dataclass(frozen=True, slots=True)
class LinkDemoResult:
    """The link demo's outcome; ``ok`` if every drone armed, flew its command and landed."""

    drones: tuple[DroneLinkReport, ...]
    seconds: float

    @property
    def ok(self) -> bool:
        """Every drone armed, climbed, moved and came down disarmed."""
        return all(
            d.armed and d.landed and d.max_altitude_m > 0.5 and d.moved_m > 0.1 for d in self.drones
        )

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"ok": self.ok, "seconds": self.seconds, "drones": [asdict(d) for d in self.drones]}


def run_link_demo(
    n: int = 3,
    *,
    hover_s: float = 2.0,
    progress: Callable[[str], None] | None = None,
) -> LinkDemoResult:
    """Fly ``n`` virtual drones over real TCP links and report what happened.

    Raises
    ------
    InputError
        If ``n`` is outside 1..20.
    """
    if not 1 <= n <= 20:
        raise InputError(f"--drones must be within 1..20 for the link demo, got {n}")
    say = progress or (lambda _msg: None)
    start = time.monotonic()
    fleet = Fleet(grid_positions(n, spacing_m=1.0))
    config = LinkConfig(land_timeout_s=8.0)
    with PlutoServer(fleet, base_port=0) as server, ExitStack() as stack:
        say(f"serving {n} virtual Plutos on 127.0.0.1:{server.ports}")
        links = [
            stack.enter_context(DroneLink(f"127.0.0.1:{port}", config)) for port in server.ports
        ]
        say("taking off")
        armed = [link.takeoff(wait=True, timeout_s=3.0) for link in links]
        for link in links:
            link.wait_for(lambda t: (t.altitude_m or 0.0) > 1.0, 5.0)
        with server.lock:
            before = fleet.pos.copy()
        pitches = [1500 + 40 * (i % 3 + 1) for i in range(n)]
        for link, pitch in zip(links, pitches, strict=True):
            link.set_rc(pitch=pitch)
        say("flying each drone forward on its own stick")
        max_alt = [0.0] * n
        t_end = time.monotonic() + hover_s
        while time.monotonic() < t_end:
            for i, link in enumerate(links):
                max_alt[i] = max(max_alt[i], link.telemetry.altitude_m or 0.0)
            time.sleep(0.05)
        for link in links:
            link.set_rc(pitch=1500)
        with server.lock:
            moved = np.linalg.norm(fleet.pos[:, :2] - before[:, :2], axis=1)
        say("landing")
        for link in links:
            link.land()
        landed = [
            link.wait_for(lambda t: t.armed is False, config.land_timeout_s) for link in links
        ]
        reports = []
        for i, link in enumerate(links):
            h = link.health
            reports.append(
                DroneLinkReport(
                    port=server.ports[i],
                    armed=armed[i],
                    max_altitude_m=round(max_alt[i], 3),
                    moved_m=round(float(moved[i]), 3),
                    commanded_pitch_us=pitches[i],
                    landed=landed[i],
                    frames_sent=h.frames_sent,
                    frames_received=h.frames_received,
                    bad_frames=h.bad_frames,
                    rtt_ms=None if h.rtt_s is None else round(h.rtt_s * 1e3, 3),
                )
            )
    return LinkDemoResult(tuple(reports), round(time.monotonic() - start, 2))
