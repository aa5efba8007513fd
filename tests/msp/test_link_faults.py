"""DroneLink through a hostile network: the fault proxy between the link and virtual Plutos.

Wi-Fi fails by going silent, not by resetting. Each test puts
:class:`tests.faults.proxy.FaultProxy` between a :class:`DroneLink` and a
:class:`PlutoServer` and checks what reaches the drone (the proxy records every frame
it delivers) and what the link reports.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import operator
import random
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator

import pytest

from navlab.msp import DroneLink, LinkConfig, LinkUnreachableError, PlutoCommand, RcCommand
from navlab.msp.framing import encode
from navlab.msp.session import MspSession
from navlab.sim import Fleet, PlutoServer
from tests.faults.proxy import FaultProxy, split_frames
from tests.faults.watch import AttitudeTimes

FAST = LinkConfig(land_timeout_s=3.0, disarm_hold_s=0.1)


def _sticks(payload: bytes) -> tuple[int, ...]:
    return struct.unpack("<8H", payload)


def _until(predicate: Callable[[], bool], timeout_s: float, step_s: float = 0.005) -> float | None:
    """Seconds until ``predicate()`` held (None: it did not within ``timeout_s``)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if predicate():
            return time.monotonic() - t0
        time.sleep(step_s)
    return None


@pytest.fixture
def proxied() -> Iterator[tuple[Fleet, PlutoServer, FaultProxy]]:
    """One virtual Pluto in real time behind a fault proxy."""
    fleet = Fleet([(0.0, 0.0, 0.0)])
    with (
        PlutoServer(fleet, base_port=0) as server,
        FaultProxy(("127.0.0.1", server.ports[0]), seed=1) as proxy,
    ):
        yield fleet, server, proxy


def test_silent_path_is_noticed_and_nothing_stale_arrives_later(
    proxied: tuple[Fleet, PlutoServer, FaultProxy],
) -> None:
    """A 3 s stall: dead within 1 s, no stale RC burst after it, back within 2 s, fresh sticks.

    The old connection's RC frames held by the stalled path are discarded because the
    link resets it (SO_LINGER 0); with a graceful close they would all arrive at once.
    """
    _, _, proxy = proxied
    old = RcCommand.armed_neutral().with_sticks(roll=1400)
    with DroneLink(proxy.address, FAST, initial_rc=RcCommand.disarmed()) as link:
        link.set_rc(old)
        assert _until(lambda: len(proxy.rc_frames()) > 20, 2.0) is not None
        stalled_at = time.monotonic()
        proxy.stall()
        noticed = _until(lambda: not link.health.connected, 3.0)
        assert noticed is not None
        assert noticed <= 1.0
        time.sleep(max(3.0 - (time.monotonic() - stalled_at), 0.0))
        back_at = time.monotonic()
        proxy.resume()
        reconnected = _until(lambda: link.health.connected, 3.0)
        assert reconnected is not None
        assert reconnected <= 2.0
        fresh = RcCommand.armed_neutral().with_sticks(pitch=1580)
        link.set_rc(fresh)
        time.sleep(0.5)
        health = link.health
    assert health.dead_connections >= 1
    stale = proxy.rc_frames(conn=0, after_s=back_at)
    assert len(stale) <= 1
    newer = [d for d in proxy.rc_frames(after_s=back_at) if d.conn > 0]
    assert newer, "no RC frame on the new connection"
    allowed = {fresh.channels, RcCommand.armed_neutral().channels}
    seen = {_sticks(d.payload) for d in newer}
    assert old.channels not in seen
    assert seen <= allowed | {RcCommand.disarmed().channels}


def test_graceful_close_would_deliver_the_burst(
    proxied: tuple[Fleet, PlutoServer, FaultProxy],
) -> None:
    """Control for the test above: the same stall with a graceful close delivers stale RC.

    This is what the link did before it reset dead connections (202 frames after 3 s).
    """
    _, _, proxy = proxied
    sock = socket.create_connection(("127.0.0.1", proxy.port))
    frame = b"$M<\x10\xc8" + bytes(16)
    frame += bytes((0x10 ^ 0xC8,))
    for _ in range(5):
        sock.sendall(frame)
    assert _until(lambda: len(proxy.rc_frames()) >= 5, 1.0) is not None
    proxy.stall()
    for _ in range(90):
        sock.sendall(frame)
        time.sleep(0.01)
    sock.settimeout(0.2)
    with contextlib.suppress(TimeoutError):
        while sock.recv(4096):  # read the acks: closing with unread data would reset
            pass
    sock.close()  # graceful: TCP still delivers what it holds
    resumed = time.monotonic()
    proxy.resume()
    assert _until(lambda: len(proxy.rc_frames(after_s=resumed)) >= 90, 2.0) is not None


