"""``navlab detect``: WhyCon markers (and ArUco tags) in frames, optionally their 3D positions."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from navlab.cli._common import (
    DRONE_INNER_HELP,
    DRONE_OUTER_HELP,
    JsonFlag,
    emit,
    ensure_kernels,
    err_console,
    run,
    say,
    size_option,
)

__all__ = ["detect"]


def detect(
    source: Annotated[
        str, typer.Argument(help="Camera index or /dev/videoN, video, image, folder or glob.")
    ],
    calib: Annotated[
        Path | None, typer.Option("--calib", help="ROS camera_info YAML: adds position_m.")
    ] = None,
    outer: Annotated[
        float | None,
        size_option("--outer", f"Outer diameter of the markers, m.  {DRONE_OUTER_HELP}"),
    ] = None,
    inner: Annotated[
        float | None, size_option("--inner", f"Inner (white) diameter, m.  {DRONE_INNER_HELP}")
    ] = None,
    bits: Annotated[
        int, typer.Option("--bits", help="WhyCode bits to decode ids (0: plain WhyCon; 2..16).")
    ] = 0,
    frames: Annotated[
        int | None, typer.Option("--frames", min=1, help="Stop after this many frames.")
    ] = None,
    annotate: Annotated[
        Path | None, typer.Option("--annotate", help="Write the last frame, annotated.")
    ] = None,
    aruco: Annotated[
        str | None,
        typer.Option(
            "--aruco",
            help="Also detect ArUco tags of this OpenCV dictionary (4X4_50, 6X6_250, "
            "APRILTAG_36H11, ...): adds tags to each frame.",
        ),
    ] = None,
    tag_size: Annotated[
        float | None,
        size_option(
            "--tag-size", "Side of the tags' black square, m (with --aruco; default 0.15)."
        ),
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Detect WhyCon markers in frames; with --calib, also their 3D position in the camera frame.

    With --aruco, ArUco tags too: corners, and with --calib their pose (camera frame).
    """
    from navlab.apps.detect import run_detect

    def go() -> Any:
        ensure_kernels(warm=False)
        return run_detect(
            source,
            calib=calib,
            outer_m=outer,
            inner_m=inner,
            identity_bits=bits,
            max_frames=frames,
            annotate_path=annotate,
            on_camera=lambda text: say("camera", text, quiet=as_json),
            aruco=aruco,
            tag_size_m=tag_size,
        )

    result = run(go)
    if as_json:
        emit(result.to_json())
        return
    for frame in result.frames:
        tags = frame.get("tags")
        counted = "" if tags is None else f", {len(tags)} tag(s)"
        err_console.print(
            f"frame {frame['seq']} t={frame['t']:.3f} s: {len(frame['markers'])} marker(s){counted}"
        )
        for m in frame["markers"]:
            pos = (
                ""
                if m["position_m"] is None
                else "  at " + ", ".join(f"{v:.3f}" for v in m["position_m"]) + " m"
            )
            ident = "" if m["id"] is None else f"  id {m['id']}"
            err_console.print(
                f"  ({m['center_px'][0]:.2f}, {m['center_px'][1]:.2f}) px{ident}{pos}"
            )
        for tag in tags or ():
            u, v = (sum(c[i] for c in tag["corners_px"]) / 4 for i in (0, 1))
            pos = (
                ""
                if tag["position_m"] is None
                else "  at " + ", ".join(f"{x:.3f}" for x in tag["position_m"]) + " m"
            )
            err_console.print(f"  tag {tag['id']} ({u:.2f}, {v:.2f}) px{pos}")
