"""``navlab calibrate``: intrinsics, extrinsics and the z correction surface."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated, Any

import typer

from navlab.cli._common import (
    DRONE_INNER_HELP,
    DRONE_OUTER_HELP,
    REFERENCE_INNER_HELP,
    REFERENCE_OUTER_HELP,
    JsonFlag,
    emit,
    err_console,
    run,
    size_option,
)
from navlab.errors import InputError

__all__ = ["app"]

app = typer.Typer(
    help="Camera calibration: intrinsics, extrinsics, z correction.", no_args_is_help=True
)


def _board(board: str) -> tuple[int, int]:
    try:
        cols_text, rows_text = board.lower().split("x")
        cols, rows = int(cols_text), int(rows_text)
    except ValueError:
        raise InputError(
            f"--board must be COLSxROWS (inner corners), e.g. 9x6; got {board!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise InputError(f"--board {board}: need at least 2x2")
    return cols, rows


@app.command("intrinsics")
def calibrate_intrinsics_cmd(
    source: Annotated[str, typer.Argument(help="Images (file, folder, glob) or a video file.")],
    board: Annotated[
        str, typer.Option("--board", help="COLSxROWS inner corners (ChArUco: squares).")
    ],
    square: Annotated[float, typer.Option("--square", help="Square side, m.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="camera.yaml (ROS camera_info)")],
    fisheye: Annotated[bool, typer.Option("--fisheye", help="Fit the equidistant model.")] = False,
    charuco: Annotated[
        bool, typer.Option("--charuco", help="The board is a ChArUco board.")
    ] = False,
    name: Annotated[str, typer.Option("--name", help="camera_name in the file.")] = "navlab_camera",
    as_json: JsonFlag = False,
) -> None:
    """Calibrate intrinsics from checkerboard or ChArUco views; write ROS camera_info YAML."""
    from navlab.vision.calibration import (
        BoardKind,
        BoardSpec,
        calibrate_intrinsics,
        write_camera_info,
    )
    from navlab.vision.sources import open_source

    def go() -> dict[str, Any]:
        cols, rows = _board(board)
        if not square > 0.0:
            raise InputError(f"--square must be positive, got {square}")
        spec = BoardSpec(
            cols, rows, square, BoardKind.CHARUCO if charuco else BoardKind.CHECKERBOARD
        )
        with contextlib.closing(open_source(source)) as frames:
            result = calibrate_intrinsics((f.image for f in frames), spec, fisheye=fisheye)
        write_camera_info(result.camera, output, name=name)
        cam = result.camera
        return {
            "output": str(output),
            "rms_px": round(result.rms_px, 4),
            "views_used": result.views_used,
            "views_rejected": result.views_rejected,
            "fx": cam.fx,
            "fy": cam.fy,
            "cx": cam.cx,
            "cy": cam.cy,
            "distortion_model": cam.distortion.value,
            "coefficients": list(cam.coefficients),
        }

    summary = run(go)
    if as_json:
        emit(summary)
    else:
        err_console.print(
            f"wrote {summary['output']}: fx {summary['fx']:.1f} fy {summary['fy']:.1f} px, "
            f"rms {summary['rms_px']:.3f} px over {summary['views_used']} views"
        )


@app.command("extrinsics")
def calibrate_extrinsics_cmd(
    source: Annotated[str, typer.Argument(help="Frames showing the reference markers.")],
    calib: Annotated[Path, typer.Option("--calib", help="camera_info YAML (intrinsics).")],
    markers: Annotated[
        Path, typer.Option("--markers", help="YAML: reference_markers with position_m.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Where to write world_T_camera.")],
    outer: Annotated[
        float | None,
        size_option("--outer", f"Reference marker outer diameter, m.  {REFERENCE_OUTER_HELP}"),
    ] = None,
    inner: Annotated[
        float | None,
        size_option("--inner", f"Reference marker inner diameter, m.  {REFERENCE_INNER_HELP}"),
    ] = None,
    frames: Annotated[int, typer.Option("--frames", min=1, help="Frames to average.")] = 20,
    as_json: JsonFlag = False,
) -> None:
    """world_T_camera from ≥ 3 (best 4+) floor markers at measured positions (rigid 3D fit)."""
    from navlab.apps.calibrate import calibrate_extrinsics

    result = run(
        lambda: calibrate_extrinsics(
            source, calib, markers, output, outer_m=outer, inner_m=inner, frames=frames
        )
    )
    if as_json:
        emit(result)
    else:
        err_console.print(f"wrote {output}: residual {result['residual_rms_m'] * 1e3:.1f} mm rms")


@app.command("zfit")
def calibrate_zfit_cmd(
    source: Annotated[str, typer.Argument(help="Frames of a marker moved at constant height.")],
    calib: Annotated[Path, typer.Option("--calib", help="camera_info YAML (intrinsics).")],
    height: Annotated[
        float, typer.Option("--height", help="The marker's true height above the floor, m.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Where to write the correction.")],
    extrinsics: Annotated[
        Path | None, typer.Option("--extrinsics", help="world_T_camera file.")
    ] = None,
    outer: Annotated[
        float | None, size_option("--outer", f"Marker outer diameter, m.  {DRONE_OUTER_HELP}")
    ] = None,
    inner: Annotated[
        float | None, size_option("--inner", f"Marker inner diameter, m.  {DRONE_INNER_HELP}")
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Fit the paper's z correction surface across the field (and report what it still gains)."""
    from navlab.apps.calibrate import fit_z_correction

    result = run(
        lambda: fit_z_correction(
            source, calib, extrinsics, height, output, outer_m=outer, inner_m=inner
        )
    )
    if as_json:
        emit(result)
    else:
        err_console.print(
            f"wrote {output}: mean |z error| {result['z_mean_abs_before_m'] * 1e3:.1f} mm → "
            f"{result['z_mean_abs_after_m'] * 1e3:.1f} mm over {result['readings']} readings"
        )
