"""``navlab report``: the paper's figures from any recording."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from navlab.cli._common import JsonFlag, emit, run, say

__all__ = ["report"]


def report(
    recording: Annotated[Path, typer.Argument(help="A recording (MCAP) of navlab fly or demo.")],
    out: Annotated[Path, typer.Option("--out", help="Directory for the figures.")] = Path(
        "navlab-out/report"
    ),
    as_json: JsonFlag = False,
) -> None:
    """Draw the paper's figures of a recording, with the code the demos draw theirs with.

    Per-axis position against setpoint (hold.png for a hover, steps.png otherwise), the
    2D trajectory, the latency breakdown and the hold error histogram.

    Errors are against the simulator's truth when it was recorded, else the estimate's.
    """
    from navlab.apps.record import INSTALL_HINT, viz_available
    from navlab.errors import InputError

    def go() -> Any:
        if not viz_available():
            raise InputError(f"navlab report needs the recording extra: {INSTALL_HINT}")
        from navlab.apps.report import write_report

        return write_report(recording, out)

    result = run(go)
    payload = result.to_json()
    if as_json:
        emit(payload)
        return
    against = "the truth" if payload["truth"] else "the estimate (no truth recorded)"
    for i, (xy, z) in enumerate(
        zip(payload["hold_rms_xy_m"], payload["hold_rms_z_m"], strict=True)
    ):
        if xy is not None:
            say(
                "report",
                f"drone {i}: hold RMS {100 * xy:.2f} cm horizontal, {100 * z:.2f} cm "
                f"vertical ({against})",
            )
    say("report", f"{payload['frames']} frames; wrote {len(payload['figures'])} figures in {out}")
