"""Landing on a moving platform: follow, descend on a glide cone, touch down, or abort.

:class:`LandingGuide` turns the drone's estimate and the platform's estimate
(:class:`~navlab.estimate.platform.PlatformState`) into a moving setpoint, frame by frame:

``follow``
    Hold ``follow_height_m`` above the deck, over its centre; the setpoint moves with
    the platform's estimated velocity (the runtime feeds that velocity forward and
    leads the setpoint by the loop's latency). Once the horizontal error has stayed
    within ``align_tolerance_m`` for ``settle_s``, descend.
``descend``
    The height setpoint comes down at ``descent_speed_m_s`` (easing into the flare
    height, so the altitude hold does not dip onto the deck) as long as the drone is
    inside the glide cone: horizontal error ≤ ``touchdown_tolerance_m`` +
    ``cone_slope`` × height above the deck. Outside it the setpoint stops coming
    down; outside it for ``abort_after_s``, or with the platform's prediction worse
    than ``max_sigma_m`` (its marker hidden too long), the attempt is aborted.
``flare``
    At ``flare_height_m`` above the deck: the moment the error carried to the moment of
    contact is within ``touchdown_tolerance_m`` the guide asks for the touchdown
    (``CUT``: the motors stop and the drone drops onto the deck; or the firmware's
    ``LAND``); no touchdown within ``abort_after_s`` aborts.
``climb``
    After an abort: back up to ``follow_height_m`` over the platform, then follow
    again; the abort after ``retries`` retries climbs back too and then gives up, and the
    mission lands at its waypoint instead.

While following, a platform whose prediction is worse than ``max_sigma_m`` (its marker
unseen too long) is not followed: the drone holds where it was last known, with nothing
fed forward, and gives up after ``search_timeout_s``.

Why the motors are cut rather than the firmware's land command: MagisV2's LAND
(``command/command.cpp``) descends at (1200 − 1500)/4 = −75 cm/s, ignores every
SET_COMMAND while it runs (no abort), and disarms only once the descent has stopped
*and* at least 2 s have passed, so the drone would sit armed and skidding on a moving
deck for two seconds. Dropping the ARM box (AUX4 below 1300) disarms at once
(``processRcStickPositions``: ``disarm_kill_switch``) from a few centimetres up, where
a nano drone lands unhurt. Both are available (``touchdown``).

Units: m, s; heights are of the drone's marker above the deck's plane minus
``marker_height_m`` (the marker's height above the drone's feet).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from navlab.estimate.platform import PlatformState

__all__ = ["LandingGuide", "LandingSpec", "LandingStage", "LandingStep"]

FloatArray = NDArray[np.float64]


MAX_DESCENT_M_S = 0.8
"""Fastest descent the firmware's altitude hold commands ((1100 − 1500)/4 cm/s), m/s."""

MAX_STEP_S = 0.1
"""Longest time one update may advance the descent, s: a longer gap between updates (the
mission held the drone while its marker was lost) restarts the attempt's timers."""

FLARE_EASE_PER_S = 2.5
"""Near the flare the descent slows to this rate times the height left (at least 0.1 m/s), 1/s."""

FLARE_SLACK_M = 0.06
"""At the flare the touchdown is made with the drone estimated up to this much above the
flare height, m: a 5 px marker's range is a few per cent uncertain (centimetres of
height at 3 m), and a drone whose setpoint reached the flare may already sit on the deck
while its estimate says it hovers above; a drop of 10 cm does a nano drone no harm."""

MAX_TOUCHDOWN_SPEED_M_S = 0.15
"""Drone's speed relative to the deck above which no touchdown is made, m/s."""


class LandingStage(StrEnum):
    """Where a landing attempt is."""

    SEARCH = "search"
    """The platform has not been seen yet: hold the waypoint."""
    FOLLOW = "follow"
    CLIMB = "climb"
    DESCEND = "descend"
    FLARE = "flare"
    TOUCHDOWN = "touchdown"
    """Touchdown asked; the mission waits for the drone to report it disarmed."""
    GIVE_UP = "give_up"
    """Too many aborts: the mission lands at its waypoint."""


