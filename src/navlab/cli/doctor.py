"""``navlab doctor``: check the install, warm the kernel cache, detect and fly once."""

from __future__ import annotations

import typer

from navlab.cli._common import JsonFlag, emit, err_console, run

__all__ = ["doctor"]


def doctor(as_json: JsonFlag = False) -> None:
    """Check Python, packages, cameras; compile (or load) every kernel; detect and fly once.

    The first run after an install compiles the kernels (about a minute on two cores);
    later commands load them from the cache. Exit 1 when a check fails.
    """
    from navlab.apps.doctor import Check, run_doctor

    def show(check: Check) -> None:
        mark = "[green]ok[/]" if check.ok else "[bold red]FAILED[/]"
        err_console.print(
            f"{mark}  {check.name} ({check.seconds:.1f} s): {check.detail}", soft_wrap=True
        )

    err_console.print(
        "navlab doctor: the first run compiles the kernels (about a minute on two cores)"
    )
    result = run(lambda: run_doctor(report=show))
    if as_json:
        emit(result.to_json())
    if not result.ok:
        raise typer.Exit(1)
