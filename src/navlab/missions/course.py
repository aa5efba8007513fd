"""A mission through an arena's hoops, planned when it is flown (``kind: hoops``).

The path of a hoops mission does not exist when the file is written: it is planned,
before take-off, in the world the camera has surveyed (the hoops and obstacles located
from their tags). A :class:`CourseMission` holds everything else: how to fly the path,
how long to hold at its ends, the time limit. Once planned, :meth:`CourseMission.mission`
turns it into an ordinary ``path`` :class:`~navlab.missions.spec.MissionSpec`::

    name: through the hoops
    kind: hoops
    follow: {speed_m_s: 0.5, gate_speed_m_s: 0.25}
    survey_frames: 30
    max_duration_s: 150
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from pydantic import Field

from navlab.errors import InputError
from navlab.files import validate_file
from navlab.missions.path import FlightPath, FollowSpec
from navlab.missions.spec import (
    PATH_END_HOLD_S,
    PATH_START_HOLD_S,
    MissionSpec,
    _FollowModel,
    _Model,
)

__all__ = ["CourseMission", "load_course_mission"]


@dataclass(frozen=True, slots=True)
class CourseMission:
    """Fly through the arena's hoops in order along a path planned before take-off.

    Attributes
    ----------
    name : str
    follow : FollowSpec
        Speeds and look-aheads of the path follower.
    survey_frames : int
        Camera frames averaged to locate the tags before planning (drones on the ground).
    start_hold_s, hold_s : float
        Settling time at the path's start and hold at its end, s.
    land_at_end : bool
    max_duration_s : float
        Time limit of the flight, s.
    takeoff_height_m : float
        Take-off height above the start, m; the path starts there.
    """

    name: str = "through the hoops"
    follow: FollowSpec = field(default_factory=FollowSpec)
    survey_frames: int = 30
    start_hold_s: float = PATH_START_HOLD_S
    hold_s: float = PATH_END_HOLD_S
    land_at_end: bool = True
    max_duration_s: float = 150.0
    takeoff_height_m: float = 1.0

    def __post_init__(self) -> None:
        if not 1 <= self.survey_frames <= 10_000:
            raise ValueError(f"survey_frames must be within 1..10000, got {self.survey_frames}")
        for name in ("start_hold_s", "hold_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"{name} must be >= 0 s, got {getattr(self, name)}")
        for name in ("max_duration_s", "takeoff_height_m"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")

    def mission(self, path: FlightPath) -> MissionSpec:
        """The ``path`` mission flying ``path`` (planned from the take-off point)."""
        return MissionSpec.along_path(
            FlightPath(path.points_m, path.gates, self.follow),
            name=self.name,
            start_hold_s=self.start_hold_s,
            hold_s=self.hold_s,
            land_at_end=self.land_at_end,
            max_duration_s=self.max_duration_s,
            takeoff_height_m=self.takeoff_height_m,
        )


_DEFAULT = CourseMission()


class _CourseModel(_Model):
    name: str | None = Field(default=None, min_length=1)
    kind: Literal["hoops"]
    follow: _FollowModel = _FollowModel()
    survey_frames: int = Field(default=_DEFAULT.survey_frames, ge=1, le=10_000)
    start_hold_s: float = Field(default=_DEFAULT.start_hold_s, ge=0.0)
    hold_s: float = Field(default=_DEFAULT.hold_s, ge=0.0)
    land_at_end: bool = _DEFAULT.land_at_end
    max_duration_s: float = Field(default=_DEFAULT.max_duration_s, gt=0.0)
    takeoff_height_m: float = Field(default=_DEFAULT.takeoff_height_m, gt=0.0)


def load_course_mission(data: object, source: str, default_name: str) -> CourseMission:
    """Validate a ``kind: hoops`` mission's data into a :class:`CourseMission`.

    Raises
    ------
    InputError
        A bad or missing field, naming ``source`` and the field.
    """
    model = validate_file(
        _CourseModel,
        data,
        source,
        what="a mission file",
        hint="a hoops mission: kind: hoops, follow:, survey_frames: (examples/missions/hoops.yaml)",
    )
    try:
        follow = FollowSpec(**model.follow.model_dump())
    except ValueError as err:
        raise InputError(f"{source}: field 'follow': {err}") from err
    return CourseMission(
        name=model.name or default_name,
        follow=follow,
        survey_frames=model.survey_frames,
        start_hold_s=model.start_hold_s,
        hold_s=model.hold_s,
        land_at_end=model.land_at_end,
        max_duration_s=model.max_duration_s,
        takeoff_height_m=model.takeoff_height_m,
    )
