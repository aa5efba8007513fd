"""Vision: WhyCon/WhyCode detection, camera models, circle pose, calibration, frame sources.

Layers: :mod:`~navlab.vision.camera` (intrinsics, distortion, projection),
:mod:`~navlab.vision.whycon` (the detector) and :mod:`~navlab.vision.whycode`
(identities), :mod:`~navlab.vision.geometry` (conic → circle pose),
:mod:`~navlab.vision.localize` (detections → 3D), :mod:`~navlab.vision.calibration`
(ROS camera_info, intrinsics, extrinsics, z correction), :mod:`~navlab.vision.sources`
(cameras, videos, images), :mod:`~navlab.vision.aruco` (ArUco tags: detection, pose,
location on a plane) and :mod:`~navlab.vision.printing` (markers to print).
"""

from navlab.vision.aruco import (
    ArucoConfig,
    CornerRefinement,
    TagDetector,
    TagObservation,
    TagPose,
    locate_on_plane,
    tag_pose_world,
)
from navlab.vision.calibration import (
    BoardKind,
    BoardSpec,
    IntrinsicsResult,
    RigidFit,
    ZCorrection,
    calibrate_intrinsics,
    fit_rigid,
    read_camera_info,
    write_camera_info,
)
from navlab.vision.camera import (
    DEFAULT_HFOV_RAD,
    CameraModel,
    DistortionModel,
    default_coefficients,
    distort_points,
    pixel_rays,
    project_points,
    undistort_points,
    valid_radius,
)
from navlab.vision.errors import VisionError, VisionInputError
from navlab.vision.geometry import (
    CirclePose,
    circle_poses_from_conic,
    conic_from_ellipse,
    ellipse_points,
    fit_conic,
)
from navlab.vision.localize import MarkerLocalizer, MarkerObservation, whycon_units
from navlab.vision.printing import save_marker
from navlab.vision.sources import (
    CameraSource,
    Frame,
    FrameSource,
    ImageFilesSource,
    VideoFileSource,
    open_source,
)
from navlab.vision.whycode import (
    WHYCODE_AREA_RATIO,
    WHYCODE_RATIO,
    NecklaceCode,
    decode_identities,
    necklace_code,
    whycode_texture,
)
from navlab.vision.whycon import (
    MarkerDetection,
    WhyconConfig,
    WhyconDetector,
    detect_markers,
)

__all__ = [
    "DEFAULT_HFOV_RAD",
    "WHYCODE_AREA_RATIO",
    "WHYCODE_RATIO",
    "ArucoConfig",
    "BoardKind",
    "BoardSpec",
    "CameraModel",
    "CameraSource",
    "CirclePose",
    "CornerRefinement",
    "DistortionModel",
    "Frame",
    "FrameSource",
    "ImageFilesSource",
    "IntrinsicsResult",
    "MarkerDetection",
    "MarkerLocalizer",
    "MarkerObservation",
    "NecklaceCode",
    "RigidFit",
    "TagDetector",
    "TagObservation",
    "TagPose",
    "VideoFileSource",
    "VisionError",
    "VisionInputError",
    "WhyconConfig",
    "WhyconDetector",
    "ZCorrection",
    "calibrate_intrinsics",
    "circle_poses_from_conic",
    "conic_from_ellipse",
    "decode_identities",
    "default_coefficients",
    "detect_markers",
    "distort_points",
    "ellipse_points",
    "fit_conic",
    "fit_rigid",
    "locate_on_plane",
    "necklace_code",
    "open_source",
    "pixel_rays",
    "project_points",
    "read_camera_info",
    "save_marker",
    "tag_pose_world",
    "undistort_points",
    "valid_radius",
    "whycode_texture",
    "whycon_units",
    "write_camera_info",
]