@dataclass(frozen=True, slots=True)
class LandingSpec:
    """How to land on the platform.

    Attributes
    ----------
    follow_height_m : float
        Height above the deck while following, m.
    align_tolerance_m : float
        Horizontal error below which the descent may start, m.
    settle_s : float
        How long the error must stay below ``align_tolerance_m`` first, s.
    descent_speed_m_s : float
        Speed of the height setpoint coming down, m/s.
    cone_slope : float
        Glide cone: allowed horizontal error grows by this much per metre of height.
    flare_height_m : float
        Height above the deck where the touchdown is made, m.
    touchdown_tolerance_m : float
        Horizontal error (estimated, carried to the moment of contact) within which the
        touchdown is made, m; the platform's 1σ must be within it too (its marker seen
        again after the drone's shadow passed).
    touchdown : {"cut", "land"}
        ``cut``: disarm (AUX4 low) at the flare height; ``land``: the firmware's land
        command (see the module notes).
    abort_after_s : float
        Outside the glide cone (or unable to touch down at the flare height) this
        long aborts the attempt, s.
    max_sigma_m : float
        The platform's position 1σ above which the attempt is aborted, m.
    retries : int
        Aborted attempts allowed before giving up.
    marker_height_m : float
        The drone's marker above its feet, m.
    search_timeout_s : float
        Give up when the platform was not seen within this time, or its prediction
        stayed too uncertain to follow this long, s.
    """

    follow_height_m: float = 0.4
    align_tolerance_m: float = 0.04
    settle_s: float = 0.5
    descent_speed_m_s: float = 0.5
    cone_slope: float = 0.3
    flare_height_m: float = 0.04
    touchdown_tolerance_m: float = 0.015
    touchdown: Literal["cut", "land"] = "cut"
    abort_after_s: float = 2.5
    max_sigma_m: float = 0.08
    retries: int = 4
    marker_height_m: float = 0.02
    search_timeout_s: float = 20.0

    def __post_init__(self) -> None:
        for name in (
            "follow_height_m",
            "align_tolerance_m",
            "descent_speed_m_s",
            "flare_height_m",
            "touchdown_tolerance_m",
            "abort_after_s",
            "max_sigma_m",
            "search_timeout_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if self.flare_height_m >= self.follow_height_m:
            raise ValueError("flare_height_m must be below follow_height_m")
        if self.descent_speed_m_s > MAX_DESCENT_M_S:
            raise ValueError(
                f"descent_speed_m_s must be <= {MAX_DESCENT_M_S} (the altitude hold's fastest "
                f"descent), got {self.descent_speed_m_s}"
            )
        if self.cone_slope < 0.0 or self.settle_s < 0.0 or self.retries < 0:
            raise ValueError("cone_slope, settle_s and retries must be >= 0")
        if self.touchdown not in ("cut", "land"):
            raise ValueError(f"touchdown must be 'cut' or 'land', got {self.touchdown!r}")


@dataclass(frozen=True, slots=True, eq=False)
class LandingStep:
    """What the guide asks for on one update.

    Attributes
    ----------
    stage : LandingStage
    setpoint_m, velocity_m_s : ndarray of shape (3,) or None
        Moving setpoint and its velocity (None in ``SEARCH``/``GIVE_UP``/``TOUCHDOWN``).
    touchdown : bool
        Make the touchdown now (once).
    events : tuple of (kind, detail)
        ``descend``, ``abort`` (with the reason), ``touchdown``, ``give_up``.
    error_m : float or None
        Horizontal error drone − platform, m.
    """

    stage: LandingStage
    setpoint_m: FloatArray | None
    velocity_m_s: FloatArray | None
    touchdown: bool = False
    events: tuple[tuple[str, str], ...] = ()
    error_m: float | None = None


class LandingGuide:
    """The landing's state machine for one drone (see the module notes).

    Parameters
    ----------
    spec : LandingSpec
    """

    def __init__(self, spec: LandingSpec) -> None:
        self.spec = spec
        self.stage = LandingStage.SEARCH
        self.aborts = 0
        self._t0: float | None = None
        self._last_t: float | None = None
        self._aligned_since: float | None = None
        self._outside_since: float | None = None
        self._flare_since: float | None = None
        self._uncertain_since: float | None = None
        self._last_good: FloatArray | None = None
        self._giving_up: str | None = None
        self._h_cmd = spec.follow_height_m

    def update(
        self,
        t_s: float,
        position_m: FloatArray | None,
        platform: PlatformState | None,
        *,
        velocity_m_s: FloatArray | None = None,
        lead_s: float = 0.0,
    ) -> LandingStep:
        """One frame: the drone's and the platform's estimates at ``t_s``.

        ``velocity_m_s`` (the drone's, m/s) and ``lead_s`` (from the frame's capture to
        the moment a command acts, s) let the touchdown be judged where the drone will
        meet the deck: the relative position is carried forward over the lead and the
        fall from the flare height. A gap between updates (the mission held the drone
        while its marker was lost) restarts the attempt's timers and does not count as
        descent.
        """
        spec = self.spec
        if self._t0 is None:
            self._t0 = t_s
        gap = 0.0 if self._last_t is None else max(t_s - self._last_t, 0.0)
        self._last_t = t_s
        dt = min(gap, MAX_STEP_S)
        if gap > MAX_STEP_S:
            self._aligned_since = self._outside_since = None
            self._flare_since = None if self._flare_since is None else t_s
        if self.stage in (LandingStage.TOUCHDOWN, LandingStage.GIVE_UP):
            return LandingStep(self.stage, None, None)
        if platform is None or position_m is None:
            if t_s - self._t0 >= spec.search_timeout_s and platform is None:
                return self._give_up(f"platform not seen within {spec.search_timeout_s:.0f} s")
            return LandingStep(self.stage, None, None)
        if self.stage is LandingStage.SEARCH:
            self.stage = LandingStage.FOLLOW
        deck = platform.position_m
        height = float(position_m[2]) - spec.marker_height_m - float(deck[2])
        error = float(np.hypot(*(position_m[:2] - deck[:2])))
        events: list[tuple[str, str]] = []
        vz = 0.0
        uncertain = platform.sigma_m > spec.max_sigma_m
        if uncertain and self.stage in (LandingStage.FOLLOW, LandingStage.CLIMB):
            return self._wait_for_platform(t_s, deck, error)
        self._uncertain_since = None
        self._last_good = deck.copy()
        if self.stage is LandingStage.FOLLOW:
            self._h_cmd = spec.follow_height_m
            if error <= spec.align_tolerance_m:
                if self._aligned_since is None:
                    self._aligned_since = t_s
                if t_s - self._aligned_since >= spec.settle_s:
                    self.stage = LandingStage.DESCEND
                    self._outside_since = None
                    events.append(("descend", f"aligned within {error * 100:.1f} cm"))
            else:
                self._aligned_since = None
        elif self.stage is LandingStage.CLIMB:
            self._h_cmd = spec.follow_height_m
            if height >= spec.follow_height_m - 0.05:
                if self._giving_up is not None:
                    return self._give_up(self._giving_up)
                self.stage = LandingStage.FOLLOW
                self._aligned_since = None
        elif self.stage in (LandingStage.DESCEND, LandingStage.FLARE):
            cone = spec.touchdown_tolerance_m + spec.cone_slope * max(height, 0.0)
            reason = None
            if uncertain:
                reason = f"platform uncertain ({platform.sigma_m * 100:.1f} cm 1σ)"
            if error > cone:
                if self._outside_since is None:
                    self._outside_since = t_s
                if t_s - self._outside_since >= spec.abort_after_s:
                    reason = f"misaligned {error * 100:.1f} cm for {spec.abort_after_s:g} s"
            else:
                self._outside_since = None
                if self.stage is LandingStage.DESCEND:
                    # ease into the flare: an altitude hold stopping from full descent
                    # speed dips a few centimetres, onto the deck
                    rate = min(
                        spec.descent_speed_m_s,
                        max(FLARE_EASE_PER_S * (self._h_cmd - spec.flare_height_m), 0.1),
                    )
                    self._h_cmd = max(self._h_cmd - rate * dt, spec.flare_height_m)
                    vz = -rate if self._h_cmd > spec.flare_height_m else 0.0
            if self.stage is LandingStage.DESCEND and self._h_cmd <= spec.flare_height_m:
                self.stage = LandingStage.FLARE
                self._flare_since = t_s
            if (
                reason is None
                and self.stage is LandingStage.FLARE
                and self._flare_since is not None
                and t_s - self._flare_since >= spec.abort_after_s
            ):
                reason = f"no touchdown within {spec.abort_after_s:g} s at the flare"
            if reason is not None:
                return self._abort(t_s, reason, platform, error)
            rel = position_m[:2] - deck[:2]
            rel_v = (
                np.zeros(2)
                if velocity_m_s is None
                else np.asarray(velocity_m_s)[:2] - platform.velocity_m_s[:2]
            )
            fall = lead_s + math.sqrt(2.0 * max(height, 0.0) / 9.81)
            meet = float(np.hypot(*(rel + rel_v * fall)))
            if (
                self.stage is LandingStage.FLARE
                and height <= spec.flare_height_m + FLARE_SLACK_M
                and error <= 2.0 * spec.touchdown_tolerance_m
                and meet <= spec.touchdown_tolerance_m
                and float(np.hypot(*rel_v)) <= MAX_TOUCHDOWN_SPEED_M_S
                and platform.sigma_m <= spec.touchdown_tolerance_m
            ):
                self.stage = LandingStage.TOUCHDOWN
                events.append(
                    ("touchdown", f"{meet * 100:.1f} cm off at contact, {height * 100:.1f} cm up")
                )
                return LandingStep(self.stage, None, None, True, tuple(events), error)
        return self._step(deck, platform.velocity_m_s, vz, tuple(events), error)

    def _step(
        self,
        deck: FloatArray,
        deck_velocity: FloatArray,
        vz: float,
        events: tuple[tuple[str, str], ...],
        error: float | None,
    ) -> LandingStep:
        setpoint = np.array(
            [deck[0], deck[1], float(deck[2]) + self.spec.marker_height_m + self._h_cmd]
        )
        velocity = np.array([deck_velocity[0], deck_velocity[1], vz])
        return LandingStep(self.stage, setpoint, velocity, False, events, error)

    def _wait_for_platform(self, t_s: float, deck: FloatArray, error: float) -> LandingStep:
        """The platform's prediction is too uncertain to follow: hold where it was last known.

        No velocity is fed forward (a stale prediction would run away); after
        ``search_timeout_s`` of this the guide gives up.
        """
        if self._uncertain_since is None:
            self._uncertain_since = t_s
        if t_s - self._uncertain_since >= self.spec.search_timeout_s:
            return self._give_up(
                f"platform lost for {self.spec.search_timeout_s:.0f} s (prediction too uncertain)"
            )
        self._aligned_since = None
        self._h_cmd = self.spec.follow_height_m
        last = self._last_good if self._last_good is not None else deck
        return self._step(last, np.zeros(3), 0.0, (), error)

    def _abort(self, t_s: float, reason: str, platform: PlatformState, error: float) -> LandingStep:
        self.aborts += 1
        self.stage = LandingStage.CLIMB
        self._outside_since = None
        self._aligned_since = None
        self._flare_since = None
        self._h_cmd = self.spec.follow_height_m
        if self.aborts > self.spec.retries:
            # climb clear of the deck first; the mission flies away from up there
            self._giving_up = f"{reason}; {self.aborts} attempts failed"
            detail = f"{reason}: climbing back to give up ({self.aborts} attempts)"
        else:
            detail = f"{reason}: climbing back (retry {self.aborts}/{self.spec.retries})"
        return self._step(
            platform.position_m, platform.velocity_m_s, 0.0, (("abort", detail),), error
        )

    def _give_up(self, reason: str) -> LandingStep:
        self.stage = LandingStage.GIVE_UP
        return LandingStep(self.stage, None, None, False, (("give_up", reason),))
