"""What every command shares: the error style, JSON output, Ctrl-C, progress and messages.

Everything for humans goes to stderr (``say``, progress bars, tables); ``--json`` prints
exactly one JSON object on stdout. Errors are one ``error:`` line: 2 for bad input, 1 for
a run that failed its purpose.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Annotated, Any, NoReturn

import typer
from rich.console import Console
from rich.markup import escape

from navlab.errors import InputError, NavlabError

if TYPE_CHECKING:
    from navlab.missions import MissionEvent

__all__ = [
    "DRONE_INNER_HELP",
    "DRONE_OUTER_HELP",
    "REFERENCE_INNER_HELP",
    "REFERENCE_OUTER_HELP",
    "JsonFlag",
    "Progress",
    "emit",
    "ensure_kernels",
    "err_console",
    "event_line",
    "event_phase",
    "fail",
    "positive",
    "print_error",
    "progress",
    "run",
    "say",
    "size_option",
    "stop_on_signals",
]

err_console = Console(stderr=True, highlight=False)

JsonFlag = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]

#: ``tick(t, total, phase)``: ``t`` and ``total`` in s of the task's own clock, ``phase``
#: what it is doing now ("" keeps the last one).
Progress = Callable[..., None]


def print_error(message: str) -> None:
    """Print one ``error:`` line on stderr (never wrapped, so scripts can grep it)."""
    err_console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)


def fail(message: str, code: int) -> NoReturn:
    """Print one ``error:`` line on stderr and exit with ``code``."""
    print_error(message)
    raise typer.Exit(code)


def say(label: str, message: str, *, quiet: bool = False) -> None:
    """One line on stderr for humans: ``label: message`` (nothing when ``quiet``)."""
    if not quiet:
        err_console.print(f"[cyan]{label}:[/] {escape(message)}", highlight=False, soft_wrap=True)


def run(fn: Callable[[], Any]) -> Any:
    """Call ``fn``; navlab errors become one message and an exit code (2 input, 1 run)."""
    try:
        return fn()
    except InputError as err:
        fail(str(err), 2)
    except NavlabError as err:
        fail(str(err), 1)
    except KeyboardInterrupt:
        fail("interrupted", 130)


def emit(payload: dict[str, Any]) -> None:
    """Write ``payload`` as one JSON line on stdout."""
    sys.stdout.write(json.dumps(payload, sort_keys=False) + "\n")
    sys.stdout.flush()


def stop_on_signals(what: str = "stopping") -> threading.Event:
    """An event set by Ctrl-C / SIGTERM, so a long-running command can finish cleanly.

    The first signal prints ``what`` (e.g. "stopping: landing and disarming") and sets the
    event; a second Ctrl-C interrupts at once.
    """
    stop = threading.Event()

    def handler(signum: int, frame: FrameType | None) -> None:
        if stop.is_set() and signum == signal.SIGINT:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            raise KeyboardInterrupt
        stop.set()
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        err_console.print(f"[yellow]{name}:[/] {what} (Ctrl-C again to quit at once)")

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def ensure_kernels(*, quiet: bool = False, warm: bool = True) -> None:
    """Compile the numba kernels now, with a notice, when the on-disk cache is cold.

    Once per install (about a minute on two cores); later runs load them in well under
    a second. ``quiet`` (``--json``) still compiles, silently. With ``warm`` False only
    the notice is printed and the kernels compile when first used.
    """
    from navlab.apps.warm import kernel_cache

    cache = kernel_cache()
    if cache.warm:
        return
    if not warm:
        say(
            "first run",
            "the detector compiles on its first frame, once for this install (about 45 s "
            f"on two cores; cached in {cache.path})",
            quiet=quiet,
        )
        return
    from navlab.apps.warm import warm_kernels

    say(
        "first run",
        "compiling navlab's kernels once for this install (about a minute on two cores; "
        f"cached in {cache.path})",
        quiet=quiet,
    )
    seconds = warm_kernels(say=None if quiet else lambda msg: say("first run", msg))
    say("first run", f"kernels ready in {seconds:.0f} s", quiet=quiet)


_PHASES = {
    "takeoff": "taking off",
    "airborne": "flying",
    "goto": "flying to {detail}",
    "reached": "holding {detail}",
    "lost": "marker lost: holding altitude",
    "recovered": "flying",
    "land": "landing",
    "abort": "landing (stopped)",
    "done": "landed",
    "camera_stalled": "camera stalled: holding, then landing",
    "link_lost": "link lost: the drone's failsafe lands it",
    "emergency": "EMERGENCY STOP: motors cut",
}


def event_phase(event: MissionEvent) -> str:
    """What a drone is doing after ``event``, for a progress bar ("" when it says nothing)."""
    text = _PHASES.get(str(event.kind), "")
    return text.format(detail=event.detail) if text else ""


def event_line(drone: int, event: MissionEvent) -> str:
    """One human line for a flight event: ``  12.34 s  drone 0  airborne  <detail>``."""
    kind = str(event.kind).replace("_", " ")
    detail = f"  {event.detail}" if event.detail else ""
    return f"  {event.t_s:7.2f} s  drone {drone}  {kind}{detail}"


# Marker sizes left out are navlab.config's DRONE_MARKER and REFERENCE_MARKER; the help
# says so in typer's words without importing navlab.config (which would slow every
# `navlab` start). tests/cli/test_input_errors.py keeps these equal to config's.
DRONE_OUTER_HELP = "[default: 0.055, the drone marker]"
DRONE_INNER_HELP = "[default: 0.02, the drone marker]"
REFERENCE_OUTER_HELP = "[default: 0.122, a floor reference marker]"
REFERENCE_INNER_HELP = "[default: 0.05, a floor reference marker]"


def size_option(flag: str, help_text: str) -> Any:
    """A ``--outer``/``--inner`` style option: metres, positive, None means the default size."""
    return typer.Option(flag, callback=positive(flag), help=help_text)


def positive(option: str) -> Callable[[float | None], float | None]:
    """A typer callback refusing zero, negative and non-finite values of ``option``."""

    def check(value: float | None) -> float | None:
        if value is not None and not (math.isfinite(value) and value > 0):
            raise typer.BadParameter(f"must be a positive number, got {value:g}")
        return value

    return check


@contextlib.contextmanager
def progress(label: str, *, enabled: bool, clock: str = "simulated") -> Iterator[Progress]:
    """A progress bar on stderr over a task's own clock; a no-op when disabled.

    The bar's total is what the caller expects the task to take, in seconds of the task's
    ``clock`` ("simulated", or "" for wall-clock time); a tick with ``total`` 0 keeps the
    last total. On leaving, one line reports the task's final clock and the wall time.
    """
    if not enabled:
        yield lambda t, total, phase="": None
        return
    start = time.perf_counter()
    if not err_console.is_terminal:  # a log, not a screen: one line per phase, no bar
        seen = [""]
        last_t = [0.0]

        def line(t: float, total: float, phase: str = "") -> None:
            last_t[0] = t
            if phase and phase != seen[0]:
                seen[0] = phase
                err_console.print(f"[cyan]{label}:[/] {t:6.1f} s  {phase}", highlight=False)

        yield line
        _done(label, last_t[0], clock, start)
        return
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn
    from rich.progress import Progress as RichProgress

    now = [0.0]
    phase_now = [""]
    with RichProgress(
        TextColumn("[cyan]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:.1f}/{task.total:.0f} s"),
        TimeElapsedColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=1.0)
        last = [-1.0]
        expected = [1.0]

        def tick(t: float, total: float, phase: str = "") -> None:
            now[0] = t
            if phase and phase != phase_now[0]:
                phase_now[0] = phase
                bar.update(task, description=f"{label} · {phase}")
            if total > 0.0:
                expected[0] = total
            if t - last[0] >= 0.25 or phase:
                last[0] = t
                bar.update(task, completed=t, total=max(expected[0], t, 1e-9))

        yield tick
        bar.update(task, completed=now[0], total=max(now[0], 1e-9))
    _done(label, now[0], clock, start)


def _done(label: str, t: float, clock: str, start: float) -> None:
    """The line that ends a progress report: the task's clock and, if simulated, the wall time."""
    wall = time.perf_counter() - start
    err_console.print(
        f"[cyan]{label}:[/] done, {t:.1f} s{' ' + clock if clock else ''}"
        + (f" in {wall:.1f} s wall time" if clock else ""),
        highlight=False,
    )