def test_bogus_large_header_costs_under_a_tenth_of_a_second(
    proxied: tuple[Fleet, PlutoServer, FaultProxy],
) -> None:
    """A v2 header announcing 4000 bytes (a Pluto never sends over 64) is dropped at once."""
    _, _, proxy = proxied
    with DroneLink(proxy.address, FAST) as link:
        assert link.wait_for(lambda t: t.attitude is not None, 2.0)
        with AttitudeTimes(link) as watch:
            time.sleep(1.1)  # a baseline as long as the window after the headers
            injected = time.monotonic()
            proxy.inject(b"$X>\x00\x6c\x00" + struct.pack("<H", 4000))
            time.sleep(0.5)
            proxy.inject(b"$M>\x3c\x6c")  # a v1 header within the bound: resync on its checksum
            time.sleep(0.5)
        oversize = link.health.bad_frames
    before = watch.gaps(before_s=injected)
    after = watch.gaps(after_s=injected - 0.1)
    # the cost: the longest gap after the headers beyond the longest one before them
    # (a loaded machine spaces replies unevenly by itself)
    assert max(after) - max(before) <= 0.1, (max(after), max(before))
    assert max(after) <= 0.5
    assert oversize >= 1


def test_reset_connection_reconnects_and_drops_queued_commands(
    proxied: tuple[Fleet, PlutoServer, FaultProxy], caplog: pytest.LogCaptureFixture
) -> None:
    """A reset (RST) reconnects within a second; one-shots queued meanwhile are dropped, logged."""
    _, _, proxy = proxied
    with DroneLink(proxy.address, FAST) as link:
        proxy.stall()
        assert _until(lambda: not link.health.connected, 2.0) is not None
        with caplog.at_level(logging.WARNING, logger="navlab.msp"):
            link.takeoff()  # queued while the link is down
            proxy.resume()
            proxy.reset()
            assert _until(lambda: link.health.connected, 3.0) is not None
        time.sleep(0.2)
        health = link.health
    assert health.dropped_commands >= 1
    assert any("dropped 1 queued command (take-off)" in r.getMessage() for r in caplog.records)
    takeoffs = proxy.set_commands(PlutoCommand.TAKE_OFF)
    assert not takeoffs


def test_one_shot_queue_is_bounded(caplog: pytest.LogCaptureFixture) -> None:
    """More queued one-shots than ``max_queued``: the oldest go, with a warning."""
    session = MspSession(LinkConfig(max_queued=3, telemetry_per_cycle=0))
    with caplog.at_level(logging.WARNING, logger="navlab.msp"):
        for cmd in (101, 102, 105, 108, 109):
            session.queue_request(cmd)
    assert session.dropped_oneshots == 2
    sent = [session.batch(float(t)) for t in range(5)]
    requests = b"".join(sent)
    assert b"$M<\x00\x65" not in requests  # 101 was dropped
    assert "dropped the oldest (request STATUS)" in caplog.text


