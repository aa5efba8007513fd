"""The course in an arena file: hoops and obstacles, the ArUco tags that locate them, planning.

Each hoop or obstacle may carry an ArUco tag (``tag:``): its id in the arena's dictionary
(``aruco_dictionary``, OpenCV's name without ``DICT_``), its size, and where the object
sits in the tag's frame (``offset_m``, ``yaw_deg``). The simulator draws the tag there;
on hardware the camera locates the tag and the binding gives the object. By default a
hoop's tag lies face up on the floor just before the hoop, on its axis (its x axis along
the way through), and an obstacle's on the centre of its top::

    aruco_dictionary: 4X4_50
    hoops:
      - {centre_m: [1.0, 0.0, 1.0], yaw_deg: 90, inner_radius_m: 0.25, tag: {id: 1}}
    obstacles:
      - {shape: cylinder, centre_m: [0.0, 0.5], radius_m: 0.1, height_m: 1.6, tag: {id: 7}}
      - {shape: box, centre_m: [-1.0, 0.0], size_m: [0.4, 0.3], height_m: 1.2, yaw_deg: 20}
    plan: {bounds_min_m: [-2, -1.5, 0.3], bounds_max_m: [2, 1.5, 1.8], margin_m: 0.04}

``centre_m`` and ``yaw_deg`` are where the object really is in the simulator; on
hardware they are what ``navlab plan`` plans with, and what the camera's survey replaces.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from navlab.estimate.landmarks import TagMount

__all__ = [
    "HOOP_TAG_BEFORE_M",
    "HoopConfig",
    "ObstacleConfig",
    "PlanSettings",
    "StrictModel",
    "TagConfig",
]

HOOP_TAG_BEFORE_M = 0.35
"""A hoop's tag lies on the floor this far before the hoop along its axis, m (default)."""


class StrictModel(BaseModel):
    """A frozen pydantic model that refuses unknown keys (every arena-file section)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class TagConfig(StrictModel):
    """An ArUco tag fixed to a hoop or an obstacle, lying face up."""

    id: int = Field(ge=0, description="the tag's id in the arena's dictionary")
    size_m: float = Field(default=0.15, gt=0.0, description="side of the black square, m")
    offset_m: tuple[float, float, float] | None = Field(
        default=None,
        description="the object's centre (hoop) or base centre (obstacle) from the tag's "
        "centre, in the tag's frame (x, y on the tag, z up), m; default: the tag on top",
    )
    yaw_deg: float = Field(
        default=0.0, description="the object's yaw from the tag's x axis, degrees"
    )

    def mount(
        self, default_offset_m: tuple[float, float, float], kind: str, index: int
    ) -> TagMount:
        """The :class:`~navlab.estimate.landmarks.TagMount` of this tag."""
        offset = default_offset_m if self.offset_m is None else self.offset_m
        return TagMount(self.id, self.size_m, offset, math.radians(self.yaw_deg), kind, index)


class HoopConfig(StrictModel):
    """A vertical hoop to fly through (a torus), optionally located by its tag."""

    centre_m: tuple[float, float, float] = Field(description="centre of the opening, m")
    yaw_deg: float = Field(default=0.0, description="direction of the way through, degrees")
    inner_radius_m: float = Field(default=0.25, gt=0.0, description="radius of the opening, m")
    tube_m: float = Field(default=0.03, gt=0.0, description="thickness of the frame, m")
    tag: TagConfig | None = None

    @property
    def yaw_rad(self) -> float:
        """Direction of the hoop's axis, rad from world +x."""
        return math.radians(self.yaw_deg)

    @property
    def axis(self) -> tuple[float, float, float]:
        """Unit direction of the way through (horizontal), world frame."""
        return (math.cos(self.yaw_rad), math.sin(self.yaw_rad), 0.0)

    def point_on_axis(self, offset_m: float) -> tuple[float, float, float]:
        """The point ``offset_m`` along the axis from the centre (negative: before it), m."""
        (cx, cy, cz), (ax, ay, _) = self.centre_m, self.axis
        return (cx + offset_m * ax, cy + offset_m * ay, cz)

    @property
    def outer_radius_m(self) -> float:
        """Radius of the frame's outer edge, m."""
        return self.inner_radius_m + self.tube_m

    def mount(self, index: int) -> TagMount | None:
        """The tag binding (None without a tag).

        Default: the tag lies on the floor :data:`HOOP_TAG_BEFORE_M` before the hoop on
        its axis, its x axis along the way through (on the stand's foot: the hoop's frame
        does not cross it in the camera's view, and no drone flies under it).
        """
        if self.tag is None:
            return None
        return self.tag.mount((HOOP_TAG_BEFORE_M, 0.0, self.centre_m[2]), "hoop", index)


