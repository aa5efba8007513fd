"""``navlab markers``: printable markers at true size."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from navlab.cli._common import (
    err_console,
    run,
)
from navlab.errors import InputError

__all__ = ["app"]

app = typer.Typer(help="Printable markers.", no_args_is_help=True)


@app.command("make")
def markers_make(
    output: Annotated[Path, typer.Option("-o", "--output", help="FILE.pdf or FILE.png")],
    outer: Annotated[float, typer.Option("--outer", help="Outer diameter of the ring, m.")] = 0.122,
    inner: Annotated[
        float, typer.Option("--inner", help="Diameter of the white centre, m.")
    ] = 0.050,
    marker_id: Annotated[
        int | None, typer.Option("--id", help="WhyCode identity (needs --bits).")
    ] = None,
    bits: Annotated[int | None, typer.Option("--bits", help="WhyCode bits (2..16).")] = None,
    dpi: Annotated[int, typer.Option("--dpi", min=72, max=2400, help="PNG resolution.")] = 600,
) -> None:
    """Write a printable WhyCon (or WhyCode) marker at true size: print at 100 %."""
    from navlab.vision.printing import save_marker
    from navlab.vision.whycode import whycode_texture

    def go() -> Path:
        texture = None
        if (marker_id is None) != (bits is None):
            raise InputError("--id and --bits go together (a WhyCode marker needs both)")
        if marker_id is not None and bits is not None:
            texture = whycode_texture(marker_id, bits, 1024, paper_scale=1.0)
        caption = (
            None
            if texture is None
            else f"WhyCode id {marker_id} ({bits} bits), outer {outer * 1000:.0f} mm"
        )
        return save_marker(
            output, outer_m=outer, inner_m=inner, code_texture=texture, caption=caption, dpi=dpi
        )

    path = run(go)
    err_console.print(f"wrote {path}: print it at 100 % (actual size) and check the 50 mm bar")
