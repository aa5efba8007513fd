"""The ``navlab`` command: one thin module per command group, each calling one application.

Exit codes: 0 success, 1 a run that failed its purpose, 2 bad input (arguments, files,
config, unreachable addresses), 130 interrupted. ``--json`` prints exactly one JSON
object on stdout; everything for humans goes to stderr. The work itself lives in
:mod:`navlab.apps`; these modules parse, call and print.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
from typing import Annotated

import typer
from typer._click import exceptions as click  # typer ≥ 0.29 carries its own click

from navlab import __version__
from navlab.cli import (
    bench,
    calibrate,
    demo,
    detect,
    doctor,
    drone,
    fly,
    markers,
    plan,
    replay,
    report,
    sim,
    tune,
)
from navlab.cli._common import print_error

__all__ = ["app", "main"]

app = typer.Typer(
    name="navlab",
    help="Localize and fly nano drones indoors from overhead cameras; simulator included.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _opencv_log_level(level: str) -> None:
    """Set OpenCV's log level when cv2 is already imported (the env var covers later imports)."""
    cv2 = sys.modules.get("cv2")
    logging_ = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging_ is not None:
        logging_.setLogLevel(getattr(logging_, level))


def _version(value: bool) -> None:
    if value:
        typer.echo(f"navlab {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
    verbose: Annotated[
        bool, typer.Option("--verbose", "-v", help="Log progress (and OpenCV's log) to stderr.")
    ] = False,
) -> None:
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING,
        format="%(asctime)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    if verbose:
        os.environ["OPENCV_LOG_LEVEL"] = "INFO"
        _opencv_log_level("LOG_LEVEL_INFO")


app.command()(demo.demo)
app.command()(fly.fly)
app.command()(tune.tune)
app.command()(detect.detect)
app.command()(plan.plan)
app.command()(replay.replay)
app.command()(report.report)
app.command()(doctor.doctor)
app.add_typer(sim.app, name="sim")
app.add_typer(drone.app, name="drone")
app.add_typer(markers.app, name="markers")
app.add_typer(calibrate.app, name="calibrate")
app.add_typer(bench.app, name="bench")


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``navlab`` console script.

    Usage errors (unknown options, values that do not parse or are out of range) are
    reformatted to navlab's one ``error:`` line with exit code 2; OpenCV's own log is
    silenced below errors unless ``--verbose``.
    """
    os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
    # navlab's matrices are small (4×4 filters, 6-parameter fits): BLAS threads only contend
    # with the loop's own threads; on a loaded 2-core machine they made solves 10–500× slower.
    for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    _opencv_log_level("LOG_LEVEL_ERROR")  # cv2 may be imported by an in-process caller
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = app(args=argv, standalone_mode=False)
    except click.NoArgsIsHelpError as err:
        typer.echo(err.ctx.get_help() if err.ctx is not None else str(err), err=True)
        code = 2
    except click.UsageError as err:
        hint = ""
        if err.ctx is not None:
            hint = f" (see: {err.ctx.command_path} --help)"
        print_error(f"{err.format_message()}{hint}")
        code = 2
    except click.ClickException as err:
        print_error(f"{err.format_message()}")
        code = err.exit_code
    except typer.Abort:
        print_error("interrupted")
        code = 130
    finally:  # commands install Ctrl-C handlers; an in-process caller gets its own back
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
