"""What a render gives: the image and each marker's ground truth.

:class:`RenderedFrame` (the uint8 frame) and :class:`MarkerTruth` (where a marker really
is, in the world and in the image, and whether the camera sees it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["MarkerTruth", "RenderedFrame"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class MarkerTruth:
    """Where a marker really is, in the world and in the image.

    Attributes
    ----------
    id : int
        The marker's id.
    center_px : ndarray of shape (2,)
        Projection of the marker's 3-D centre through the full lens model, px (not the
        centroid of its ellipse, which perspective shifts); NaN behind the camera.
    position_m : ndarray of shape (3,)
        Centre in the world frame, m.
    world_R_marker : ndarray of shape (3, 3)
        Orientation.
    visible : bool
        The centre is in front of the camera, inside the lens model's valid range,
        inside the image, and the printed side faces the camera. Occlusion by other
        objects is not considered.
    """

    id: int
    center_px: FloatArray
    position_m: FloatArray
    world_R_marker: FloatArray
    visible: bool


@dataclass(frozen=True, slots=True, eq=False)
class RenderedFrame:
    """One rendered image with its ground truth.

    Attributes
    ----------
    image : ndarray of shape (H, W), uint8
        The grey frame (a new array, owned by the caller).
    truth : tuple of MarkerTruth
        One entry per scene marker, in scene order.
    """

    image: NDArray[np.uint8]
    truth: tuple[MarkerTruth, ...]
