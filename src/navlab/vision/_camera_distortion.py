"""Lens distortion models of the camera: :class:`DistortionModel` and typical coefficients.

The three models ROS and OpenCV share (``plumb_bob``, ``rational_polynomial``,
``equidistant``) with their coefficient counts, and :func:`default_coefficients`, those of
a cheap wide-angle USB camera.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["DistortionModel", "default_coefficients"]


class DistortionModel(Enum):
    """Lens distortion models, named as in ROS ``CameraInfo.distortion_model``.

    Attributes
    ----------
    PLUMB_BOB
        Radial-tangential (Brown–Conrady), 5 coefficients (k1, k2, p1, p2, k3).
    RATIONAL_POLYNOMIAL
        OpenCV rational model, 8 coefficients (k1, k2, p1, p2, k3, k4, k5, k6).
    EQUIDISTANT
        Kannala–Brandt fisheye (``cv2.fisheye``), 4 coefficients (k1, k2, k3, k4).
    """

    PLUMB_BOB = "plumb_bob"
    RATIONAL_POLYNOMIAL = "rational_polynomial"
    EQUIDISTANT = "equidistant"

    @property
    def n_coefficients(self) -> int:
        """Number of distortion coefficients of the model (5, 8 or 4)."""
        return {"plumb_bob": 5, "rational_polynomial": 8, "equidistant": 4}[self.value]


def default_coefficients(model: DistortionModel) -> tuple[float, ...]:
    """Distortion coefficients of a typical cheap wide-angle USB camera for ``model``.

    Parameters
    ----------
    model : DistortionModel
        The distortion model.

    Returns
    -------
    tuple of float
        ``PLUMB_BOB``: (k1, k2, p1, p2, k3) = (−0.25, 0.06, 0, 0, 0), mild barrel
        distortion that stays monotonic well past the corners of a 95° image;
        ``RATIONAL_POLYNOMIAL``: the same with k4 = k5 = k6 = 0; ``EQUIDISTANT``:
        zeros (an ideal equidistant fisheye lens, r = f·θ).
    """
    if model is DistortionModel.PLUMB_BOB:
        return (-0.25, 0.06, 0.0, 0.0, 0.0)
    if model is DistortionModel.RATIONAL_POLYNOMIAL:
        return (-0.25, 0.06, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return (0.0, 0.0, 0.0, 0.0)
