"""Shared fixtures: virtual Pluto servers, ``navlab`` run in-process; kernels warmed first.

``navlab_main`` runs ``navlab`` through its real entry point (``navlab.cli.main``): typer's
``CliRunner`` calls the app in standalone mode, which formats usage errors its own way,
while users get ``main()``'s one ``error:`` line.
"""

# ruff: noqa: E402  (the BLAS setting must precede numpy's import)

from __future__ import annotations

import os

# Single-threaded BLAS, as navlab's own command sets it (navlab.cli.main): every matrix here
# is small, and on a loaded 2-core machine OpenBLAS's threads made 4×4 solves 10–500× slower.
for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import pytest

from navlab.cli import main
from navlab.sim import Fleet, PlutoServer
from navlab.sim.fleet import grid_positions


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile the numba kernels before the first test when the cache is cold.

    On a fresh clone the kernels compile once (about a minute on two cores, the detector
    in a second process beside the simulator): outside every test, so no test pays it and
    none comes near its timeout; later sessions load them from the cache in well under a
    second.
    """
    from navlab.apps.warm import kernel_cache, warm_kernels

    if hasattr(session.config, "workerinput") or kernel_cache().warm:
        return  # pytest-xdist workers start after the controller has warmed the cache
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")

    def say(message: str) -> None:
        if reporter is not None:
            reporter.write_line(f"navlab: {message}")

    say("compiling the numba kernels once for this checkout (about a minute on two cores)")
    t0 = time.perf_counter()
    warm_kernels(say=say)
    say(f"kernels ready in {time.perf_counter() - t0:.0f} s")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture
def served_fleet() -> Iterator[tuple[Fleet, PlutoServer]]:
    """Two simulated drones served in real time on free loopback ports."""
    fleet = Fleet(grid_positions(2, spacing_m=1.0))
    with PlutoServer(fleet, base_port=0) as server:
        yield fleet, server


@pytest.fixture
def silent_server() -> Iterator[int]:
    """A loopback server that accepts and optionally talks nonsense, never MSP."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(4)
    stop = threading.Event()
    conns: list[socket.socket] = []

    def serve() -> None:
        listener.settimeout(0.05)
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            conn.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n")
            conns.append(conn)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield int(listener.getsockname()[1])
    stop.set()
    thread.join()
    for conn in conns:
        conn.close()
    listener.close()


@dataclass(frozen=True)
class Ran:
    """Exit code, stdout and stderr of one ``navlab`` run."""

    code: int
    out: str
    err: str


@pytest.fixture(autouse=True)
def _restore_signal_handlers() -> Iterator[None]:
    """Commands install Ctrl-C/SIGTERM handlers; give pytest its own back after each test."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


@pytest.fixture
def navlab_main(capsys: pytest.CaptureFixture[str]) -> Callable[..., Ran]:
    """``navlab_main("demo", "--seed", "abc")`` → :class:`Ran`."""

    def invoke(*args: str) -> Ran:
        capsys.readouterr()
        with pytest.raises(SystemExit) as exc:
            main(list(args))
        cap = capsys.readouterr()
        code = exc.value.code
        return Ran(code if isinstance(code, int) else 0, cap.out, cap.err)

    return invoke
