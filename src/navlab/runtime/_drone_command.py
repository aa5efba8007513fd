"""Between the pipeline and each drone: its controller, its command and its link.

:class:`DroneController` (what the pipeline needs of a controller), :class:`DroneCommand`
(what a runner must do with a drone's link after a frame), :class:`CommandLink` (what a
runner's link offers) and :func:`deliver` (hand the one to the other).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from numpy.typing import ArrayLike

from navlab.control import ControlOutput
from navlab.missions import Action
from navlab.msp import RcCommand

__all__ = ["CommandLink", "DroneCommand", "DroneController", "deliver"]


class DroneController(Protocol):
    """What the pipeline needs of a drone's controller.

    :class:`~navlab.control.PositionController` is one; the auto-tuner's relay
    experiment is another.
    """

    def update(
        self,
        setpoint_m: ArrayLike,
        position_m: ArrayLike,
        velocity_m_s: ArrayLike,
        yaw_rad: float,
        t_s: float,
        *,
        feedforward_velocity_m_s: ArrayLike | None = None,
    ) -> ControlOutput:
        """One control step toward ``setpoint_m`` (world frame, m) at time ``t_s``.

        ``feedforward_velocity_m_s`` is the setpoint's own velocity (m/s), when it moves.
        """
        ...

    def reset(self, t_s: float | None = None) -> None:
        """Forget the loop state (bumpless restart at ``t_s``)."""
        ...

    def neutral(self) -> RcCommand:
        """Armed, centred sticks, altitude hold."""
        ...


@dataclass(frozen=True, slots=True)
class DroneCommand:
    """What the runner must do with one drone's link after a frame.

    Attributes
    ----------
    action : Action
        TAKEOFF and LAND are sent once (on the frame they first appear); the others
        mean "stream ``rc``".
    rc : RcCommand
        The command to stream.
    """

    action: Action
    rc: RcCommand


class CommandLink(Protocol):
    """What a runner's link offers (:class:`~navlab.msp.DroneLink`, ``SimTimeLink``)."""

    def takeoff(self) -> object:
        """Send the take-off sequence."""
        ...

    def land(self) -> object:
        """Send the land sequence."""
        ...

    def set_rc(self, rc: RcCommand) -> object:
        """Replace the streamed command."""
        ...


def deliver(link: CommandLink, command: DroneCommand) -> None:
    """Hand one drone's command to its link: take-off and land once, otherwise stream ``rc``."""
    if command.action == Action.TAKEOFF:
        link.takeoff()
    elif command.action == Action.LAND:
        link.land()
    else:
        link.set_rc(command.rc)
