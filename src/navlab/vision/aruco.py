"""ArUco tags in the overhead camera: detection, camera-frame pose and world-frame location.

:class:`TagDetector` finds the tags of one OpenCV dictionary with
``cv2.aruco.ArucoDetector`` (sub-pixel corner refinement by default), refits the four
sides of each tag's black square to the pixels around them (OpenCV's corners are up to
~1.7 px off on the 18-30 px tags of a 640×480 overhead camera; the fitted ones about
0.1 px), and, given a calibrated :class:`~navlab.vision.camera.CameraModel`, estimates
each tag's pose in the camera frame with ``cv2.solvePnP(..., SOLVEPNP_IPPE_SQUARE)`` on
the corners undistorted by :func:`~navlab.vision.camera.undistort_points` (only the
corners and the pixels around the tag are undistorted, never the image).
:func:`tag_pose_world` moves that pose into the world frame; :func:`locate_on_plane`
instead intersects the corners' rays with a known horizontal plane, which gives the
position of a tag lying flat to a millimetre or so whatever the noise on its apparent
size (see "What the camera really measures" in the design).

Frames
------
Camera frame: OpenCV's (x right, y down, z out of the lens). Tag frame: OpenCV's for
``SOLVEPNP_IPPE_SQUARE``, origin at the centre of the black square, x to the right and
y up in the printed tag, z out of its printed face; the corners, in OpenCV's detection
order, are top-left (−s/2, s/2, 0), top-right (s/2, s/2, 0), bottom-right
(s/2, −s/2, 0) and bottom-left (−s/2, −s/2, 0) for a tag of side s.

This is also the frame of the simulator's patches (``navlab.sim.scene``: texture
columns along the patch x axis, rows against its y axis, the print on the side of its
z axis), so a tag drawn with ``aruco_patch(..., world_R_patch=R)`` has
``world_R_tag == R``: no fixed rotation lies between them. A tag lying face up with
yaw ψ (``rotation_from_normal((0, 0, 1), yaw_rad=ψ)``) has ``yaw_rad == ψ``.

References
----------
.. [1] Garrido-Jurado, Muñoz-Salinas, Madrid-Cuevas, Marín-Jiménez, "Automatic
   generation and detection of highly reliable fiducial markers under occlusion",
   Pattern Recognition 47(6), 2014: the ArUco markers and detector.
.. [2] Collins, Bartoli, "Infinitesimal Plane-Based Pose Estimation", IJCV 109(3),
   2014: IPPE, the planar pose solver behind ``SOLVEPNP_IPPE_SQUARE``.
.. [3] OpenCV, ``objdetect`` ArUco module (``ArucoDetector``, ``DetectorParameters``)
   and ``calib3d`` (``solvePnP``); ``shared/reference/ecosystem.md`` §5.2–5.3.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import KW_ONLY, dataclass
from enum import Enum
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr

from navlab.vision.camera import CameraModel, distort_points, undistort_points
from navlab.vision.errors import VisionInputError
from navlab.vision.whycon import _as_gray

__all__ = [
    "ArucoConfig",
    "CornerRefinement",
    "TagDetector",
    "TagObservation",
    "TagPose",
    "locate_on_plane",
    "tag_pose_world",
]

FloatArray = NDArray[np.float64]

_EDGE_BAND_CELLS = 0.7  # half-width of the band of pixels fitted across each side, cells
_EDGE_MARGIN = 0.15  # fraction of each side left out at both ends (the corners)
_EDGE_MIN_SIGMA_PX = 0.4  # lower bound of the fitted blur: a sharp edge still spans a pixel
_EDGE_MIN_CONTRAST_DN = 10.0
_EDGE_ITERATIONS = 40
_EDGE_REPEAT_PX = 0.3  # a pass that moves a corner further is repeated from its result
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)

_DICTIONARIES = sorted(n.removeprefix("DICT_") for n in dir(cv2.aruco) if n.startswith("DICT_"))
_EXAMPLES = "'4X4_50', '5X5_100', '6X6_250', 'APRILTAG_36H11', 'ARUCO_ORIGINAL'"


class CornerRefinement(Enum):
    """How the detector refines the tag corners (OpenCV ``CORNER_REFINE_*``).

    Attributes
    ----------
    NONE
        The corners of the fitted polygon, to about a pixel.
    SUBPIX
        ``cv2.cornerSubPix`` on the grey image: a few hundredths to tenths of a pixel.
    CONTOUR
        Lines fitted to the contour's edges.
    APRILTAG
        AprilTag's quad fitting.
    """

    NONE = "none"
    SUBPIX = "subpix"
    CONTOUR = "contour"
    APRILTAG = "apriltag"

    @property
    def opencv(self) -> int:
        """The ``cv2.aruco.CORNER_REFINE_*`` constant."""
        return int(getattr(cv2.aruco, f"CORNER_REFINE_{self.name}"))


def _dictionary_constant(name: str) -> int:
    """The ``cv2.aruco.DICT_*`` constant of a dictionary name (without the prefix)."""
    value = getattr(cv2.aruco, f"DICT_{name}", None)
    if not isinstance(value, int):
        raise VisionInputError(f"unknown dictionary {name!r}")
    return value


@dataclass(frozen=True, slots=True)
class ArucoConfig:
    """Which tags to look for, how large they are printed, and how to refine their corners.

    Parameters
    ----------
    dictionary : str
        OpenCV predefined dictionary, named without the ``DICT_`` prefix, e.g.
        ``"4X4_50"``, ``"6X6_250"``, ``"APRILTAG_36H11"``. Case does not matter and a
        leading ``DICT_`` is accepted; the name is stored upper-case without it.
    tag_size_m : float
        Side of the tag's black square (outer edge of the black border), m (> 0).
    corner_refinement : CornerRefinement
        Corner refinement method (default ``SUBPIX``).
    refinement_window_px : int
        Half-size of the corner refinement window, px (1..50, default 5; OpenCV
        ``cornerRefinementWinSize``, further limited by OpenCV to 0.3 of a tag cell).
    refinement_iterations : int
        Maximum refinement iterations per corner (1..1000, default 30).
    refinement_accuracy_px : float
        Refinement stops once a step is smaller than this, px (> 0, default 0.01).
    min_perimeter_rate : float
        Smallest tag perimeter accepted, as a fraction of the image's larger side
        (0 < rate < 4, default 0.03: 19 px at 640×480, a tag of about 5 px).
    error_correction_rate : float
        Fraction of the dictionary's correctable bits that may be corrected, 0..1
        (default 0.6, OpenCV's).
    fit_edges : bool
        After OpenCV's refinement, refit each side of the black square to the pixels
        around it (default True; see :class:`TagDetector`). On 18-30 px tags this
        takes the corner error from about 1 px to about 0.1 px.

    Raises
    ------
    VisionInputError
        (a ``ValueError``) If a parameter is out of range; the message names it, and
        an unknown dictionary's message lists valid names.
    """

    dictionary: str = "4X4_50"
    tag_size_m: float = 0.15
    _: KW_ONLY
    corner_refinement: CornerRefinement = CornerRefinement.SUBPIX
    refinement_window_px: int = 5
    refinement_iterations: int = 30
    refinement_accuracy_px: float = 0.01
    min_perimeter_rate: float = 0.03
    error_correction_rate: float = 0.6
    fit_edges: bool = True

    def __post_init__(self) -> None:
        raw = self.dictionary
        name = raw.upper().removeprefix("DICT_") if isinstance(raw, str) else ""
        if name not in _DICTIONARIES:
            close = difflib.get_close_matches(name, _DICTIONARIES, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise VisionInputError(
                f"dictionary must be an OpenCV ArUco dictionary such as {_EXAMPLES}, "
                f"got {raw!r}{hint}"
            )
        object.__setattr__(self, "dictionary", name)
        for field, lo, hi in (
            ("tag_size_m", 0.0, math.inf),
            ("refinement_accuracy_px", 0.0, math.inf),
            ("min_perimeter_rate", 0.0, 4.0),
        ):
            value = float(getattr(self, field))
            if not (math.isfinite(value) and lo < value < hi):
                raise VisionInputError(f"{field} must be finite and > {lo:g}, got {value}")
            object.__setattr__(self, field, value)
        rate = float(self.error_correction_rate)
        if not 0.0 <= rate <= 1.0:
            raise VisionInputError(f"error_correction_rate must be in [0, 1], got {rate}")
        object.__setattr__(self, "error_correction_rate", rate)
        object.__setattr__(self, "fit_edges", bool(self.fit_edges))
        for field, top in (("refinement_window_px", 50), ("refinement_iterations", 1000)):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= top:
                raise VisionInputError(f"{field} must be an integer in 1..{top}, got {value!r}")
        if not isinstance(self.corner_refinement, CornerRefinement):
            raise VisionInputError(
                f"corner_refinement must be a CornerRefinement, got {self.corner_refinement!r}"
            )

    def detector_parameters(self) -> Any:
        """These settings as ``cv2.aruco.DetectorParameters`` (OpenCV's defaults otherwise)."""
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = self.corner_refinement.opencv
        params.cornerRefinementWinSize = self.refinement_window_px
        params.cornerRefinementMaxIterations = self.refinement_iterations
        params.cornerRefinementMinAccuracy = self.refinement_accuracy_px
        params.minMarkerPerimeterRate = self.min_perimeter_rate
        params.errorCorrectionRate = self.error_correction_rate
        return params


def _rounded(values: FloatArray | None, digits: int) -> Any:
    return None if values is None else np.round(values, digits).tolist()


@dataclass(frozen=True, slots=True, eq=False)
class TagObservation:
    """One tag seen in one frame.

    Attributes
    ----------
    id : int
        Index of the tag in its dictionary.
    corners_px : ndarray of shape (4, 2)
        The black square's corners (u, v) in the image as detected (distorted pixels),
        px, in OpenCV's order: top-left, top-right, bottom-right, bottom-left of the
        printed tag (clockwise in the image of a tag seen from its printed side).
    position_m : ndarray of shape (3,) or None
        Centre of the tag in the camera frame (x right, y down, z forward), m; None
        without a camera model or when the pose fit fails. Its direction (the bearing)
        is precise; its range, from the tag's apparent size, much less so.
    rotation : ndarray of shape (3, 3) or None
        ``camera_R_tag``: columns are the tag's x, y, z axes in the camera frame (tag
        frame as in the module notes); None when ``position_m`` is.
    """

    id: int
    corners_px: FloatArray
    position_m: FloatArray | None
    rotation: FloatArray | None

    def to_json(self) -> dict[str, Any]:
        """``{"id", "corners_px" (4×2 list), "position_m" (3 or null), "rotation" (3×3 or null)}``.

        Pixels are rounded to 1e-4 px, metres and the rotation to 1e-6.
        """
        return {
            "id": int(self.id),
            "corners_px": _rounded(self.corners_px, 4),
            "position_m": _rounded(self.position_m, 6),
            "rotation": _rounded(self.rotation, 6),
        }


class TagDetector:
    """Finds the ArUco tags of one dictionary in frames and, with a camera model, their poses.

    Per frame: ``cv2.aruco.ArucoDetector.detectMarkers`` with the config's
    :meth:`~ArucoConfig.detector_parameters`; then, with ``fit_edges``, each side of a
    tag's black square is refitted as a straight step edge blurred by a Gaussian,
    ``dark + (light − dark)·Φ(d/σ)`` for a pixel at signed distance d from the side,
    to the pixels within 0.7 cell of it (away from the corners), by Levenberg–Marquardt
    over the side's offset and angle, σ and both grey levels, in undistorted pixel
    coordinates when a camera model is given (so the sides are straight); the corners
    are the intersections of adjacent sides, distorted back to image pixels, and
    OpenCV's are kept when a fit fails or would move a corner by more than one cell.
    The pose is IPPE (``SOLVEPNP_IPPE_SQUARE``) on the undistorted corners; the better
    of its two solutions is returned. Its range comes from the tag's apparent size and
    is far less precise than its bearing.

    Parameters
    ----------
    config : ArucoConfig
        Dictionary, tag size and detector settings.
    camera : CameraModel, optional
        Calibrated camera (intrinsics and distortion; its pose is not used here). Without
        it the observations carry no pose.

    Raises
    ------
    VisionInputError
        If ``config`` or ``camera`` is of the wrong type.
    """

    def __init__(self, config: ArucoConfig, camera: CameraModel | None = None) -> None:
        if not isinstance(config, ArucoConfig):
            raise VisionInputError(f"config must be an ArucoConfig, got {type(config).__name__}")
        if camera is not None and not isinstance(camera, CameraModel):
            raise VisionInputError(f"camera must be a CameraModel, got {type(camera).__name__}")
        self.config = config
        self.camera = camera
        dictionary = cv2.aruco.getPredefinedDictionary(_dictionary_constant(config.dictionary))
        params = config.detector_parameters()
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)
        self._cells = int(dictionary.markerSize) + 2 * int(params.markerBorderBits)
        h = 0.5 * config.tag_size_m
        self._object_points = np.array(
            [[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]], dtype=np.float64
        )

    def detect(self, image: NDArray[np.uint8]) -> tuple[TagObservation, ...]:
        """The tags in one frame.

        Parameters
        ----------
        image : ndarray of shape (H, W) or (H, W, 3), uint8
            Grey or BGR frame (BGRA is accepted too). With a camera model, (W, H) must
            be the camera's image size.

        Returns
        -------
        tuple of TagObservation
            Sorted by id (then by the top-left corner, row first, for repeated ids);
            empty if there is none (or the image has no pixels).

        Raises
        ------
        VisionInputError
            If ``image`` is not a uint8 array of those shapes, or its size is not the
            camera's.
        """
        gray = _as_gray(image)
        cam = self.camera
        if cam is not None and gray.size and gray.shape != (cam.height, cam.width):
            raise VisionInputError(
                f"image is {gray.shape[1]}x{gray.shape[0]}, "
                f"but the camera is calibrated for {cam.width}x{cam.height}"
            )
        if gray.shape[0] < 2 or gray.shape[1] < 2:
            return ()
        corners, ids, _ = self._detector.detectMarkers(gray)
        # OpenCV 4 gives ids of shape (N, 1) or None, OpenCV 5 (N,) or an empty array.
        id_list = [] if ids is None else [int(i) for i in np.asarray(ids).reshape(-1)]
        quads = [np.asarray(c, dtype=np.float64).reshape(4, 2) for c in corners]
        if self.config.fit_edges:
            quads = [_fit_edges(gray, q, self._cells, cam) for q in quads]
        found = []
        for tag_id, quad in sorted(
            zip(id_list, quads, strict=True), key=lambda t: (t[0], t[1][0, 1], t[1][0, 0])
        ):
            position, rotation = self._pose(quad) if cam is not None else (None, None)
            found.append(TagObservation(tag_id, quad, position, rotation))
        return tuple(found)

    def _pose(self, corners_px: FloatArray) -> tuple[FloatArray | None, FloatArray | None]:
        """IPPE pose of one tag from its distorted corners, or (None, None) if it fails."""
        cam = self.camera
        assert cam is not None
        xy = undistort_points(cam, corners_px)
        ideal_px = np.column_stack((cam.fx * xy[:, 0] + cam.cx, cam.fy * xy[:, 1] + cam.cy))
        try:
            ok, rvec, tvec = cv2.solvePnP(
                self._object_points,
                ideal_px,
                cam.camera_matrix,
                None,
                flags=cv2.SOLVEPNP_IPPE_SQUARE,
            )
        except cv2.error:
            return None, None
        position = np.asarray(tvec, dtype=np.float64).reshape(3)
        rotation = np.asarray(cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))[0])
        if not ok or not (np.all(np.isfinite(position)) and position[2] > 0.0):
            return None, None
        return position, rotation.astype(np.float64)