class ObstacleConfig(StrictModel):
    """An obstacle standing on the floor: a vertical cylinder or a box."""

    shape: Literal["cylinder", "box"] = "cylinder"
    centre_m: tuple[float, float] = Field(description="centre of its base on the floor, m")
    radius_m: float | None = Field(default=None, gt=0.0, description="cylinder: radius, m")
    size_m: tuple[float, float] | None = Field(
        default=None, description="box: side lengths along its x and y, m"
    )
    height_m: float = Field(gt=0.0, description="height of its top above the floor, m")
    yaw_deg: float = Field(default=0.0, description="box: yaw of its x side, degrees")
    tag: TagConfig | None = None

    @model_validator(mode="after")
    def _dimensions(self) -> ObstacleConfig:
        if self.shape == "cylinder" and self.radius_m is None:
            raise ValueError("a cylinder needs radius_m")
        if self.shape == "cylinder" and self.size_m is not None:
            raise ValueError("size_m is for a box; a cylinder has radius_m")
        if self.shape == "box":
            if self.size_m is None:
                raise ValueError("a box needs size_m: [x, y]")
            if self.radius_m is not None:
                raise ValueError("radius_m is for a cylinder; a box has size_m")
            if min(self.size_m) <= 0.0:
                raise ValueError(f"size_m must be > 0, got {list(self.size_m)}")
        return self

    @property
    def footprint_m(self) -> tuple[float, float]:
        """Side lengths of its footprint along its x and y (a cylinder: its diameter), m."""
        if self.size_m is not None:
            return self.size_m
        d = 2.0 * float(self.radius_m or 0.0)
        return (d, d)

    def mount(self, index: int) -> TagMount | None:
        """The tag binding (None without a tag); default: the tag on the top's centre."""
        if self.tag is None:
            return None
        return self.tag.mount((0.0, 0.0, -self.height_m), "obstacle", index)


class PlanSettings(StrictModel):
    """Where and how paths are planned (``plan:``): the flyable box and the planner."""

    bounds_min_m: tuple[float, float, float] = Field(
        default=(-2.0, -1.5, 0.3), description="lowest corner of the flyable box (floor), m"
    )
    bounds_max_m: tuple[float, float, float] = Field(
        default=(2.0, 1.5, 1.8), description="highest corner of the flyable box (ceiling), m"
    )
    drone_radius_m: float = Field(
        default=0.08, gt=0.0, description="the drone as a sphere (props included), m"
    )
    margin_m: float = Field(default=0.04, ge=0.0, description="clearance kept beyond it, m")
    approach_m: float = Field(
        default=0.35, gt=0.0, description="entry and exit points from a hoop's centre, m"
    )
    keep_visible: bool = Field(
        default=True,
        description="plan around the camera's blind spots below obstacles' tops (the "
        "drone's marker stays in view)",
    )
    planner: Literal["rrtstar", "informed", "bitstar"] = "rrtstar"
    budget_s: float = Field(default=0.3, gt=0.0, description="planning time cap per leg, s")
    seed: int = Field(default=0, ge=0)
    order: tuple[int, ...] | None = Field(
        default=None, description="hoops in the order to fly them (indices; default: as listed)"
    )

    @model_validator(mode="after")
    def _box(self) -> PlanSettings:
        lo, hi = self.bounds_min_m, self.bounds_max_m
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ValueError(f"bounds_min_m {list(lo)} must be below bounds_max_m {list(hi)}")
        if lo[2] < 0.0:
            raise ValueError(f"bounds_min_m z (the floor limit) must be >= 0, got {lo[2]}")
        return self
