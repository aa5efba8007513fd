"""The measured size of a marker, unbiased across blur, tone curve, contrast and size.

The frames come from a second, deliberately simple renderer written here, sharing no
code with ``navlab.sim.render``: a marker facing the camera is a ring of known radius
in pixels, drawn on a fine grid (8 × 8 samples per pixel), blurred there by a Gaussian
(the lens), averaged to pixels (the sensor), optionally encoded by a power-law tone
curve, with noise. The truth is the ring's outer radius in pixels; the detector's
apparent radius is √(a·b) of its outer ellipse. Range is inversely proportional to it,
so a relative size error is the relative range error (with opposite sign).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy import ndimage

from navlab.vision import WhyconConfig, WhyconDetector, detect_markers

RATIO = 20.0 / 55.0  # the paper's 55/20 mm markers
SS = 8  # samples per pixel side


def _render(
    radius_px: float,
    blur_px: float,
    rng: np.random.Generator,
    *,
    gamma: float = 1.0,
    ink: float = 0.04,
    paper: float = 1.0,
    floor: float = 0.6,
    paper_half_px: float | None = None,
    noise_dn: float = 3.0,
) -> tuple[NDArray[np.uint8], tuple[float, float]]:
    """One marker at a random sub-pixel position in a small frame; returns (frame, centre).

    ``paper_half_px`` is the half-side of the square paper the ring is printed on (None:
    paper as far as the frame goes). Linear light: floor, paper and ink albedo; the
    frame's grey is 230·light^(1/gamma) + noise.
    """
    half = math.ceil(2.4 * radius_px + 4.0 * blur_px + 6.0)
    size = 2 * half + 1
    centre = (half + rng.uniform(-0.5, 0.5), half + rng.uniform(-0.5, 0.5))
    fine = (np.arange(size * SS) + 0.5) / SS - 0.5  # sample positions, px
    x = fine[None, :] - centre[0]
    y = fine[:, None] - centre[1]
    r = np.hypot(x, y)
    light = np.full(r.shape, floor)
    if paper_half_px is None:
        light[:] = paper
    else:
        light[np.maximum(np.abs(x), np.abs(y)) <= paper_half_px] = paper
    light[(r < radius_px) & (r >= RATIO * radius_px)] = ink
    light = ndimage.gaussian_filter(light, blur_px * SS, mode="nearest", truncate=5.0)
    light = light.reshape(size, SS, size, SS).mean(axis=(1, 3))
    grey = 230.0 * light ** (1.0 / gamma) + rng.normal(0.0, noise_dn, light.shape)
    return np.clip(np.rint(grey), 0, 255).astype(np.uint8), centre


def _size_errors(
    radii: tuple[float, ...], blur_px: float, *, per_size: int = 6, seed: int = 0, **kwargs: object
) -> list[float]:
    """Relative errors of the apparent outer radius, one per rendered marker found."""
    rng = np.random.default_rng(seed)
    config = WhyconConfig(
        outer_m=0.055,
        inner_m=0.020,
        gamma=float(kwargs.pop("config_gamma", 1.0)),  # type: ignore[arg-type]
    )
    errors = []
    for radius in radii:
        for _ in range(per_size):
            frame, centre = _render(radius, blur_px, rng, **kwargs)  # type: ignore[arg-type]
            found = [
                d for d in detect_markers(frame, config)
                if math.dist(d.center_px, centre) < 1.0
            ]  # fmt: skip
            if found:
                a, b = found[0].axes_px
                errors.append(math.sqrt(a * b) / radius - 1.0)
    return errors


@pytest.mark.parametrize("blur_px", [0.5, 1.0, 1.5])
def test_size_unbiased_across_blur(blur_px: float) -> None:
    """8–40 px markers on white: mean size error ≤ 0.3 % per blur, each under 3 %.

    At σ = 1.5 px an 8 px marker's 3 px centre is blurred away (not found): from 10 px.
    """
    radii = (4.0, 5.0, 6.5, 9.0, 13.0, 20.0) if blur_px < 1.5 else (5.0, 6.5, 9.0, 13.0, 20.0)
    errors = _size_errors(radii, blur_px, paper_half_px=None)
    assert len(errors) >= 0.8 * 6 * len(radii)
    assert abs(float(np.mean(errors))) <= 0.003
    assert float(np.max(np.abs(errors))) <= 0.03


@pytest.mark.parametrize("blur_px", [0.5, 1.0, 1.5])
def test_size_unbiased_on_square_paper(blur_px: float) -> None:
    """Printed with a 15 mm margin (square paper 1.55 × the ring) on a mid-grey floor: ≤ 0.3 %."""
    radii = (5.0, 6.5, 9.0, 13.0, 20.0)
    errors: list[float] = []
    for radius in radii:
        errors += _size_errors((radius,), blur_px, paper_half_px=1.55 * radius, seed=int(radius))
    assert len(errors) >= 0.8 * 6 * len(radii)
    assert abs(float(np.mean(errors))) <= 0.003


@pytest.mark.parametrize(
    ("gamma", "ink", "paper"), [(2.2, 0.04, 1.0), (1.0, 0.3, 1.0), (1.0, 0.04, 0.5)]
)
def test_size_unbiased_for_tone_and_contrast(gamma: float, ink: float, paper: float) -> None:
    """An sRGB-like tone curve (configured), grey ink, greyish paper: still ≤ 0.3 %."""
    errors = _size_errors(
        (5.0, 9.0, 15.0), 1.0, gamma=gamma, config_gamma=gamma, ink=ink, paper=paper, floor=0.3
    )
    assert len(errors) >= 15
    assert abs(float(np.mean(errors))) <= 0.003


def test_unconfigured_tone_curve_is_not_silently_accepted() -> None:
    """The tone curve matters: blurred gamma-2.2 frames measured as linear are caught.

    They are rejected (their fitted ratio is off) or, for large markers, measured off
    by more than 0.3 %.
    """
    errors = _size_errors((9.0, 15.0, 30.0), 1.0, gamma=2.2, config_gamma=1.0, floor=0.3)
    assert len(errors) < 15 or abs(float(np.mean(errors))) > 0.003


def test_tracking_keeps_the_fresh_measurements_accuracy() -> None:
    """Markers followed by their template are located as well as when measured afresh."""
    config = WhyconConfig(outer_m=0.055, inner_m=0.020)
    fresh_err, tracked_err, fresh_size, tracked_size = [], [], [], []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        for radius, blur in ((9.0, 1.0), (6.0, 0.7)):
            frame, centre = _render(radius, blur, rng, paper_half_px=1.55 * radius)
            (fresh,) = detect_markers(frame, config)
            detector = WhyconDetector(config)
            for _ in range(6):
                (tracked,) = detector.detect(frame)
            assert tracked.tracked
            fresh_err.append(math.dist(fresh.center_px, centre))
            tracked_err.append(math.dist(tracked.center_px, centre))
            fresh_size.append(math.sqrt(fresh.axes_px[0] * fresh.axes_px[1]) / radius - 1.0)
            tracked_size.append(math.sqrt(tracked.axes_px[0] * tracked.axes_px[1]) / radius - 1.0)
    assert float(np.mean(tracked_err)) <= min(float(np.mean(fresh_err)) + 0.002, 0.015)
    assert float(np.max(tracked_err)) < 0.03
    assert abs(float(np.mean(tracked_size))) <= 0.001
    assert float(np.std(tracked_size)) <= 1.2 * float(np.std(fresh_size)) + 1e-4
