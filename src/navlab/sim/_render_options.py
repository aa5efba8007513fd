"""The renderer's sensor and quality options: :class:`RenderOptions`.

Noise, lighting, vignetting, exposure (motion blur), JPEG round trip, supersampling,
black and white levels and the noise bank, each checked on construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["RenderOptions"]


@dataclass(frozen=True, slots=True)
class RenderOptions:
    """How a camera turns light into DN.

    Parameters
    ----------
    noise_sigma_dn : float
        Signal-independent (read) noise, DN 1σ (2.0).
    shot_noise_dn : float
        Signal-dependent noise variance per DN of signal above black, DN (0.02: 2.8 DN
        1σ total on white paper at 200 DN).
    floor_texture : bool
        Draw the floor's tiles and mottling; False gives a uniform floor.
    lighting_amplitude : float
        Peak relative deviation of the smooth uneven illumination, 0..1 (0.15); an
        image-space pattern, fixed per renderer by ``bank_seed``.
    vignetting : float
        Relative darkening at the farthest image corner, 0..1 (0.3), falling off as r².
    exposure_s : float
        Exposure time for motion blur, s (0.008; 0 disables blur).
    jpeg_quality : int or None
        JPEG round-trip quality 1..100 (MJPEG webcams), or None for none.
    supersampling : int
        Sub-pixel samples per pixel side for objects, 1..16 (4 → 16 rays per pixel).
    white_dn : float
        DN of a perfect white surface at unit gain, above ``black_dn`` (235).
    black_dn : float
        Sensor black level, DN (4).
    max_blur_steps : int
        Cap on the sub-exposure positions per ray sample (4). The exposure is cut into
        ``supersampling² × steps`` slots spread over the sub-pixel samples, with
        enough steps to keep positions ≤ 0.5 px apart (one step up to 7.5 px of blur
        at the default supersampling).
    bank_seed : int
        Seed of the noise bank and of the lighting pattern (fixed per renderer).
    bank_size : int
        Frames in the noise bank (4).

    Raises
    ------
    ValueError
        If a parameter is out of range (named in the message).
    """

    noise_sigma_dn: float = 2.0
    shot_noise_dn: float = 0.02
    floor_texture: bool = True
    lighting_amplitude: float = 0.15
    vignetting: float = 0.3
    exposure_s: float = 0.008
    jpeg_quality: int | None = None
    supersampling: int = 4
    white_dn: float = 235.0
    black_dn: float = 4.0
    max_blur_steps: int = 4
    bank_seed: int = 0
    bank_size: int = 4

    def __post_init__(self) -> None:
        for name in ("noise_sigma_dn", "shot_noise_dn", "exposure_s", "black_dn"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
            object.__setattr__(self, name, value)
        for name in ("lighting_amplitude", "vignetting"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f"{name} must be in [0, 1), got {value}")
            object.__setattr__(self, name, value)
        white = float(self.white_dn)
        if not (math.isfinite(white) and white > 0.0):
            raise ValueError(f"white_dn must be finite and > 0, got {self.white_dn}")
        object.__setattr__(self, "white_dn", white)
        object.__setattr__(self, "floor_texture", bool(self.floor_texture))
        if self.jpeg_quality is not None:
            _check_int(self.jpeg_quality, "jpeg_quality", 1, 100)
        _check_int(self.supersampling, "supersampling", 1, 16)
        _check_int(self.max_blur_steps, "max_blur_steps", 1, 256)
        _check_int(self.bank_size, "bank_size", 1, 64)
        _check_int(self.bank_seed, "bank_seed", 0, 2**63 - 1)


def _check_int(value: object, name: str, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in {lo}..{hi}, got {value!r}")