# -- recording and live view (navlab fly, navlab demo) --------------------------------------
RecordOption = Annotated[
    Path | None,
    typer.Option(
        "--record",
        help="Write the flight's MCAP recording here (Foxglove and the mcap library read it; "
        "navlab replay and navlab report too).",
    ),
]
RecordFramesFlag = Annotated[
    bool,
    typer.Option(
        "--record-frames",
        help="Also record every camera frame losslessly (640x480: about 250 kB per frame; "
        "what navlab replay re-detects on).",
    ),
]
RecordFormatOption = Annotated[
    str,
    typer.Option(
        "--record-format",
        help="mcap (Foxglove schemas, default) or ros2 (a rosbag2 directory, MCAP storage, "
        "CDR, for ros2 bag).",
    ),
]
LiveOption = Annotated[
    str | None,
    typer.Option(
        "--live",
        help="Serve a live Foxglove view on [HOST:]PORT (127.0.0.1 unless a host is given; "
        "open ws://HOST:PORT in Foxglove or Lichtblick).",
    ),
]

LiveImageHzOption = Annotated[
    float,
    typer.Option(
        "--live-image-hz",
        help="Camera images per second in the live view (the recording keeps every frame).",
        callback=positive("--live-image-hz"),
    ),
]


def record_choice(
    record: Path | None,
    live: str | None,
    *,
    frames: bool = False,
    record_format: str = "mcap",
    pace: bool = False,
    live_image_hz: float = 10.0,
) -> Any:
    """The :class:`~navlab.apps.record.RecordChoice` of the recording and live-view flags."""
    from navlab.apps.record import RecordChoice

    if record_format not in ("mcap", "ros2"):
        raise InputError(f"--record-format must be mcap or ros2, got {record_format!r}")
    if record is None and (frames or record_format != "mcap"):
        flag = "--record-frames" if frames else "--record-format"
        raise InputError(f"{flag}: only with --record FILE")
    return RecordChoice(
        record,
        live,
        frames,
        record_format,  # type: ignore[arg-type]
        pace,
        on_live=lambda url: say("live", f"{url} (open it in Foxglove or Lichtblick)"),
        image_hz=live_image_hz,
    )