def _fit_steps(
    o: FloatArray, s: FloatArray, values: FloatArray, sizes: list[int]
) -> FloatArray | None:
    """Fit a blurred straight step edge to the pixels of each side; (n, 2) ``(slope, offset)``.

    The model of a side is ``dark + (light − dark)·Φ((o − offset − slope·s)/σ)``, with
    ``o`` the pixel centre's coordinate across the side (outwards) and ``s`` along it,
    px, and Φ the normal CDF. The pixels of the sides follow each other in ``o``, ``s``
    and ``values``, ``sizes[k]`` of side k. All sides are fitted at once by
    Levenberg–Marquardt with the analytic Jacobian over (slope, offset, σ, dark,
    light), each with its own damping. None if a side has no contrast or the normal
    equations are singular.
    """
    n = len(sizes)
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.intp)
    side = np.repeat(np.arange(n), sizes)
    x = np.empty((n, 5))
    inside = o < 0.0
    count_in = np.add.reduceat(inside.astype(np.float64), starts)
    count_out = np.asarray(sizes, dtype=np.float64) - count_in
    if np.any(count_in < 2) or np.any(count_out < 2):
        return None
    x[:, 0] = x[:, 1] = 0.0
    x[:, 2] = 0.8
    x[:, 3] = np.add.reduceat(np.where(inside, values, 0.0), starts) / count_in
    x[:, 4] = np.add.reduceat(np.where(inside, 0.0, values), starts) / count_out
    if not np.all(x[:, 4] - x[:, 3] > _EDGE_MIN_CONTRAST_DN):
        return None

    def residuals(p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        q = p[side]
        z = (o - q[:, 1] - q[:, 0] * s) / q[:, 2]
        f = ndtr(z)
        r = q[:, 3] + (q[:, 4] - q[:, 3]) * f - values
        return z, f, r, np.add.reduceat(r * r, starts)

    z, f, r, cost = residuals(x)
    damping = np.full(n, 1e-3)
    diagonal = np.arange(5)
    for _ in range(_EDGE_ITERATIONS):
        q = x[side]
        c = (q[:, 4] - q[:, 3]) * np.exp(-0.5 * z * z) * _INV_SQRT_2PI / q[:, 2]
        jac = np.column_stack((-c * s, -c, -c * z, 1.0 - f, f))
        normal = np.add.reduceat(jac[:, :, None] * jac[:, None, :], starts, axis=0)
        grad = np.add.reduceat(jac * r[:, None], starts, axis=0)
        normal[:, diagonal, diagonal] *= 1.0 + damping[:, None]
        normal[:, diagonal, diagonal] += 1e-9
        try:
            step = np.linalg.solve(normal, -grad[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            return None
        trial = x + step
        trial[:, 2] = np.clip(trial[:, 2], _EDGE_MIN_SIGMA_PX, 5.0)
        zt, ft, rt, trial_cost = residuals(trial)
        better = trial_cost < cost
        pixels = better[side]
        x = np.where(better[:, None], trial, x)
        z, f, r = np.where(pixels, zt, z), np.where(pixels, ft, f), np.where(pixels, rt, r)
        cost = np.where(better, trial_cost, cost)
        damping = np.where(better, np.maximum(damping / 10.0, 1e-7), damping * 10.0)
        # converged: the line moved by less than 1e-4 px, or no step lowers the cost
        if np.all((np.max(np.abs(step[:, :2]), axis=1) < 1e-4) | (damping > 1e6)):
            break
    return x[:, :2]


def _fit_edges(
    gray: NDArray[np.uint8], corners_px: FloatArray, cells: int, camera: CameraModel | None
) -> FloatArray:
    """Refit the four sides of a detected tag and intersect them; the new (4, 2) corners, px.

    Each side is fitted as a blurred step (:func:`_fit_steps`) to the pixels within
    ``_EDGE_BAND_CELLS`` cells of it, away from the corners, in ideal (undistorted)
    pixel coordinates when a camera model is given, so the sides are straight lines.
    A second pass starts from the first's corners when they moved by more than
    ``_EDGE_REPEAT_PX``. OpenCV's corners are returned unchanged if a side cannot be
    fitted or a corner would move by more than one cell (at least 2 px).
    """
    if camera is None:

        def ideal(p: FloatArray) -> FloatArray:
            return p

        def real(p: FloatArray) -> FloatArray:
            return p
    else:
        focal = np.array([camera.fx, camera.fy])
        centre_px = np.array([camera.cx, camera.cy])

        def ideal(p: FloatArray) -> FloatArray:
            out: FloatArray = undistort_points(camera, p) * focal + centre_px
            return out

        def real(p: FloatArray) -> FloatArray:
            return distort_points(camera, (p - centre_px) / focal)

    height, width = gray.shape
    lo = np.maximum(np.floor(corners_px.min(axis=0)).astype(int) - 4, 0)
    hi = np.minimum(np.ceil(corners_px.max(axis=0)).astype(int) + 4, (width - 1, height - 1))
    uu, vv = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
    values = gray[vv.ravel(), uu.ravel()].astype(np.float64)
    work = ideal(np.column_stack((uu.ravel(), vv.ravel())).astype(np.float64))
    start = ideal(corners_px)
    quad = start
    for _ in range(2):
        fitted = _fit_sides(quad, work, values, cells)
        if fitted is None:
            return corners_px
        moved = float(np.max(np.hypot(*(fitted - quad).T)))
        quad = fitted
        if moved < _EDGE_REPEAT_PX:
            break
    cell_px = float(np.mean(np.hypot(*(start - np.roll(start, 1, axis=0)).T))) / cells
    if float(np.max(np.hypot(*(quad - start).T))) > max(2.0, cell_px):
        return corners_px
    return real(quad)


def _fit_sides(
    quad: FloatArray, work: FloatArray, values: FloatArray, cells: int
) -> FloatArray | None:
    """One pass of :func:`_fit_edges` in working coordinates: corners (4, 2), or None."""
    middle = quad.mean(axis=0)
    frames, os, ss, vs = [], [], [], []
    for k in range(4):
        a, b = quad[k], quad[(k + 1) % 4]
        length = float(np.hypot(*(b - a)))
        along = (b - a) / length
        out = np.array([along[1], -along[0]])
        mid = 0.5 * (a + b)
        if out @ (mid - middle) < 0.0:
            out = -out
        across = 0.5 * float(np.hypot(*(a - quad[k - 1])) + np.hypot(*(quad[(k + 2) % 4] - b)))
        s, o = (work - mid) @ along, (work - mid) @ out
        band = (np.abs(s) < (0.5 - _EDGE_MARGIN) * length) & (
            np.abs(o) < _EDGE_BAND_CELLS * across / cells
        )
        if np.count_nonzero(band) < 8:
            return None
        frames.append((mid, along, out))
        os.append(o[band])
        ss.append(s[band])
        vs.append(values[band])
    fit = _fit_steps(
        np.concatenate(os), np.concatenate(ss), np.concatenate(vs), [len(v) for v in vs]
    )
    if fit is None:
        return None
    lines = []
    for (mid, along, out), (slope, offset) in zip(frames, fit, strict=True):
        p = mid + offset * out
        d = along + slope * out
        lines.append((d[1], -d[0], d[0] * p[1] - d[1] * p[0]))  # the line through p along d
    h = np.array(lines)
    points = np.cross(np.roll(h, 1, axis=0), h)  # corner k: sides k − 1 and k
    with np.errstate(divide="ignore", invalid="ignore"):
        corners = points[:, :2] / points[:, 2:]
    return corners if np.all(np.isfinite(corners)) else None


@dataclass(frozen=True, slots=True, eq=False)
class TagPose:
    """A tag located in the world frame (right-handed, z up).

    Attributes
    ----------
    id : int
        Index of the tag in its dictionary.
    position_m : ndarray of shape (3,)
        Centre of the tag's black square, world frame, m.
    world_R_tag : ndarray of shape (3, 3)
        Columns are the tag's x (right in the print), y (up in the print) and z (out of
        the printed face) axes in the world frame.
    yaw_rad : float
        Angle of the tag's x axis in the world xy plane, from world +x towards +y,
        rad, in [−π, π].
    """

    id: int
    position_m: FloatArray
    world_R_tag: FloatArray
    yaw_rad: float


def _yaw(x_axis: FloatArray) -> float:
    return math.atan2(float(x_axis[1]), float(x_axis[0]))


def tag_pose_world(camera: CameraModel, obs: TagObservation) -> TagPose:
    """A tag's camera-frame pose (from :class:`TagDetector`) moved into the world frame.

    Parameters
    ----------
    camera : CameraModel
        The camera that saw the tag; its ``world_T_camera`` is applied.
    obs : TagObservation
        An observation with a pose (``position_m`` of shape (3,), ``rotation`` of
        shape (3, 3)).

    Returns
    -------
    TagPose
        ``world_R_tag = world_R_camera @ camera_R_tag``, the centre through
        ``world_T_camera`` (m), and the yaw of the tag's x axis.

    Raises
    ------
    VisionInputError
        If the observation has no pose (detected without a camera model).
    """
    if obs.position_m is None or obs.rotation is None:
        raise VisionInputError(f"tag {obs.id} has no pose: detect it with a camera model")
    t = camera.world_T_camera
    world_R_tag = t[:3, :3] @ obs.rotation
    position = t[:3, :3] @ obs.position_m + t[:3, 3]
    return TagPose(obs.id, position, world_R_tag, _yaw(world_R_tag[:, 0]))


def _projective_centre(xy: FloatArray) -> FloatArray:
    """Intersection of the diagonals 0–2 and 1–3 of a quadrilateral, shape (2,)."""
    h = np.column_stack((xy, np.ones(4)))
    centre = np.cross(np.cross(h[0], h[2]), np.cross(h[1], h[3]))
    if abs(centre[2]) < 1e-15:
        raise VisionInputError("the tag's corners are degenerate (parallel diagonals)")
    return np.asarray(centre[:2] / centre[2], dtype=np.float64)


def locate_on_plane(camera: CameraModel, obs: TagObservation, height_m: float) -> TagPose:
    """Locate a tag lying flat, face up, on the horizontal plane z = ``height_m``.

    The corners are undistorted; the rays of the four corners and of the projective
    centre (where the diagonals of the undistorted corners cross, the exact image of
    the square's centre under perspective) are intersected with the plane. The
    position is the centre's intersection, so it does not depend on the tag's size;
    the yaw averages the two x-direction edges (top-left → top-right, bottom-left →
    bottom-right) and the two y-direction edges (bottom → top) turned by −90°.

    Parameters
    ----------
    camera : CameraModel
        The camera, with its pose ``world_T_camera`` (world z up).
    obs : TagObservation
        A detection; only ``corners_px`` of shape (4, 2) is used (no pose needed).
    height_m : float
        Height of the tag's plane in the world frame, m.

    Returns
    -------
    TagPose
        Position (m) on the plane, ``world_R_tag`` the yaw about world z (the tag's z
        axis is world +z), and ``yaw_rad`` in [−π, π].

    Raises
    ------
    VisionInputError
        (a ``ValueError``) If a ray does not hit the plane in front of the camera, or
        ``height_m`` is not finite.
    """
    if not math.isfinite(height_m):
        raise VisionInputError(f"height_m must be finite, got {height_m}")
    xy = undistort_points(camera, obs.corners_px)
    xy = np.vstack((xy, _projective_centre(xy)))
    t = camera.world_T_camera
    rays = np.column_stack((xy, np.ones(5))) @ t[:3, :3].T
    origin = t[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = (float(height_m) - origin[2]) / rays[:, 2]
    if not np.all(np.isfinite(scale) & (scale > 0.0)):
        raise VisionInputError(
            f"tag {obs.id}: a ray of its corners does not hit the plane z = {height_m:g} m "
            "in front of the camera"
        )
    points = origin + scale[:, None] * rays
    c = points[:, :2]
    x_dir = (c[1] - c[0]) + (c[2] - c[3])
    y_dir = (c[0] - c[3]) + (c[1] - c[2])
    x_dir = x_dir + np.array([y_dir[1], -y_dir[0]])
    yaw = _yaw(x_dir)
    cos, sin = math.cos(yaw), math.sin(yaw)
    world_R_tag = np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])
    return TagPose(obs.id, points[4].copy(), world_R_tag, yaw)
