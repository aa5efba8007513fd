"""``navlab drone``: talk to one drone over MSP."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

import typer
from rich.table import Table

from navlab.cli._common import (
    JsonFlag,
    emit,
    err_console,
    fail,
    positive,
    run,
    say,
    stop_on_signals,
)

__all__ = ["app"]

app = typer.Typer(
    help="Talk to one drone over MSP (HOST[:PORT], port 23 by default).", no_args_is_help=True
)


Address = Annotated[
    str, typer.Argument(help="HOST[:PORT] or tcp://HOST:PORT (port 23 by default).")
]
Timeout = Annotated[
    float,
    typer.Option(
        "--timeout", help="Connection and reply timeout, s.", callback=positive("--timeout")
    ),
]
Seconds = Annotated[
    float | None,
    typer.Option(
        "--seconds",
        help="How long to hold (default: until Ctrl-C), s.",
        callback=positive("--seconds"),
    ),
]


@app.command("status")
def drone_status(address: Address, as_json: JsonFlag = False, timeout: Timeout = 2.0) -> None:
    """Firmware, armed state, modes, battery, attitude and altitude (sends no RC)."""
    from navlab.apps import drone_status as read_status

    status = run(lambda: read_status(address, timeout_s=timeout))
    if as_json:
        emit(status.to_json())
        return
    table = Table(title=f"drone at {status.address}", show_header=False)
    for key, value in status.to_json().items():
        table.add_row(key, _fmt(value))
    err_console.print(table)


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    if isinstance(value, dict):
        return ", ".join(f"{k}={v}" for k, v in value.items())
    return str(value)


def _say(address: str) -> Callable[[str], None]:
    return lambda message: say(f"drone {address}", message)


@app.command("arm")
def drone_arm(address: Address, seconds: Seconds = None, timeout: Timeout = 2.0) -> None:
    """Arm on the ground (throttle low), hold until Ctrl-C or --seconds, then disarm."""
    from navlab.apps import hold_armed

    stop = stop_on_signals("disarming")
    armed = run(
        lambda: hold_armed(
            address, seconds=seconds, stop=stop, timeout_s=timeout, say=_say(address)
        )
    )
    if not armed:
        fail(f"drone at {address} did not arm (is it level, on the ground, battery ok?)", 1)


@app.command("disarm")
def drone_disarm(address: Address, timeout: Timeout = 2.0) -> None:
    """Disarm now (motors stop: only on the ground!)."""
    from navlab.apps.drone_ops import disarm_drone

    if not run(lambda: disarm_drone(address, timeout_s=timeout, say=_say(address))):
        fail(f"drone at {address} did not report disarmed", 1)


@app.command("takeoff")
def drone_takeoff(address: Address, seconds: Seconds = None, timeout: Timeout = 2.0) -> None:
    """Take off (Pluto command), hover in altitude hold until Ctrl-C or --seconds, then land."""
    from navlab.apps import takeoff_and_hover

    stop = stop_on_signals("landing")
    flew = run(
        lambda: takeoff_and_hover(
            address, seconds=seconds, stop=stop, timeout_s=timeout, say=_say(address)
        )
    )
    if not flew:
        fail(f"drone at {address} did not take off", 1)


@app.command("land")
def drone_land(address: Address, timeout: Timeout = 2.0) -> None:
    """Land a flying drone (without disarming it first) and wait until it disarms."""
    from navlab.apps import land_drone

    if not run(lambda: land_drone(address, timeout_s=timeout, say=_say(address))):
        fail(f"drone at {address} did not report disarmed after landing", 1)


@app.command("wifi")
def drone_wifi(
    address: Address,
    ssid: Annotated[str, typer.Option("--ssid", help="The access point's network name.")],
    password: Annotated[
        str, typer.Option("--password", help="Its WPA password (8..64 bytes, no spaces).")
    ],
    as_json: JsonFlag = False,
    timeout: Timeout = 3.0,
) -> None:
    """Put the drone's Wi-Fi bridge into station mode on network SSID (+++AT commands).

    The bridge keeps its own access point as well (mode 3) and restarts; find its new
    address in the access point's DHCP client list and put it in the arena file.
    """
    from dataclasses import asdict

    from navlab.msp.transport import parse_address
    from navlab.msp.wifi import set_station_mode

    result = run(
        lambda: set_station_mode(parse_address(address), ssid, password, timeout_s=timeout)
    )
    if as_json:
        emit(asdict(result))
        return
    say(
        "drone",
        f"{result.address}: joins {result.ssid!r} as a station (mode 3, was "
        f"{result.mode_before}){'; the bridge restarts' if result.restarted else ''}. Its "
        "address on that network comes from the access point's DHCP: put it in the arena "
        "file (drones: - address: HOST)",
    )
