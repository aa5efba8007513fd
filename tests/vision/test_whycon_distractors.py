"""Look-alikes: nothing but WhyCon markers may be reported.

Real photographs we did not make (the images that ship with scikit-image and
matplotlib: text, coins, a clock, gravel, grass, brick, faces, a rocket, cells, …) at
three scales, and a screen capture drawn here the way desktops are: windows, text in
several fonts and sizes, and the round icons a user interface is full of (radio
buttons, spinners, donut charts, record buttons, bullseyes, power and info icons,
clocks), anti-aliased and JPEG-compressed. Rings whose diameter ratio is within 25 %
of WhyCon's are markers by definition and are not drawn.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.vision import WhyconDetector, detect_markers


def _photographs() -> list[Path]:
    import matplotlib
    import skimage

    skimage_data = Path(skimage.__file__).parent / "data"
    photos = sorted(p for p in skimage_data.iterdir() if p.suffix in (".png", ".jpg"))
    sample = Path(matplotlib.__file__).parent / "mpl-data" / "sample_data"
    photos += [sample / "grace_hopper.jpg", sample / "logo2.png"]
    return [p for p in photos if p.is_file()]


def _reported(image: NDArray[np.uint8]) -> int:
    """Markers reported by a stateless search and by a tracking detector over three frames."""
    count = len(detect_markers(image))
    detector = WhyconDetector()
    for _ in range(3):
        count += len(detector.detect(image))
    return count


@pytest.mark.parametrize("path", _photographs(), ids=lambda p: p.name)
def test_real_photographs_give_nothing(path: Path) -> None:
    """At full, half and quarter size (look-alikes of every size): no marker."""
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert image is not None
    for scale in (1.0, 0.5, 0.25):
        small = (
            image
            if scale == 1.0
            else cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        )
        assert _reported(np.ascontiguousarray(small)) == 0, scale


def _icon(canvas: NDArray[np.uint8], kind: str, x: int, y: int, r: int) -> None:
    """Draw one user-interface icon of radius ``r`` px centred at (x, y), dark on light."""
    dark, light = 40, 235
    aa = cv2.LINE_AA
    thick = max(1, round(0.18 * r))
    if kind == "radio":  # a thin ring
        cv2.circle(canvas, (x, y), r, dark, thick, aa)
    elif kind == "radio on":  # a thin ring with a dot
        cv2.circle(canvas, (x, y), r, dark, thick, aa)
        cv2.circle(canvas, (x, y), max(1, r // 2), dark, -1, aa)
    elif kind == "record":
        cv2.circle(canvas, (x, y), r, dark, -1, aa)
    elif kind.startswith("donut"):  # a thick ring of the given inner/outer ratio
        ratio = float(kind.split()[1])
        cv2.circle(canvas, (x, y), r, dark, -1, aa)
        cv2.circle(canvas, (x, y), max(1, round(ratio * r)), light, -1, aa)
    elif kind == "bullseye":
        for k, c in enumerate((dark, light, dark, light)):
            cv2.circle(canvas, (x, y), max(1, round(r * (1.0 - 0.25 * k))), c, -1, aa)
    elif kind == "spinner":  # a ring with a gap
        cv2.ellipse(canvas, (x, y), (r, r), 0, 40, 320, dark, thick, aa)
    elif kind == "power":
        cv2.ellipse(canvas, (x, y), (r, r), -90, 35, 325, dark, thick, aa)
        cv2.line(canvas, (x, y - r), (x, y), dark, thick, aa)
    elif kind == "info":
        cv2.circle(canvas, (x, y), r, dark, -1, aa)
        cv2.line(canvas, (x, y - r // 6), (x, y + r // 2), light, max(1, r // 4), aa)
        cv2.circle(canvas, (x, y - r // 2), max(1, r // 8), light, -1, aa)
    elif kind == "clock":
        cv2.circle(canvas, (x, y), r, dark, thick, aa)
        cv2.line(canvas, (x, y), (x, y - int(0.7 * r)), dark, thick, aa)
        cv2.line(canvas, (x, y), (x + int(0.5 * r), y), dark, thick, aa)
    elif kind == "avatar":  # a dark disc with a light head and shoulders
        cv2.circle(canvas, (x, y), r, dark, -1, aa)
        cv2.circle(canvas, (x, y - r // 4), max(1, r // 3), light, -1, aa)
        cv2.ellipse(canvas, (x, y + r), (r // 2 + 1, r // 2 + 1), 0, 180, 360, light, -1, aa)


ICONS = (
    "radio",
    "radio on",
    "record",
    "donut 0.2",
    "donut 0.6",
    "donut 0.7",
    "bullseye",
    "spinner",
    "power",
    "info",
    "clock",
    "avatar",
)


def _screen_capture(rng: np.random.Generator) -> NDArray[np.uint8]:
    """A 1280×720 desktop: wallpaper, windows with title bars, text and round icons."""
    h, w = 720, 1280
    yy, xx = np.mgrid[0:h, 0:w]
    screen = (90 + 60 * xx / w + 30 * np.sin(yy / 90.0) + rng.normal(0, 3, (h, w))).astype(np.uint8)
    fonts = (cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_PLAIN)
    words = ("Open", "Save", "0.00 %", "@home", "Q&A", "cooloo", "OOO", "e-mail", "100", "O_o")
    for _ in range(6):
        x0, y0 = int(rng.integers(0, w - 420)), int(rng.integers(0, h - 300))
        ww, hh = int(rng.integers(260, 420)), int(rng.integers(160, 300))
        cv2.rectangle(screen, (x0, y0), (x0 + ww, y0 + hh), 238, -1)
        cv2.rectangle(screen, (x0, y0), (x0 + ww, y0 + 22), 200, -1)
        for k, kind in enumerate(("record", "radio", "radio on")):
            _icon(screen, kind, x0 + ww - 14 - 20 * k, y0 + 11, 6)
        line = y0 + 44
        while line < y0 + hh - 10:
            x = x0 + 8
            while x < x0 + ww - 60:
                word = words[int(rng.integers(len(words)))]
                font = fonts[int(rng.integers(len(fonts)))]
                scale = float(rng.choice([0.35, 0.5, 0.7, 1.0]))
                cv2.putText(screen, word, (x, line), font, scale, 30, 1, cv2.LINE_AA)
                x += int(cv2.getTextSize(word, font, scale, 1)[0][0]) + 10
            line += int(rng.integers(16, 30))
        for _ in range(5):
            kind = ICONS[int(rng.integers(len(ICONS)))]
            r = int(rng.integers(4, 24))
            _icon(
                screen,
                kind,
                int(rng.integers(x0 + r + 2, x0 + ww - r - 2)),
                int(rng.integers(y0 + 30 + r, y0 + hh - r - 2)),
                r,
            )
    # the dock: a row of large icons on the wallpaper
    for k, kind in enumerate(ICONS):
        _icon(screen, kind, 60 + 100 * k, h - 40, 26 + 4 * (k % 3))
    ok, data = cv2.imencode(".jpg", screen, [cv2.IMWRITE_JPEG_QUALITY, 85])
    assert ok
    return np.asarray(cv2.imdecode(data, cv2.IMREAD_GRAYSCALE), dtype=np.uint8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_screen_captures_give_nothing(seed: int) -> None:
    """Text, windows and round icons of 8–60 px, anti-aliased and JPEG'd: no marker."""
    screen = _screen_capture(np.random.default_rng(seed))
    for scale in (1.0, 0.5):
        image = (
            screen
            if scale == 1.0
            else cv2.resize(screen, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        )
        assert _reported(np.ascontiguousarray(image)) == 0


def test_icons_of_the_markers_ratio_are_markers() -> None:
    """The control: a donut of WhyCon's ratio drawn the same way is found."""
    canvas = np.full((120, 120), 235, dtype=np.uint8)
    _icon(canvas, f"donut {50 / 122}", 60, 60, 24)
    (found,) = detect_markers(canvas)
    assert math.dist(found.center_px, (60.0, 60.0)) < 0.5
