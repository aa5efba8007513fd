"""From detections to 3D: marker positions in the camera and world frames.

:class:`MarkerLocalizer` takes WhyCon detections (pixels, distorted) and a calibrated
camera and returns, per marker, its 3D centre and normal in the camera frame, the
pixel where that true centre projects (perspective moves the ellipse centre off it),
the world position through ``world_T_camera``, and the two-fold ambiguity resolved by
the inner disc. Only the ellipse's points are undistorted, never the image.

The camera measures a marker's bearing far better than its range (range comes from
apparent size): ``bearing`` and ``range_sigma_m`` let an estimator weigh them apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from navlab.vision.camera import CameraModel, project_points, undistort_points
from navlab.vision.geometry import circle_poses_from_conic, fit_conic
from navlab.vision.whycon import MarkerDetection

__all__ = ["MarkerLocalizer", "MarkerObservation", "whycon_units"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class MarkerObservation:
    """One marker located in 3D.

    Attributes
    ----------
    detection : MarkerDetection
    position_cam_m : ndarray of shape (3,)
        Centre in the camera frame (x right, y down, z forward), m.
    normal_cam : ndarray of shape (3,)
        Marker normal in the camera frame, pointing at the camera.
    position_world_m : ndarray of shape (3,)
        Centre in the world frame (``world_T_camera`` applied), m.
    center_px : ndarray of shape (2,)
        Where the 3D centre projects (with distortion), px.
    bearing_cam : ndarray of shape (3,)
        Unit ray from the camera to the marker centre (camera frame).
    range_m : float
        Distance from the camera, m.
    range_sigma_m : float
        1σ range error from a 0.1 px error of the apparent diameter, m.
    ambiguity : float
        How clearly the inner disc chose between the two poses, 0..1 (0 undecided).
    alternative_cam_m : ndarray of shape (3,)
        The other pose's centre, camera frame, m.
    """

    detection: MarkerDetection
    position_cam_m: FloatArray
    normal_cam: FloatArray
    position_world_m: FloatArray
    center_px: FloatArray
    bearing_cam: FloatArray
    range_m: float
    range_sigma_m: float
    ambiguity: float
    alternative_cam_m: FloatArray


def whycon_units(position_cam_m: FloatArray) -> FloatArray:
    """The paper's "WhyCon coordinates": x = depth, y = −x_cam, z = −y_cam (same units)."""
    p = np.asarray(position_cam_m, dtype=np.float64)
    return np.array([p[2], -p[0], -p[1]])


class MarkerLocalizer:
    """Locates detected markers of a known outer diameter with a calibrated camera.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics, distortion and ``world_T_camera``.
    outer_m : float
        Outer diameter of the markers' black ring, m.
    samples : int
        Points sampled on each detected ellipse before undistortion.
    """

    def __init__(self, camera: CameraModel, outer_m: float, *, samples: int = 24) -> None:
        if not outer_m > 0.0:
            raise ValueError(f"outer_m must be positive, got {outer_m}")
        self.camera = camera
        self.outer_m = outer_m
        self.samples = samples
        self._world_T_camera = camera.world_T_camera

    def locate(
        self, detection: MarkerDetection, *, outer_m: float | None = None
    ) -> MarkerObservation | None:
        """3D pose of one detection (None if its ellipse cannot be a circle seen from the front)."""
        radius = 0.5 * (outer_m or self.outer_m)
        pts_px = np.vstack(
            (detection.outer_ellipse_points(self.samples), detection.inner_center_px)
        )
        undistorted = undistort_points(self.camera, pts_px)  # one call: ellipse + inner centre
        pts, inner = undistorted[:-1], undistorted[-1]
        try:
            a, b = circle_poses_from_conic(fit_conic(pts), radius)
        except (ValueError, np.linalg.LinAlgError):
            return None
        da = float(np.linalg.norm(a.position_m[:2] / a.position_m[2] - inner))
        db = float(np.linalg.norm(b.position_m[:2] / b.position_m[2] - inner))
        best, other = (a, b) if da <= db else (b, a)
        spread = abs(da - db) / max(da + db, 1e-12)
        p_cam = best.position_m
        rng = float(np.linalg.norm(p_cam))
        bearing = p_cam / rng
        diameter_px = 2.0 * float(np.sqrt(detection.axes_px[0] * detection.axes_px[1]))
        sigma = rng * 0.1 / max(diameter_px, 1e-9)
        world = self._world_T_camera[:3, :3] @ p_cam + self._world_T_camera[:3, 3]
        center = project_points(self.camera, (world,))[0]
        return MarkerObservation(
            detection=detection,
            position_cam_m=p_cam,
            normal_cam=best.normal,
            position_world_m=world,
            center_px=center,
            bearing_cam=bearing,
            range_m=rng,
            range_sigma_m=sigma,
            ambiguity=float(spread) if not math.isnan(spread) else 0.0,
            alternative_cam_m=other.position_m,
        )

    def locate_all(
        self, detections: tuple[MarkerDetection, ...] | list[MarkerDetection]
    ) -> list[MarkerObservation]:
        """Locate every detection (those that fail are left out)."""
        out = []
        for det in detections:
            obs = self.locate(det)
            if obs is not None:
                out.append(obs)
        return out
