"""One error style: every bad input is one ``error:`` line naming what is wrong, exit 2."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from tests.conftest import Ran


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (("demo", "--seed", "abc"), "--seed"),
        (("demo", "--bogus"), "--bogus"),
        (("bench", "msp", "--repeats", "0"), "--repeats"),
    ],
)
def test_usage_errors_are_one_line_exit_2(
    navlab_main: Callable[..., Ran], args: tuple[str, ...], says: str
) -> None:
    """Typer's own errors are reformatted: one ``error:`` line, no box, exit 2."""
    ran = navlab_main(*args)
    assert ran.code == 2
    lines = [line for line in ran.err.splitlines() if line.strip()]
    assert len(lines) == 1, ran.err
    assert lines[0].startswith("error: ")
    assert says in lines[0]
    assert "╭" not in ran.err


@pytest.mark.parametrize(
    "args",
    [
        ("drone", "arm", "127.0.0.1:9", "--seconds", "-1"),
        ("drone", "takeoff", "127.0.0.1:9", "--seconds", "0"),
        ("drone", "status", "127.0.0.1:9", "--timeout", "0"),
        ("fly", "examples/sim.yaml", "--sim", "--max-seconds", "-1"),
        ("demo", "hover", "--seconds", "0"),
        ("demo", "hover", "--seconds", "nan"),
    ],
)
def test_durations_must_be_positive(navlab_main: Callable[..., Ran], args: tuple[str, ...]) -> None:
    """Zero, negative or non-finite durations are refused before anything connects or flies."""
    ran = navlab_main(*args)
    assert ran.code == 2
    assert ran.err.startswith("error: ")
    assert "must be a positive number" in ran.err


def test_sim_serve_ready_file_that_is_a_directory(
    navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    """`sim serve --ready-file DIR` is bad input, named, before anything is served."""
    ran = navlab_main("sim", "serve", "--base-port", "0", "--ready-file", str(tmp_path))
    assert ran.code == 2
    assert ran.err.startswith("error: --ready-file")
    assert "is a directory" in ran.err
    assert "Traceback" not in ran.err
