"""Station mode through the Wi-Fi bridge's +++AT commands: the virtual bridge and the CLI."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Callable, Iterator

import pytest

from navlab.errors import InputError
from navlab.msp import DroneLink, LinkConfig
from navlab.msp.errors import LinkUnreachableError
from navlab.msp.transport import parse_address
from navlab.msp.wifi import bridge_command, set_station_mode
from navlab.sim import Fleet, PlutoServer
from tests.conftest import Ran


@pytest.fixture
def server() -> Iterator[PlutoServer]:
    with PlutoServer(Fleet([(0.0, 0.0, 0.0)]), base_port=0) as srv:
        yield srv


def _address(server: PlutoServer) -> str:
    return f"127.0.0.1:{server.ports[0]}"


def test_station_mode_sets_the_network_then_mode_3_and_the_bridge_restarts(
    server: PlutoServer,
) -> None:
    result = set_station_mode(parse_address(_address(server)), "labnet", "secret123")
    assert result.mode_before == 2
    assert result.restarted
    bridge = server.bridges[0]
    assert (bridge.mode, bridge.ssid, bridge.password, bridge.restarts) == (
        3,
        "labnet",
        "secret123",
        1,
    )
    again = set_station_mode(parse_address(_address(server)), "labnet2", "secret456")
    assert again.mode_before == 3
    assert not again.restarted  # already in mode 3: no restart
    assert server.bridges[0].ssid == "labnet2"


def test_bridge_answers_queries_and_unknown_commands(server: PlutoServer) -> None:
    with socket.create_connection(("127.0.0.1", server.ports[0]), timeout=2.0) as sock:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        assert bridge_command(sock, "", 2.0) == ["OK"]
        assert bridge_command(sock, "MODE", 2.0) == ["MODE=2", "OK"]
        assert bridge_command(sock, "STA", 2.0) == ["SSID= PASSWORD=", "OK"]
        assert bridge_command(sock, "STA onlyone", 2.0) == ["ERROR"]
        assert bridge_command(sock, "FLY", 2.0) == ["UNKNOWN COMMAND"]


def test_msp_still_works_beside_the_bridge(server: PlutoServer) -> None:
    """+++AT packets are the bridge's; every other byte still reaches the flight controller."""
    set_station_mode(parse_address(_address(server)), "labnet", "secret123")
    with DroneLink(_address(server), LinkConfig(stream_rc=False)) as link:
        assert link.variant.is_pluto


@pytest.mark.parametrize(
    ("ssid", "password", "says"),
    [
        ("lab net", "secret123", "spaces"),
        ("lab", "short", "8..64"),
        ("x" * 33, "secret123", "1..32"),
    ],
)
def test_bad_network_names_are_refused_before_connecting(
    ssid: str, password: str, says: str
) -> None:
    with pytest.raises(InputError, match=says):
        set_station_mode(parse_address("127.0.0.1:9"), ssid, password)


def test_a_peer_that_is_not_a_bridge_is_named() -> None:
    """A TCP server that never answers +++AT: one clear error, not a hang."""
    listener = socket.create_server(("127.0.0.1", 0))
    accepted: list[socket.socket] = []

    def accept() -> None:
        conn, _ = listener.accept()
        accepted.append(conn)

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    port = listener.getsockname()[1]
    try:
        with pytest.raises(LinkUnreachableError, match=r"does not answer \+\+\+AT"):
            set_station_mode(
                parse_address(f"127.0.0.1:{port}"), "labnet", "secret123", timeout_s=0.3
            )
    finally:
        for conn in accepted:
            conn.close()
        listener.close()


def test_cli_wifi_json_and_exit_codes(server: PlutoServer, navlab_main: Callable[..., Ran]) -> None:
    ran = navlab_main(
        "drone", "wifi", _address(server), "--ssid", "labnet", "--password", "secret123", "--json"
    )
    assert ran.code == 0, ran.err
    assert json.loads(ran.out)["restarted"] is True
    ran = navlab_main("drone", "wifi", _address(server), "--ssid", "a b", "--password", "secret123")
    assert ran.code == 2
    assert "spaces" in ran.err


def _fake_bridge(answers: dict[str, bytes | None]) -> tuple[socket.socket, threading.Thread]:
    """A one-connection bridge: each command's answer, or None to reset the connection."""
    listener = socket.create_server(("127.0.0.1", 0))

    def serve() -> None:
        conn, _ = listener.accept()
        with conn:
            while True:
                data = conn.recv(256)
                if not data:
                    return
                answer = answers.get(data.decode().strip().removeprefix("+++AT").strip())
                if answer is None:
                    conn.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\0\0\0\0\0\0\0")
                    return  # closed with RST
                conn.sendall(answer)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    return listener, thread


def test_a_bridge_that_restarts_before_its_ok_still_counts() -> None:
    """MODE 3 restarts the bridge; its OK may never make it out: that is success."""
    listener, thread = _fake_bridge(
        {"": b"OK\r\n", "MODE": b"MODE=2\r\nOK\r\n", "STA labnet secret123": b"OK\r\n"}
    )
    with listener:
        port = listener.getsockname()[1]
        result = set_station_mode(parse_address(f"127.0.0.1:{port}"), "labnet", "secret123")
    thread.join(2.0)
    assert result.restarted


def test_a_reset_mid_command_is_one_message_not_a_traceback(
    navlab_main: Callable[..., Ran],
) -> None:
    listener, thread = _fake_bridge({"": b"OK\r\n"})  # resets on MODE
    with listener:
        port = listener.getsockname()[1]
        ran = navlab_main(
            "drone", "wifi", f"127.0.0.1:{port}", "--ssid", "labnet", "--password", "secret123"
        )
    thread.join(2.0)
    assert ran.code == 1, ran.err
    errors = [line for line in ran.err.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1
    assert "+++AT MODE" in errors[0]
    assert "Traceback" not in ran.err
