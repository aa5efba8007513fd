"""Landmarks located once from ArUco tags: hoops and obstacles, averaged, then frozen.

The paper located its hoops once, before flying, from ArUco tags seen by the overhead
camera. Each tag is bound in the arena file to an object (a hoop or an obstacle) by a
:class:`TagMount`: where the object sits in the tag's frame. A tag lies flat and face
up on a known horizontal plane (the floor, a stand, the top of an obstacle), so its
centre's ray meets that plane at its position, precisely, and its in-plane yaw comes
from its corners; depth from the tag's apparent size is not used (OpenCV's corners sit
about half a pixel inside a blurred tag, 2–4 % of range at 25 px).

:class:`LandmarkSurvey` collects the located tags frame by frame while the drones are
on the ground and averages them (mean position, circular mean of yaw); ``freeze`` gives
each bound object's pose, after which it no longer changes.

Frames: world z up; a tag's frame is OpenCV's (x right and y up on the printed tag,
z out of its face: world up for a tag lying face up); yaw about world z from world +x.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from navlab.vision.aruco import TagObservation, locate_on_plane
from navlab.vision.camera import CameraModel

__all__ = ["LandmarkSurvey", "LocatedObject", "TagMount", "wrap_angle"]


def wrap_angle(angle_rad: float) -> float:
    """``angle_rad`` wrapped to (−π, π], rad."""
    wrapped = math.atan2(math.sin(angle_rad), math.cos(angle_rad))
    return math.pi if wrapped == -math.pi else wrapped


def _turn(yaw_rad: float, v: tuple[float, float, float]) -> tuple[float, float, float]:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


@dataclass(frozen=True, slots=True)
class TagMount:
    """How an object is fixed to its tag: the object's pose in the tag's frame.

    Attributes
    ----------
    tag_id : int
        The tag's id in the arena's ArUco dictionary.
    size_m : float
        Side of the tag's black square, m.
    offset_m : tuple of 3 float
        The object's reference point (a hoop's centre, an obstacle's base centre) from
        the tag's centre, in the tag's frame (z up for a tag lying face up), m.
    yaw_rad : float
        The object's yaw (a hoop's axis, an obstacle's x side) from the tag's x axis, rad.
    kind : {"hoop", "obstacle"}
        What the tag is bound to.
    index : int
        The object's index among the arena's hoops or obstacles.
    """

    tag_id: int
    size_m: float
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    kind: str = "hoop"
    index: int = 0

    def __post_init__(self) -> None:
        if self.tag_id < 0:
            raise ValueError(f"tag_id must be >= 0, got {self.tag_id}")
        if not (math.isfinite(self.size_m) and self.size_m > 0.0):
            raise ValueError(f"size_m must be > 0 m, got {self.size_m}")
        if len(self.offset_m) != 3 or not all(math.isfinite(v) for v in self.offset_m):
            raise ValueError(f"offset_m must be 3 finite numbers, got {self.offset_m!r}")
        if self.kind not in ("hoop", "obstacle"):
            raise ValueError(f"kind must be 'hoop' or 'obstacle', got {self.kind!r}")
        object.__setattr__(self, "offset_m", tuple(float(v) for v in self.offset_m))

    def object_pose(
        self, tag_centre_m: Iterable[float], tag_yaw_rad: float
    ) -> tuple[tuple[float, float, float], float]:
        """The object's reference point (world, m) and yaw (rad) from its tag's pose."""
        cx, cy, cz = (float(v) for v in tag_centre_m)
        dx, dy, dz = _turn(tag_yaw_rad, self.offset_m)
        return (cx + dx, cy + dy, cz + dz), wrap_angle(tag_yaw_rad + self.yaw_rad)

    def tag_pose(
        self, object_m: Iterable[float], object_yaw_rad: float
    ) -> tuple[tuple[float, float, float], float]:
        """The tag's centre (world, m) and yaw (rad) for an object at this pose.

        The inverse of :meth:`object_pose`: where the simulator draws the tag.
        """
        tag_yaw = wrap_angle(object_yaw_rad - self.yaw_rad)
        ox, oy, oz = (float(v) for v in object_m)
        dx, dy, dz = _turn(tag_yaw, self.offset_m)
        return (ox - dx, oy - dy, oz - dz), tag_yaw

    def plane_height_m(self, object_z_m: float) -> float:
        """Height of the plane the tag lies on for an object at height ``object_z_m``, m."""
        return object_z_m - self.offset_m[2]


@dataclass(frozen=True, slots=True)
class LocatedObject:
    """An object located from its tag, averaged over the survey's frames.

    Attributes
    ----------
    mount : TagMount
        The binding that located it.
    position_m : tuple of 3 float
        The object's reference point, world frame, m.
    yaw_rad : float
        The object's yaw, rad.
    tag_position_m : tuple of 3 float
        The tag's mean centre, world frame, m.
    tag_yaw_rad : float
        The tag's mean yaw, rad.
    frames : int
        Number of frames in which the tag was seen.
    spread_m : float
        RMS distance of the single-frame tag centres from their mean, m.
    """

    mount: TagMount
    position_m: tuple[float, float, float]
    yaw_rad: float
    tag_position_m: tuple[float, float, float]
    tag_yaw_rad: float
    frames: int
    spread_m: float


class LandmarkSurvey:
    """Averages the bound tags' poses over frames; frozen once :meth:`freeze` is called.

    Parameters
    ----------
    mounts : iterable of TagMount
        The arena's bindings; tag ids must be unique.
    camera : CameraModel
        The calibrated camera the observations come from (with its world pose).
    heights_m : mapping tag id → float
        Height of the plane each tag lies on, world z, m.

    Raises
    ------
    ValueError
        A tag id bound twice, or a binding without a plane height.
    """

    def __init__(
        self, mounts: Iterable[TagMount], camera: CameraModel, heights_m: dict[int, float]
    ) -> None:
        self._mounts: dict[int, TagMount] = {}
        for mount in mounts:
            if mount.tag_id in self._mounts:
                raise ValueError(f"tag {mount.tag_id} is bound twice")
            if mount.tag_id not in heights_m:
                raise ValueError(f"tag {mount.tag_id} has no plane height")
            self._mounts[mount.tag_id] = mount
        self._camera = camera
        self._heights = dict(heights_m)
        self._positions: dict[int, list[NDArray[np.float64]]] = {k: [] for k in self._mounts}
        self._yaws: dict[int, list[float]] = {k: [] for k in self._mounts}
        self._frozen: dict[int, LocatedObject] | None = None
        self.frames = 0
        self.unbound: set[int] = set()

    @property
    def frozen(self) -> bool:
        """True once :meth:`freeze` was called (later observations are ignored)."""
        return self._frozen is not None

    def add(self, observations: Iterable[TagObservation]) -> int:
        """Add one frame's tag observations; returns how many bound tags it located.

        Tags of unknown ids are remembered in :attr:`unbound`; a tag whose corner rays
        miss its plane is skipped.
        """
        if self._frozen is not None:
            return 0
        self.frames += 1
        used = 0
        for obs in observations:
            if obs.id not in self._mounts:
                self.unbound.add(obs.id)
                continue
            try:
                pose = locate_on_plane(self._camera, obs, self._heights[obs.id])
            except ValueError:
                continue
            self._positions[obs.id].append(np.asarray(pose.position_m, dtype=np.float64))
            self._yaws[obs.id].append(float(pose.yaw_rad))
            used += 1
        return used

    def seen(self) -> dict[int, int]:
        """Frames in which each bound tag was located so far, by tag id."""
        return {k: len(v) for k, v in self._positions.items()}

    def freeze(self) -> dict[int, LocatedObject]:
        """The averaged pose of every bound tag seen at least once, by tag id (then frozen)."""
        if self._frozen is None:
            out: dict[int, LocatedObject] = {}
            for tag_id, mount in self._mounts.items():
                positions = self._positions[tag_id]
                if not positions:
                    continue
                stack = np.stack(positions)
                mean = stack.mean(axis=0)
                yaws = np.asarray(self._yaws[tag_id])
                yaw = math.atan2(float(np.sin(yaws).mean()), float(np.cos(yaws).mean()))
                spread = float(np.sqrt(np.mean(np.sum((stack - mean) ** 2, axis=1))))
                centre = (float(mean[0]), float(mean[1]), float(mean[2]))
                position, object_yaw = mount.object_pose(centre, yaw)
                out[tag_id] = LocatedObject(
                    mount, position, object_yaw, centre, wrap_angle(yaw), len(positions), spread
                )
            self._frozen = out
        return dict(self._frozen)
