"""A Pluto's Wi-Fi bridge: put it into station mode so several drones share one access point.

A Pluto's ESP8266 is a transparent TCP↔UART bridge (soft-AP ``192.168.4.1``, port 23).
Its firmware (a derivative of the ESP8266 transparent bridge, ``../shared/reference/
pluto_and_msp.md`` §1.7, §5.1) intercepts TCP packets that begin with ``+++AT`` as
configuration commands instead of passing them to the flight controller:

========================  =====================================================
``+++AT``                 ``OK``
``+++AT MODE``            ``MODE=<1 STA, 2 AP, 3 both>`` then ``OK``
``+++AT MODE <m>``        ``OK``; the bridge restarts if the mode changed
``+++AT STA``             ``SSID=<s> PASSWORD=<p>`` then ``OK``
``+++AT STA <s> <p>``     ``OK``; it joins that network (no spaces in either)
========================  =====================================================

Lines end with CR LF; errors are ``ERROR`` and ``UNKNOWN COMMAND``. Each command must
arrive as one TCP packet (the bridge checks each packet's prefix), so each is sent
whole on a ``TCP_NODELAY`` socket and its answer awaited before the next.

:func:`set_station_mode` sets the station's network and then mode 3 (station and
access point, so the drone stays reachable on ``192.168.4.1`` too); the bridge then
restarts and joins the network, where its address comes from the network's DHCP.
"""

from __future__ import annotations

import contextlib
import socket
import time
from dataclasses import dataclass

from navlab.errors import InputError
from navlab.msp.errors import LinkError, LinkUnreachableError
from navlab.msp.transport import DroneAddress

__all__ = [
    "STATION_AND_AP",
    "BridgeClosedError",
    "StationMode",
    "bridge_command",
    "set_station_mode",
]

STATION_AND_AP = 3
"""Opmode of both station and soft access point (``+++AT MODE 3``)."""

_ENDINGS = (b"OK\r\n", b"ERROR\r\n", b"UNKNOWN COMMAND\r\n")


@dataclass(frozen=True, slots=True)
class StationMode:
    """What :func:`set_station_mode` did.

    Attributes
    ----------
    address : str
        The bridge configured.
    mode_before : int
        Its opmode before (1 station, 2 access point, 3 both).
    ssid : str
        The network it now joins.
    restarted : bool
        The mode changed, so the bridge restarted (its TCP connection closed).
    """

    address: str
    mode_before: int
    ssid: str
    restarted: bool


def _check_word(name: str, value: str, longest: int, *, shortest: int = 1) -> None:
    if not shortest <= len(value.encode()) <= longest:
        raise InputError(f"--{name} must be {shortest}..{longest} bytes, got {len(value)}")
    if any(c.isspace() for c in value) or not value.isprintable():
        raise InputError(
            f"--{name}: the Pluto's bridge splits commands at spaces, so the {name} must not "
            "hold spaces or control characters"
        )


def bridge_command(sock: socket.socket, command: str, timeout_s: float) -> list[str]:
    """Send one ``+++AT`` command; returns the reply's lines (the last OK/ERROR included).

    Raises
    ------
    BridgeClosedError
        The bridge closed (or reset) the connection before its answer was complete.
    LinkError
        No complete reply within ``timeout_s``, or the socket failed.
    """
    try:
        sock.settimeout(timeout_s)
        sock.sendall(f"+++AT{(' ' + command) if command else ''}\r\n".encode())
    except OSError as err:
        raise BridgeClosedError(f"+++AT {command}: {err.strerror or err}") from err
    buf = b""
    deadline = time.monotonic() + timeout_s
    while not buf.endswith(_ENDINGS):
        left = deadline - time.monotonic()
        if left <= 0:
            raise LinkError(f"no answer to +++AT {command} within {timeout_s:g} s")
        sock.settimeout(left)
        try:
            chunk = sock.recv(256)
        except TimeoutError:
            continue
        except OSError as err:  # reset by the bridge
            raise BridgeClosedError(f"+++AT {command}: {err.strerror or err}") from err
        if not chunk:
            raise BridgeClosedError(f"the bridge closed the connection after +++AT {command}")
        buf += chunk
    return buf.decode(errors="replace").strip().split("\r\n")


class BridgeClosedError(LinkError):
    """The bridge closed or reset the connection during a command."""


def _ok(lines: list[str], command: str) -> list[str]:
    if lines[-1] != "OK":
        raise LinkError(f"+++AT {command}: the bridge answered {lines[-1]!r}")
    return lines[:-1]


def set_station_mode(
    address: DroneAddress, ssid: str, password: str, *, timeout_s: float = 3.0
) -> StationMode:
    """Make a Pluto's bridge join the network ``ssid`` (station plus access point).

    Raises
    ------
    InputError
        An ssid or password the bridge cannot take (empty, too long, with spaces).
    LinkUnreachableError
        The bridge cannot be reached, or does not answer ``+++AT`` (not a Pluto's
        ESP8266 bridge, or dynamic configuration is off).
    LinkError
        A command was refused, unanswered, or the connection failed (one message, no
        traceback: ``navlab drone wifi`` exits 1).
    """
    _check_word("ssid", ssid, 32)
    _check_word("password", password, 64, shortest=8)
    try:
        sock = socket.create_connection((address.host, address.port), timeout=timeout_s)
    except OSError as err:
        raise LinkUnreachableError(f"cannot reach {address}: {err.strerror or err}") from err
    with sock:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        try:
            _ok(bridge_command(sock, "", timeout_s), "")
        except LinkError as err:
            raise LinkUnreachableError(
                f"{address} does not answer +++AT ({err}): is it a Pluto's Wi-Fi bridge?"
            ) from err
        lines = _ok(bridge_command(sock, "MODE", timeout_s), "MODE")
        values = [v.split("=", 1)[1].strip() for v in lines if v.startswith("MODE=")]
        if not values or not values[0].isdigit():
            raise LinkError(f"{address}: +++AT MODE gave no mode: {lines!r}")
        mode = int(values[0])
        _ok(bridge_command(sock, f"STA {ssid} {password}", timeout_s), "STA")
        restarted = False
        if mode != STATION_AND_AP:
            # a mode change restarts the bridge: its OK may not make it out first
            with contextlib.suppress(BridgeClosedError):
                _ok(bridge_command(sock, f"MODE {STATION_AND_AP}", timeout_s), "MODE")
            restarted = True
    return StationMode(str(address), mode, ssid, restarted)