def test_writer_fault_keeps_streaming_the_last_good_command(
    proxied: tuple[Fleet, PlutoServer, FaultProxy],
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    """A batch that raises: the last good command is streamed, one traceback, fault reported."""
    _, _, proxy = proxied
    good = RcCommand.disarmed().with_sticks(roll=1450)
    with DroneLink(proxy.address, FAST) as link:
        link.set_rc(good)
        time.sleep(0.3)

        def broken(now: float) -> bytes:
            raise RuntimeError("bug in the batch")

        with caplog.at_level(logging.ERROR, logger="navlab.msp"):
            monkeypatch.setattr(link._session, "batch", broken)
            start = time.monotonic()
            time.sleep(0.5)
            health = link.health
            monkeypatch.undo()
        frames = proxy.rc_frames(after_s=start + 0.05)
    assert health.fault == "RuntimeError: bug in the batch"
    assert health.faults >= 15
    assert len([r for r in caplog.records if r.exc_info]) == 1
    assert len(frames) >= 15  # about 45 Hz throughout
    assert {_sticks(d.payload) for d in frames[: len(frames) // 2]} == {good.channels}


@pytest.fixture
def recording_server() -> Iterator[tuple[int, bytearray]]:
    """A loopback peer that accepts, records what it receives and never answers."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(4)
    listener.settimeout(0.05)
    got = bytearray()
    stop = threading.Event()

    def serve() -> None:
        conns: list[socket.socket] = []
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
                conn.settimeout(0.02)
                conns.append(conn)
            except TimeoutError:
                pass
            for c in conns:
                with contextlib.suppress(TimeoutError, OSError):
                    got.extend(c.recv(4096))
        for c in conns:
            c.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield listener.getsockname()[1], got
    stop.set()
    thread.join()
    listener.close()


def test_non_msp_peer_never_gets_a_stick_command(recording_server: tuple[int, bytearray]) -> None:
    """Take-off against a peer that does not answer MSP: an error, and no SET_RAW_RC sent."""
    port, got = recording_server
    link = DroneLink(f"127.0.0.1:{port}", LinkConfig(identify_timeout_s=0.5))
    with pytest.raises(LinkUnreachableError, match="no stick command was sent"):
        link.open()
    time.sleep(0.1)
    assert got, "the link sent nothing at all"
    assert b"$M<\x10\xc8" not in got


def test_emergency_stop_disarms_at_once_and_nothing_rearms(
    proxied: tuple[Fleet, PlutoServer, FaultProxy],
) -> None:
    """emergency_stop() mid-air: disarm frames on the next tick, the land wait ends, no re-arm."""
    fleet, server, proxy = proxied
    with DroneLink(proxy.address, FAST) as link:
        assert link.takeoff(wait=True)
        assert link.wait_for(lambda t: (t.altitude_m or 0.0) > 0.5, 6.0)
        t0 = time.monotonic()
        link.emergency_stop()
        assert link.wait_for(lambda t: t.armed is False, 1.0) is False  # returns at once
        assert time.monotonic() - t0 < 0.1
        link.set_rc(RcCommand.arming())  # ignored after an emergency stop
        link.takeoff()
        time.sleep(0.3)
        frames = proxy.rc_frames(after_s=t0 + 0.05)
        with server.lock:
            assert not fleet.readout(0).armed
        closing = time.monotonic()
    assert time.monotonic() - closing < 1.0  # close() did not wait for a landing
    assert frames
    assert {_sticks(d.payload) for d in frames} == {RcCommand.disarmed().channels}


def test_landing_decided_before_a_loss_is_decided_again_after_it(
    proxied: tuple[Fleet, PlutoServer, FaultProxy],
) -> None:
    """Land, the path stalls, it returns: the new connection lands again (fresh, not replayed)."""
    fleet, server, proxy = proxied
    with DroneLink(proxy.address, FAST) as link:
        assert link.takeoff(wait=True)
        assert link.wait_for(lambda t: (t.altitude_m or 0.0) > 1.0, 6.0)
        proxy.stall()
        stalled_at = time.monotonic()
        time.sleep(0.05)
        link.land()
        assert _until(lambda: not link.health.connected, 2.0) is not None
        # the reset reaches the proxy (the model of the path) before the path returns
        assert _until(lambda: proxy.resets_seen > 0, 0.5) is not None
        proxy.resume()
        assert _until(lambda: link.health.connected, 3.0) is not None
        lands = proxy.set_commands(PlutoCommand.LAND)
        assert (
            _until(lambda: any(d.conn > 0 for d in proxy.set_commands(PlutoCommand.LAND)), 2.0)
            is not None
        )
        stale = [d for d in lands if d.conn == 0]
        assert not stale, (stale, stalled_at)  # the queued one died with its connection
        assert link.wait_for(lambda t: t.armed is False, 8.0)
    with server.lock:
        assert fleet.pos[0, 2] < 0.05


def test_parser_bound_follows_the_identified_firmware() -> None:
    """64 bytes for Pluto (it never sends more), 320 for Betaflight (its reply buffer)."""
    from navlab.msp import FirmwareVariant

    session = MspSession(LinkConfig())
    assert session.parser.max_payload == 64
    session.set_variant(FirmwareVariant.BETAFLIGHT)
    assert session.parser.max_payload == 320
    session.set_variant(FirmwareVariant.MAGIS_V2)
    assert session.parser.max_payload == 64


def test_short_stalls_are_ridden_out() -> None:
    """Stalls of 0.3 s (under the liveness timeout): the connection survives, frames whole."""
    fleet = Fleet([(0.0, 0.0, 0.0)])
    with (
        PlutoServer(fleet, base_port=0) as server,
        FaultProxy(("127.0.0.1", server.ports[0]), hold_bytes=64) as proxy,
        DroneLink(proxy.address, FAST) as link,
    ):
        time.sleep(0.3)
        for _ in range(3):
            proxy.stall()
            time.sleep(0.3)
            proxy.resume()
            time.sleep(0.3)
        health = link.health
    assert health.dead_connections == 0
    assert health.connected
    pieces = [d for d in proxy.delivered if d.conn == 0]
    assert pieces
    assert all(d.cmd is not None for d in pieces), [d for d in pieces if d.cmd is None][:3]


class _StingyTransport:
    """Takes a random share of each send (often nothing), answers FC_VARIANT; records bytes."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)
        self.written = bytearray()
        self.replies: list[bytes] = []
        self.answered = False
        self.lock = threading.Lock()

    def send(self, data: bytes) -> int:
        n = self.rng.choice([0, 0, 1, 5, len(data) // 2, len(data)])
        with self.lock:
            self.written += data[:n]
            if b"$M<\x00\x02\x02" in self.written and not self.answered:
                self.answered = True
                self.replies.append(encode(2, b"MAGIS", direction=">"))
        return n

    def recv(self, timeout_s: float) -> bytes:
        time.sleep(timeout_s / 5)
        with self.lock:
            out, self.replies = b"".join(self.replies), []
        return out

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def test_writer_completes_every_frame_it_starts() -> None:
    """A socket that takes bytes in dribbles: the stream is still whole frames, in order."""
    stingy = _StingyTransport(seed=7)
    config = LinkConfig(disarm_hold_s=0.1, liveness_timeout_s=5.0, write_timeout_s=5.0)
    link = DroneLink("127.0.0.1:1", config, transport_factory=lambda a, t: stingy)
    with link:
        for k in range(20):
            link.set_rc(RcCommand.disarmed().with_sticks(roll=1400 + k))
            time.sleep(0.02)
    with stingy.lock:
        pieces = split_frames(bytearray(stingy.written))
    assert len(pieces) > 20
    for piece in pieces:
        assert piece.startswith(b"$M<"), piece[:8]
        size = piece[3]
        assert len(piece) == 6 + size
        assert functools.reduce(operator.xor, piece[3:-1], 0) == piece[-1]


def test_a_reconnect_after_an_emergency_stop_stays_disarmed(
    proxied: tuple[Fleet, PlutoServer, FaultProxy],
) -> None:
    """Emergency stop, then the connection is reset: the new connection streams disarm only."""
    fleet, server, proxy = proxied
    with DroneLink(proxy.address, FAST) as link:
        assert link.takeoff(wait=True)
        link.emergency_stop()
        time.sleep(0.1)
        proxy.reset()
        assert _until(lambda: link.health.reconnects >= 1 and link.health.connected, 3.0)
        time.sleep(0.3)
        newer = [d for d in proxy.rc_frames() if d.conn > 0]
        with server.lock:
            assert not fleet.readout(0).armed
    assert newer
    assert {_sticks(d.payload) for d in newer} == {RcCommand.disarmed().channels}


def test_safe_command_after_a_reconnect() -> None:
    """Disarmed after an emergency or if never armed; neutral in flight; descent if landing."""
    from navlab.msp import FirmwareVariant

    session = MspSession(LinkConfig(), RcCommand.armed_neutral())
    assert session.safe_rc() == RcCommand.armed_neutral()
    session.set_variant(FirmwareVariant.BETAFLIGHT)
    session.landing = True
    assert session.safe_rc().throttle == 1300
    session.emergency = True
    assert session.safe_rc() == RcCommand.disarmed()
    assert MspSession(LinkConfig()).safe_rc() == RcCommand.disarmed()


def test_a_reconnection_after_a_motor_cut_resumes_disarmed() -> None:
    """The streamed ARM box decides what a new connection resumes with (a touchdown cut)."""
    session = MspSession(LinkConfig())
    session.set_rc(RcCommand.armed_neutral())
    assert session.safe_rc().arm_switch
    session.set_rc(RcCommand.disarmed())  # the motors cut on the deck
    assert not session.safe_rc().arm_switch
