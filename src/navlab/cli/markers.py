"""``navlab markers``: printable markers at true size."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from navlab.cli._common import (
    DRONE_INNER_HELP,
    DRONE_OUTER_HELP,
    REFERENCE_INNER_HELP,
    REFERENCE_OUTER_HELP,
    err_console,
    run,
    size_option,
)
from navlab.errors import InputError

__all__ = [
    "DRONE_INNER_HELP",
    "DRONE_OUTER_HELP",
    "REFERENCE_INNER_HELP",
    "REFERENCE_OUTER_HELP",
    "app",
]


app = typer.Typer(help="Printable markers.", no_args_is_help=True)


@app.command("make")
def markers_make(
    output: Annotated[Path, typer.Option("-o", "--output", help="FILE.pdf or FILE.png")],
    outer: Annotated[
        float | None, size_option("--outer", f"Outer diameter of the ring, m.  {DRONE_OUTER_HELP}")
    ] = None,
    inner: Annotated[
        float | None,
        size_option("--inner", f"Diameter of the white centre, m.  {DRONE_INNER_HELP}"),
    ] = None,
    marker_id: Annotated[
        int | None, typer.Option("--id", help="WhyCode identity (needs --bits).")
    ] = None,
    bits: Annotated[int | None, typer.Option("--bits", help="WhyCode bits (2..16).")] = None,
    dpi: Annotated[int, typer.Option("--dpi", min=72, max=2400, help="PNG resolution.")] = 600,
) -> None:
    """Write a printable WhyCon (or WhyCode) marker at true size: print at 100 %."""
    from navlab.config import marker_sizes
    from navlab.vision.printing import save_marker
    from navlab.vision.whycode import whycode_texture

    def go() -> Path:
        marker = marker_sizes(outer, inner)
        texture = None
        if (marker_id is None) != (bits is None):
            raise InputError("--id and --bits go together (a WhyCode marker needs both)")
        if marker_id is not None and bits is not None:
            texture = whycode_texture(marker_id, bits, 1024, paper_scale=1.0)
        caption = (
            None
            if texture is None
            else f"WhyCode id {marker_id} ({bits} bits), outer {marker.outer_m * 1000:.0f} mm"
        )
        return save_marker(
            output,
            outer_m=marker.outer_m,
            inner_m=marker.inner_m,
            code_texture=texture,
            caption=caption,
            dpi=dpi,
        )

    path = run(go)
    err_console.print(f"wrote {path}: print it at 100 % (actual size) and check the 50 mm bar")
