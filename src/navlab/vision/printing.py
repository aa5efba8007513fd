"""Printable markers at true size: WhyCon rings and WhyCode markers as PDF or PNG.

The marker sits centred on a white page with a 50 mm scale bar and a caption, so a
user can check with a ruler that the printer did not scale it (print at 100 %,
"actual size"). PDF output is vector for plain WhyCon markers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle
from numpy.typing import NDArray

from navlab.errors import InputError
from navlab.files import atomic_target
from navlab.vision.whycode import PRINT_MARGIN_M

__all__ = ["save_marker"]

_MM_PER_INCH = 25.4


def save_marker(
    path: str | Path,
    *,
    outer_m: float = 0.122,
    inner_m: float = 0.050,
    code_texture: NDArray[np.uint8] | None = None,
    caption: str | None = None,
    dpi: int = 600,
) -> Path:
    """Write one marker at true size.

    Parameters
    ----------
    path : str or Path
        ``.pdf`` or ``.png`` (format from the suffix).
    outer_m, inner_m : float
        Outer diameter of the black ring and diameter of the white centre, m.
    code_texture : ndarray of shape (S, S), uint8, optional
        A WhyCode marker image covering exactly the outer diameter (drawn as a raster
        instead of the plain ring).
    caption : str, optional
        Text under the marker (default: its dimensions).
    dpi : int
        Resolution of PNG output (and of the raster in PDF), dots per inch.

    Raises
    ------
    InputError
        Unknown suffix, bad diameters, or the file cannot be written.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".pdf", ".png"):
        raise InputError(f"-o {p}: the marker file must end in .pdf or .png")
    if not 0.0 < inner_m < outer_m:
        raise InputError(
            f"--inner ({inner_m} m) must be positive and smaller than --outer ({outer_m} m)"
        )
    outer_mm = outer_m * 1000.0
    margin_mm = PRINT_MARGIN_M * 1000.0
    width_mm = max(outer_mm + 2 * margin_mm, 80.0)
    height_mm = outer_mm + 2 * margin_mm + 25.0
    fig = Figure(figsize=(width_mm / _MM_PER_INCH, height_mm / _MM_PER_INCH))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(0.0, width_mm)
    ax.set_ylim(0.0, height_mm)
    ax.set_aspect("equal")
    ax.axis("off")
    cx, cy = width_mm / 2, height_mm - margin_mm - outer_mm / 2
    if code_texture is None:
        ax.add_patch(Circle((cx, cy), outer_mm / 2, facecolor="black", edgecolor="none"))
        ax.add_patch(Circle((cx, cy), inner_m * 500.0, facecolor="white", edgecolor="none"))
    else:
        tex = np.asarray(code_texture, dtype=np.uint8)
        if tex.ndim != 2 or tex.shape[0] != tex.shape[1]:
            raise InputError("code texture must be a square grayscale image")
        half = outer_mm / 2
        extent = (cx - half, cx + half, cy - half, cy + half)
        ax.imshow(tex, cmap="gray", vmin=0, vmax=255, extent=extent, interpolation="nearest")
    bar_y = 12.0
    ax.add_patch(
        Rectangle((width_mm / 2 - 25.0, bar_y), 50.0, 2.0, facecolor="black", edgecolor="none")
    )
    text = caption or f"WhyCon marker: outer {outer_mm:.0f} mm, inner {inner_m * 1000:.0f} mm"
    ax.text(width_mm / 2, bar_y + 5.0, text, ha="center", va="bottom", fontsize=7)
    ax.text(
        width_mm / 2,
        bar_y - 2.0,
        "50 mm: print at 100 % (actual size)",
        ha="center",
        va="top",
        fontsize=6,
    )
    try:
        with atomic_target(p) as tmp:
            fig.savefig(tmp, dpi=dpi, format=suffix.lstrip("."))
    except OSError as err:
        raise InputError(f"cannot write {p}: {err.strerror or err}") from err
    return p
