"""One-drone operations behind ``navlab drone status|arm|disarm|takeoff|land``."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from navlab.msp import (
    DroneLink,
    LinkConfig,
    LinkError,
    MspId,
    RcCommand,
)
from navlab.msp.messages import BoardInfo, FcVersion, Status

__all__ = [
    "DroneStatus",
    "disarm_drone",
    "drone_status",
    "hold_armed",
    "land_drone",
    "takeoff_and_hover",
]


@dataclass(frozen=True, slots=True)
class DroneStatus:
    """What ``navlab drone status`` reports (SI units)."""

    address: str
    fc_variant: str | None
    variant: str
    api_version: str | None
    fc_version: str | None
    board: str | None
    armed: bool | None
    modes: dict[str, bool | None]
    battery_v: float | None
    roll_rad: float | None
    pitch_rad: float | None
    heading_rad: float | None
    altitude_m: float | None
    vario_m_s: float | None
    rtt_ms: float | None

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (field names are a contract)."""
        return asdict(self)


def _optional_query(link: DroneLink, cmd: MspId, timeout_s: float) -> object | None:
    try:
        return link.query(cmd, timeout_s)
    except LinkError:
        return None


def drone_status(address: str, *, timeout_s: float = 2.0) -> DroneStatus:
    """Read a drone's identity and state without commanding it (no RC is sent).

    Raises
    ------
    LinkUnreachableError
        Unreachable, refused, or not speaking MSP (an InputError: exit code 2).
    """
    config = LinkConfig(
        stream_rc=False, connect_timeout_s=timeout_s, identify_timeout_s=timeout_s, reconnect=False
    )
    with DroneLink(address, config) as link:
        version = _optional_query(link, MspId.FC_VERSION, timeout_s)
        board = _optional_query(link, MspId.BOARD_INFO, timeout_s)
        status = _optional_query(link, MspId.STATUS, timeout_s)
        for cmd in (MspId.ATTITUDE, MspId.ALTITUDE, MspId.ANALOG):
            _optional_query(link, cmd, timeout_s)
        tel = link.telemetry
        health = link.health
        modes: dict[str, bool | None] = {}
        if isinstance(status, Status):
            modes = {
                "angle": status.angle_mode,
                "alt_hold": status.alt_hold,
                "mag_hold": status.mag_hold,
                "headfree": status.headfree,
            }
        att = tel.attitude.value if tel.attitude else None
        alt = tel.altitude.value if tel.altitude else None
        api = link.api_version
        return DroneStatus(
            address=str(link.address),
            fc_variant=link.fc_variant,
            variant=link.variant.name.lower(),
            api_version=None if api is None else f"{api.major}.{api.minor}",
            fc_version=str(version) if isinstance(version, FcVersion) else None,
            board=board.identifier if isinstance(board, BoardInfo) else None,
            armed=status.armed if isinstance(status, Status) else None,
            modes=modes,
            battery_v=tel.battery_v,
            roll_rad=None if att is None else att.roll_rad,
            pitch_rad=None if att is None else att.pitch_rad,
            heading_rad=None if att is None else att.heading_rad,
            altitude_m=None if alt is None else alt.altitude_m,
            vario_m_s=None if alt is None else alt.vario_m_s,
            rtt_ms=None if health.rtt_s is None else health.rtt_s * 1e3,
        )


def _wait(stop: threading.Event | None, seconds: float | None) -> None:
    event = stop or threading.Event()
    event.wait(None if seconds is None or math.isinf(seconds) else seconds)


def _quiet(message: str) -> None:
    """The default reporter: says nothing."""


def _connected(link: DroneLink, say: Callable[[str], None]) -> None:
    api = link.api_version
    api_text = "" if api is None else f", MSP API {api.major}.{api.minor}"
    say(f"connected to {link.address} ({link.variant.name.lower()}{api_text})")


def _how_long(seconds: float | None) -> str:
    return "until Ctrl-C" if seconds is None else f"for {seconds:g} s (Ctrl-C ends sooner)"


def hold_armed(
    address: str,
    *,
    seconds: float | None,
    stop: threading.Event | None = None,
    timeout_s: float = 2.0,
    say: Callable[[str], None] = _quiet,
) -> bool:
    """Arm on the ground (throttle low), hold for ``seconds`` (None: until ``stop``), disarm.

    ``say`` receives one line per state change (connected, armed, disarmed). Returns
    whether the drone confirmed arming.
    """
    config = LinkConfig(connect_timeout_s=timeout_s, identify_timeout_s=timeout_s)
    with DroneLink(address, config) as link:
        _connected(link, say)
        armed = link.arm(timeout_s=timeout_s)
        if armed:
            say(f"armed, throttle low; holding {_how_long(seconds)}")
            _wait(stop, seconds)
        disarmed = link.disarm(timeout_s=timeout_s)
        say("disarmed" if disarmed else "did not report disarmed")
        return armed


def disarm_drone(
    address: str, *, timeout_s: float = 2.0, say: Callable[[str], None] = _quiet
) -> bool:
    """Stream disarm frames until the drone reports disarmed. Returns whether it did."""
    config = LinkConfig(connect_timeout_s=timeout_s, identify_timeout_s=timeout_s)
    with DroneLink(address, config) as link:
        _connected(link, say)
        disarmed = link.disarm(timeout_s=timeout_s)
        if disarmed:
            say("disarmed")
        return disarmed


def _altitude(link: DroneLink) -> str:
    alt = link.telemetry.altitude
    return "" if alt is None else f" at {alt.value.altitude_m:.2f} m"


def takeoff_and_hover(
    address: str,
    *,
    seconds: float | None,
    stop: threading.Event | None = None,
    timeout_s: float = 2.0,
    say: Callable[[str], None] = _quiet,
) -> bool:
    """Take off (Pluto command), hover in alt-hold for ``seconds`` or until ``stop``, land.

    ``say`` receives one line per state change (connected, airborne, landing, landed
    and disarmed). Returns whether the drone armed. Landing happens on every exit path
    (the link lands an armed drone when it closes).
    """
    config = LinkConfig(connect_timeout_s=timeout_s, identify_timeout_s=timeout_s)
    with DroneLink(address, config) as link:
        _connected(link, say)
        say("take-off command sent")
        armed = link.takeoff(wait=True, timeout_s=max(timeout_s, 3.0))
        if not armed:
            return False
        say("armed, climbing (the firmware's take-off)")
        link.wait_for(
            lambda t: t.altitude is not None and t.altitude.value.altitude_m > 0.3,
            max(timeout_s, 8.0),
        )
        say(f"airborne{_altitude(link)}, altitude hold; hovering {_how_long(seconds)}")
        _wait(stop, seconds)
        say(f"landing{_altitude(link)}")
        disarmed = link.land(wait=True)
        say("landed, disarmed" if disarmed else "landing did not end in a disarm")
        return True


def land_drone(
    address: str,
    *,
    timeout_s: float = 2.0,
    land_timeout_s: float = 15.0,
    say: Callable[[str], None] = _quiet,
) -> bool:
    """Take over a (possibly flying) drone without disarming it, land it, wait for disarm."""
    config = LinkConfig(
        connect_timeout_s=timeout_s, identify_timeout_s=timeout_s, land_timeout_s=land_timeout_s
    )
    with DroneLink(address, config, initial_rc=RcCommand.armed_neutral()) as link:
        _connected(link, say)
        say(f"landing{_altitude(link)}")
        disarmed = link.land(wait=True)
        if disarmed:
            say("landed, disarmed")
        return disarmed
