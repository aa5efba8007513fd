"""What the virtual camera sees: WhyCon disc markers, textured patches, hoops and the floor.

Every object is a frozen value in the world frame (m, z up, floor at z = 0). Arrays
are stored as read-only float64 copies; the values compare and hash by identity
(``eq=False``) because ndarray equality is element-wise.

A planar object's rotation ``world_R_*`` has the object's in-plane axes as its first
two columns and its normal, the side that carries the print, as the third. A level
marker (identity rotation) faces up, toward an overhead camera. A texture is laid
out like an image seen from that side: its columns run along the object's x axis
and its rows against the y axis, so an overhead camera with image x along world +x
sees it upright and unmirrored.

References
----------
.. [1] Krajník et al., "A practical multirobot localization system", J. Intell.
   Robot. Syst. 2014: the WhyCon pattern, a black ring with a white centre of
   diameter ratio 50/122 on white paper (``shared/reference/whycon.md`` §2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import cast

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.vision.whycode import PRINT_MARGIN_M

__all__ = [
    "WHYCON_RATIO",
    "DiscMarker",
    "FloorParams",
    "Hoop",
    "MarkerKind",
    "Scene",
    "TextureFilter",
    "TexturedPatch",
    "aruco_patch",
    "rotation_from_normal",
]

FloatArray = NDArray[np.float64]

WHYCON_RATIO = 50.0 / 122.0
"""Inner/outer diameter ratio of the WhyCon pattern (50 mm / 122 mm)."""

_ROT_TOL = 1e-6


def _vector(value: ArrayLike, name: str, size: int = 3) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _rotation(value: ArrayLike, name: str) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if not np.allclose(arr.T @ arr, np.eye(3), atol=_ROT_TOL, rtol=0.0):
        raise ValueError(f"{name} is not orthonormal")
    if np.linalg.det(arr) < 0.0:
        raise ValueError(f"{name} is a reflection (det < 0)")
    arr.setflags(write=False)
    return arr


def _positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    v = float(value)
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value}")
    return v


def _albedo(value: float, name: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise ValueError(f"{name} must be in [0, 1], got {value}")
    return v


def _eye() -> FloatArray:
    return np.eye(3)


def _zeros3() -> FloatArray:
    return np.zeros(3)


def rotation_from_normal(normal: ArrayLike, *, yaw_rad: float = 0.0) -> FloatArray:
    """A rotation whose z axis is ``normal``, turned by ``yaw_rad`` about it.

    Parameters
    ----------
    normal : array-like of shape (3,)
        Desired normal (z axis) in the world frame; need not be unit length.
    yaw_rad : float
        Rotation about the normal, rad, counter-clockwise seen from the side the
        normal points to. With yaw 0 the x axis is the world x axis projected onto the
        plane (world y if the normal is along world x).

    Returns
    -------
    ndarray of shape (3, 3)
        ``world_R_object`` with columns (x, y, normal).

    Raises
    ------
    ValueError
        If ``normal`` is zero or not finite.
    """
    n = np.array(normal, dtype=np.float64).reshape(-1)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
        raise ValueError(f"normal must be a finite non-zero 3-vector, got {np.asarray(normal)}")
    n = n / np.linalg.norm(n)
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - n * float(ref @ n)
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    x, y = c * x + s * y, -s * x + c * y
    return np.stack((x, y, n), axis=1)


class MarkerKind(Enum):
    """What a disc marker is mounted on."""

    DRONE = "drone"
    ROBOT = "robot"
    REFERENCE = "reference"


class TextureFilter(Enum):
    """How a textured patch samples its texture (each ray sample, before supersampling)."""

    NEAREST = "nearest"
    BILINEAR = "bilinear"


@dataclass(frozen=True, slots=True, eq=False)
class DiscMarker:
    """A WhyCon marker: black ring with a white centre, printed on a white paper square.

    Parameters
    ----------
    id : int
        Identifier reported back in the render truth.
    position_m : array-like of shape (3,)
        Centre of the pattern in the world frame, m (mid-exposure position).
    world_R_marker : array-like of shape (3, 3)
        Orientation; the third column is the marker normal (identity: level, facing up).
    outer_m : float
        Outer diameter of the black ring, m (default 0.055).
    inner_m : float
        Diameter of the white centre disc, m (default 0.055 × 50/122 ≈ 0.0225); 0 for
        a plain black disc.
    velocity_m_s : array-like of shape (3,)
        World-frame velocity, m/s, for motion blur over the exposure.
    kind : MarkerKind
        Drone, ground robot or floor reference.
    paper_scale : float or None
        Side of the white paper square over ``outer_m``; None (the default): the paper
        ``navlab markers make`` prints, a margin of
        :data:`~navlab.vision.whycode.PRINT_MARGIN_M` around the ring (1.55 for a
        55 mm marker, 1.25 for a 122 mm one).
    ink_albedo, paper_albedo : float
        Reflectance of the print and of the paper, 0..1 (0.05 and 0.85).

    Raises
    ------
    ValueError
        If a parameter is out of range (named in the message).
    """

    id: int
    position_m: FloatArray
    world_R_marker: FloatArray = field(default_factory=_eye)
    outer_m: float = 0.055
    inner_m: float = 0.055 * WHYCON_RATIO
    velocity_m_s: FloatArray = field(default_factory=_zeros3)
    kind: MarkerKind = MarkerKind.DRONE
    paper_scale: float | None = None
    ink_albedo: float = 0.05
    paper_albedo: float = 0.85

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", int(self.id))
        object.__setattr__(self, "position_m", _vector(self.position_m, "position_m"))
        object.__setattr__(self, "world_R_marker", _rotation(self.world_R_marker, "world_R_marker"))
        object.__setattr__(self, "velocity_m_s", _vector(self.velocity_m_s, "velocity_m_s"))
        outer = _positive(self.outer_m, "outer_m")
        inner = _positive(self.inner_m, "inner_m", allow_zero=True)
        if inner >= outer:
            raise ValueError(f"inner_m ({inner}) must be smaller than outer_m ({outer})")
        object.__setattr__(self, "outer_m", outer)
        object.__setattr__(self, "inner_m", inner)
        printed = 1.0 + 2.0 * PRINT_MARGIN_M / outer
        scale = _positive(printed if self.paper_scale is None else self.paper_scale, "paper_scale")
        if scale < 1.0:
            raise ValueError(f"paper_scale must be >= 1 (paper around the ring), got {scale}")
        object.__setattr__(self, "paper_scale", scale)
        object.__setattr__(self, "ink_albedo", _albedo(self.ink_albedo, "ink_albedo"))
        object.__setattr__(self, "paper_albedo", _albedo(self.paper_albedo, "paper_albedo"))
        if not isinstance(self.kind, MarkerKind):
            raise ValueError(f"kind must be a MarkerKind, got {self.kind!r}")

    @property
    def paper_half_m(self) -> float:
        """Half the side of the white paper square, m (``paper_scale`` × ``outer_m`` / 2)."""
        scale = cast("float", self.paper_scale)  # never None after __post_init__
        return 0.5 * scale * self.outer_m


@dataclass(frozen=True, slots=True, eq=False)
class TexturedPatch:
    """A flat rectangle with a grayscale texture (ArUco tag, robot deck, floor sign).

    Parameters
    ----------
    texture : array-like of shape (th, tw), uint8
        The print, 0 = ``black_albedo`` … 255 = ``white_albedo``; rows run against
        the patch y axis, columns along its x axis (see the module notes).
    centre_m : array-like of shape (3,)
        Centre of the rectangle in the world frame, m.
    size_m : tuple of float
        (width along the patch x axis, height along its y axis), m.
    world_R_patch : array-like of shape (3, 3)
        Orientation; third column = normal of the printed side (identity: faces up).
    velocity_m_s : array-like of shape (3,)
        World-frame velocity, m/s, for motion blur (a moving robot deck).
    texture_filter : TextureFilter
        ``NEAREST`` keeps binary tags crisp; ``BILINEAR`` suits photographs.
    black_albedo, white_albedo : float
        Reflectance of texture values 0 and 255, 0..1 (0.05, 0.85).
    name : str
        Free label.

    Raises
    ------
    ValueError
        If a parameter is out of range (named in the message).
    """

    texture: NDArray[np.uint8]
    centre_m: FloatArray
    size_m: tuple[float, float]
    world_R_patch: FloatArray = field(default_factory=_eye)
    velocity_m_s: FloatArray = field(default_factory=_zeros3)
    texture_filter: TextureFilter = TextureFilter.BILINEAR
    black_albedo: float = 0.05
    white_albedo: float = 0.85
    name: str = ""

    def __post_init__(self) -> None:
        tex = np.asarray(self.texture)
        if tex.ndim != 2 or tex.dtype != np.uint8 or tex.shape[0] < 1 or tex.shape[1] < 1:
            raise ValueError(
                f"texture must be a non-empty 2-D uint8 array, got {tex.dtype} {tex.shape}"
            )
        tex = np.ascontiguousarray(tex).copy()
        tex.setflags(write=False)
        object.__setattr__(self, "texture", tex)
        object.__setattr__(self, "centre_m", _vector(self.centre_m, "centre_m"))
        if len(self.size_m) != 2:
            raise ValueError(f"size_m must be (width, height) in m, got {self.size_m}")
        size = (_positive(self.size_m[0], "size_m[0]"), _positive(self.size_m[1], "size_m[1]"))
        object.__setattr__(self, "size_m", size)
        object.__setattr__(self, "world_R_patch", _rotation(self.world_R_patch, "world_R_patch"))
        object.__setattr__(self, "velocity_m_s", _vector(self.velocity_m_s, "velocity_m_s"))
        if not isinstance(self.texture_filter, TextureFilter):
            raise ValueError(f"texture_filter must be a TextureFilter, got {self.texture_filter!r}")
        object.__setattr__(self, "black_albedo", _albedo(self.black_albedo, "black_albedo"))
        object.__setattr__(self, "white_albedo", _albedo(self.white_albedo, "white_albedo"))


@dataclass(frozen=True, slots=True, eq=False)
class Hoop:
    """A hoop to fly through: a dark torus (ring of round tube) in 3-D.

    Parameters
    ----------
    centre_m : array-like of shape (3,)
        Centre of the opening in the world frame, m.
    world_R_hoop : array-like of shape (3, 3)
        Orientation; third column = axis of the opening (the flight direction), e.g.
        ``rotation_from_normal((1, 0, 0))`` for a vertical hoop crossed along x.
    inner_radius_m : float
        Radius of the free opening, m.
    tube_m : float
        Thickness of the frame (tube diameter), m.
    albedo : float
        Reflectance of the frame, 0..1 (0.08, dark).
    id : int
        Identifier.

    Raises
    ------
    ValueError
        If a parameter is out of range (named in the message).
    """

    centre_m: FloatArray
    world_R_hoop: FloatArray = field(default_factory=_eye)
    inner_radius_m: float = 0.3
    tube_m: float = 0.02
    albedo: float = 0.08
    id: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_m", _vector(self.centre_m, "centre_m"))
        object.__setattr__(self, "world_R_hoop", _rotation(self.world_R_hoop, "world_R_hoop"))
        object.__setattr__(self, "inner_radius_m", _positive(self.inner_radius_m, "inner_radius_m"))
        object.__setattr__(self, "tube_m", _positive(self.tube_m, "tube_m"))
        object.__setattr__(self, "albedo", _albedo(self.albedo, "albedo"))
        object.__setattr__(self, "id", int(self.id))


@dataclass(frozen=True, slots=True)
class FloorParams:
    """Procedural floor at z = 0: tiles with grout lines and a mottled surface.

    Parameters
    ----------
    seed : int
        Seed of the surface pattern (world-anchored, so every camera sees the same floor).
    albedo : float
        Mean reflectance of the floor, 0..1 (0.45, grey foam mats / concrete).
    contrast : float
        Peak deviation of the mottling from ``albedo`` (0.12).
    feature_m : float
        Size of the coarsest mottling blobs, m (0.25; finer octaves at /3 and /9).
    tile_m : float
        Tile pitch, m (0.5; 0 for no tiles).
    grout_m : float
        Width of the grout lines between tiles, m (0.005).
    grout_albedo : float
        Reflectance of the grout (0.3).
    wall_albedo : float
        Reflectance seen by rays that miss the floor (0.35).
    """

    seed: int = 0
    albedo: float = 0.45
    contrast: float = 0.12
    feature_m: float = 0.25
    tile_m: float = 0.5
    grout_m: float = 0.005
    grout_albedo: float = 0.3
    wall_albedo: float = 0.35

    def __post_init__(self) -> None:
        object.__setattr__(self, "seed", int(self.seed))
        for name in ("albedo", "grout_albedo", "wall_albedo"):
            object.__setattr__(self, name, _albedo(getattr(self, name), name))
        for name in ("contrast", "tile_m", "grout_m"):
            object.__setattr__(self, name, _positive(getattr(self, name), name, allow_zero=True))
        object.__setattr__(self, "feature_m", _positive(self.feature_m, "feature_m"))
        if self.albedo - self.contrast < 0.0 or self.albedo + self.contrast > 1.0:
            raise ValueError(
                f"albedo ± contrast must stay in [0, 1], got {self.albedo} ± {self.contrast}"
            )


@dataclass(frozen=True, slots=True)
class Scene:
    """Everything one frame shows, shared by every camera's renderer.

    Parameters
    ----------
    markers : tuple of DiscMarker
        WhyCon markers (drones, ground robot, references).
    patches : tuple of TexturedPatch
        Textured rectangles (ArUco tags, robot deck).
    hoops : tuple of Hoop
        Hoops.
    floor : FloorParams
        The floor pattern.
    """

    markers: tuple[DiscMarker, ...] = ()
    patches: tuple[TexturedPatch, ...] = ()
    hoops: tuple[Hoop, ...] = ()
    floor: FloorParams = field(default_factory=FloorParams)

    def __post_init__(self) -> None:
        for name, cls in (("markers", DiscMarker), ("patches", TexturedPatch), ("hoops", Hoop)):
            items = tuple(getattr(self, name))
            for i, item in enumerate(items):
                if not isinstance(item, cls):
                    raise ValueError(
                        f"{name}[{i}] must be a {cls.__name__}, got {type(item).__name__}"
                    )
            object.__setattr__(self, name, items)
        if not isinstance(self.floor, FloorParams):
            raise ValueError(f"floor must be a FloorParams, got {type(self.floor).__name__}")


def aruco_patch(
    dictionary_name: str,
    marker_id: int,
    size_m: float,
    centre_m: ArrayLike,
    world_R_patch: ArrayLike | None = None,
    *,
    border_bits: int = 1,
    quiet_zone_cells: int = 1,
    velocity_m_s: ArrayLike = (0.0, 0.0, 0.0),
) -> TexturedPatch:
    """An ArUco (or AprilTag) marker as a textured patch, with a white quiet zone.

    Parameters
    ----------
    dictionary_name : str
        An OpenCV predefined dictionary, e.g. ``"DICT_4X4_50"``, ``"DICT_APRILTAG_36h11"``.
    marker_id : int
        Marker index in the dictionary.
    size_m : float
        Side of the marker's black square (outer edge of its border), m: the size a
        pose estimator is given.
    centre_m : array-like of shape (3,)
        Centre of the marker in the world frame, m.
    world_R_patch : array-like of shape (3, 3), optional
        Orientation (default identity: level, facing up, upright for an overhead camera).
    border_bits : int
        Width of the black border in cells (default 1).
    quiet_zone_cells : int
        Width of the white margin around the border in cells (default 1; 0 for none).
    velocity_m_s : array-like of shape (3,)
        World-frame velocity, m/s.

    Returns
    -------
    TexturedPatch
        One texel per cell, nearest-neighbour sampled; side
        ``size_m`` × (cells + 2·quiet_zone_cells) / cells.

    Raises
    ------
    ValueError
        If the dictionary is unknown or a parameter is out of range.
    """
    const = (
        getattr(cv2.aruco, dictionary_name, None) if dictionary_name.startswith("DICT_") else None
    )
    if not isinstance(const, int):
        raise ValueError(f"dictionary_name {dictionary_name!r} is not an OpenCV aruco dictionary")
    dictionary = cv2.aruco.getPredefinedDictionary(const)
    n_ids = int(dictionary.bytesList.shape[0])
    if not 0 <= marker_id < n_ids:
        raise ValueError(
            f"marker_id must be in 0..{n_ids - 1} for {dictionary_name}, got {marker_id}"
        )
    if border_bits < 1:
        raise ValueError(f"border_bits must be >= 1, got {border_bits}")
    if quiet_zone_cells < 0:
        raise ValueError(f"quiet_zone_cells must be >= 0, got {quiet_zone_cells}")
    side = _positive(size_m, "size_m")
    cells = int(dictionary.markerSize) + 2 * border_bits
    img = cv2.aruco.generateImageMarker(dictionary, int(marker_id), cells, borderBits=border_bits)
    tex = np.full((cells + 2 * quiet_zone_cells,) * 2, 255, dtype=np.uint8)
    q = quiet_zone_cells
    tex[q : q + cells, q : q + cells] = np.asarray(img, dtype=np.uint8).reshape(cells, cells)
    total = side * (cells + 2 * quiet_zone_cells) / cells
    return TexturedPatch(
        texture=tex,
        centre_m=np.asarray(centre_m, dtype=np.float64),
        size_m=(total, total),
        world_R_patch=np.eye(3) if world_R_patch is None else np.asarray(world_R_patch),
        velocity_m_s=np.asarray(velocity_m_s, dtype=np.float64),
        texture_filter=TextureFilter.NEAREST,
        name=f"{dictionary_name}:{marker_id}",
    )
