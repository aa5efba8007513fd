"""``navlab replay``: run a recorded flight's loop again and count what comes out differently."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from navlab.cli._common import JsonFlag, LiveOption, emit, ensure_kernels, run, say

__all__ = ["replay"]


def _pairs(flag: str, items: list[str] | None) -> dict[str, str]:
    from navlab.errors import InputError

    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"{flag}: expected FIELD=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def replay(
    recording: Annotated[Path, typer.Argument(help="A recording (MCAP) of navlab fly or demo.")],
    detector: Annotated[
        list[str] | None,
        typer.Option(
            "--detector",
            help="FIELD=VALUE (repeatable): a WhyCon detector setting to change, e.g. "
            "min_contrast_dn=20 (needs the recording's raw frames, --record-frames).",
            show_default=False,
        ),
    ] = None,
    estimator: Annotated[
        list[str] | None,
        typer.Option(
            "--estimator",
            help="FIELD=VALUE (repeatable): an estimator setting to change, e.g. "
            "altitude_sigma_m=0.05.",
            show_default=False,
        ),
    ] = None,
    live: LiveOption = None,
    as_json: JsonFlag = False,
) -> None:
    """Replay a recording: its inputs through the loop again, each stage compared with it.

    Detection, identification, estimation and control run on the recorded inputs and
    each stage's outputs are compared with what was recorded. Unchanged settings give 0
    differences (every stage is deterministic); changed ones (--detector, --estimator)
    show what the change does on the recorded data, with the localization error against
    the simulator's truth when it was recorded. A recording cut short (a killed run) is
    replayed as far as it goes.
    """
    from navlab.apps.record import INSTALL_HINT, parse_live, viz_available
    from navlab.errors import InputError

    def go() -> Any:
        if not viz_available():
            raise InputError(f"navlab replay needs the recording extra: {INSTALL_HINT}")
        from navlab.apps.replay import replay as run_replay

        changes = _pairs("--detector", detector), _pairs("--estimator", estimator)
        where = None if live is None else parse_live(live)
        if changes[0]:
            ensure_kernels()
        host = "" if where is None else where[0]
        return run_replay(
            recording,
            detector=changes[0],
            estimator=changes[1],
            live=where,
            on_live=lambda port: say("replay", f"live view on ws://{host}:{port}"),
        )

    result = run(go)
    payload = result.to_json()
    if as_json:
        emit(payload)
        return
    by = payload["differences_by_stage"]
    say(
        "replay",
        f"{payload['steps']} steps ({payload['frames']} frames) from {payload['source']}: "
        f"{payload['differences']} differ (detect {by['detect']}, estimate {by['estimate']}, "
        f"control {by['control']})"
        + ("" if payload["complete"] else "; the recording was cut short"),
    )
    if payload["loc_err_mean_m"] is not None:
        say(
            "replay",
            f"localization error {100 * payload['loc_err_mean_m']:.2f} cm "
            f"(recorded {100 * payload['recorded_loc_err_mean_m']:.2f} cm)",
        )
