"""Run ``navlab`` in-process through its real entry point (``navlab.cli.main``).

Typer's ``CliRunner`` calls the app in standalone mode, which formats usage errors its own
way; users get ``main()``'s one ``error:`` line, so tests of messages and exit codes go
through :func:`navlab_main`.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import pytest

from navlab.cli import main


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
