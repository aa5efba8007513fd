"""Lockstep runtime pieces: drive drone links in simulated time, deterministic for a seed.

:class:`SimTimeLink` is the simulated-time twin of :class:`~navlab.msp.link.DroneLink`:
the same :class:`~navlab.msp.session.MspSession` builds the same bytes at the same
configured rate, but the clock is the world's and the transport is a
:class:`~navlab.sim.link_model.ModelledLink`. No threads.
"""

from __future__ import annotations

from navlab.msp import LinkConfig, PlutoCommand, RcCommand, Telemetry
from navlab.msp.messages import Message, SetCommand
from navlab.msp.session import MspSession
from navlab.sim.link_model import ModelledLink
from navlab.sim.world import World

__all__ = ["SimTimeLink"]


class SimTimeLink:
    """One drone's link in simulated time.

    Parameters
    ----------
    world : World
    index : int
        Drone index.
    config : LinkConfig, optional
    link : ModelledLink, optional
        Default: a link with the world's link model.
    """

    def __init__(
        self,
        world: World,
        index: int,
        config: LinkConfig | None = None,
        link: ModelledLink | None = None,
    ) -> None:
        self.world = world
        self.config = config or LinkConfig()
        self.session = MspSession(self.config, name=f"sim drone {index}")
        self.link = link or ModelledLink(world, index)
        self._period = 1.0 / self.config.rate_hz
        self._next_send = world.time_s

    @property
    def telemetry(self) -> Telemetry:
        """Latest decoded telemetry (timestamps in simulation seconds)."""
        return self.session.telemetry

    @property
    def rc(self) -> RcCommand:
        """The streamed command."""
        return self.session.rc

    def set_rc(self, rc: RcCommand) -> None:
        """Replace the streamed command."""
        self.session.set_rc(rc)

    def send(self, message: Message) -> None:
        """Queue a one-shot message."""
        self.session.queue_message(message)

    def takeoff(self) -> None:
        """ARM box on, sticks centred, take-off command (as DroneLink.takeoff)."""
        self.set_rc(RcCommand.armed_neutral(alt_hold=True, heading=self.config.heading))
        self.send(SetCommand(PlutoCommand.TAKE_OFF))

    def land(self) -> None:
        """Neutral sticks and the land command."""
        self.set_rc(RcCommand.armed_neutral(alt_hold=True, heading=self.config.heading))
        self.send(SetCommand(PlutoCommand.LAND))

    def pump(self) -> None:
        """Send what is due at the world's current time and take in arrived replies."""
        now = self.world.time_s
        while self._next_send <= now + self.world.time_tolerance_s:
            self.link.send(self.session.batch(now))
            self._next_send += self._period
        data = self.link.receive()
        if data:
            self.session.receive(data, now)

    def next_send_s(self) -> float:
        """Simulation time of the next writer tick, s."""
        return self._next_send
