"""The landing guide: follow, descend in the cone, touch down; abort, retry, give up."""

from __future__ import annotations

import numpy as np
import pytest

from navlab.estimate import PlatformState
from navlab.missions import (
    LandingGuide,
    LandingSpec,
    LandingStage,
    LandingStep,
    MissionSpec,
    Waypoint,
)

DECK_Z = 0.121


def _platform(t: float, x: float = 0.0, sigma: float = 0.002) -> PlatformState:
    return PlatformState(
        t_s=t,
        position_m=np.array([x, 0.0, DECK_Z]),
        velocity_m_s=np.array([0.2, 0.0, 0.0]),
        covariance_m2=np.eye(2) * sigma**2,
        since_seen_s=0.0,
    )


def _fly(
    guide: LandingGuide, offset_m: float, seconds: float, sigma: float = 0.002
) -> list[LandingStep]:
    """A drone that follows its setpoint exactly, ``offset_m`` to the side of it."""
    steps = []
    z = DECK_Z + 0.02 + guide.spec.follow_height_m
    for k in range(int(seconds * 30)):
        t = k / 30
        pos = np.array([0.2 * t, offset_m, z])
        step = guide.update(
            t, pos, _platform(t, 0.2 * t, sigma), velocity_m_s=np.array([0.2, 0.0, 0.0])
        )
        steps.append(step)
        if step.touchdown or step.stage is LandingStage.GIVE_UP:
            break
        if step.setpoint_m is not None:
            z = float(step.setpoint_m[2])
    return steps


def test_aligned_drone_descends_and_touches_down_once() -> None:
    guide = LandingGuide(LandingSpec())
    steps = _fly(guide, 0.005, 10.0)
    kinds = [k for s in steps for k, _ in s.events]
    assert kinds == ["descend", "touchdown"]
    assert steps[-1].touchdown
    # the setpoint leads with the platform's velocity and comes down at the descent speed
    descending = [
        s for s in steps if s.stage is LandingStage.DESCEND and s.velocity_m_s is not None
    ]
    first, second = descending[0].velocity_m_s, descending[1].velocity_m_s
    assert first is not None
    assert second is not None
    assert first[0] == pytest.approx(0.2)
    assert second[2] == pytest.approx(-0.5)


def test_misaligned_drone_never_descends_below_its_cone_and_gives_up() -> None:
    guide = LandingGuide(LandingSpec(retries=1, align_tolerance_m=0.05, settle_s=0.0))
    steps = _fly(guide, 0.045, 30.0)
    kinds = [k for s in steps for k, _ in s.events]
    assert "touchdown" not in kinds
    assert kinds.count("abort") == 2  # the retry, then the one that gives up
    assert kinds[-1] == "give_up"
    assert steps[-1].stage is LandingStage.GIVE_UP
    lowest = min(s.setpoint_m[2] for s in steps if s.setpoint_m is not None)
    # outside the cone at 4.5 cm off: 1.5 cm + 0.3 × h ≥ 4.5 cm needs h ≥ 10 cm (less one
    # frame's step of the descent, 1.7 cm)
    assert lowest - DECK_Z - 0.02 > 0.1 - 0.5 / 30 - 1e-9


def test_an_uncertain_platform_aborts_the_descent_and_is_not_followed() -> None:
    spec = LandingSpec(max_sigma_m=0.01)
    guide = LandingGuide(spec)
    z = DECK_Z + 0.02 + spec.follow_height_m
    t = 0.0
    for k in range(40):  # aligned and certain: the descent starts
        t = k / 30
        guide.update(t, np.array([0.2 * t, 0.0, z]), _platform(t, 0.2 * t))
    assert guide.stage is LandingStage.DESCEND
    step = guide.update(t + 0.03, np.array([0.2 * t, 0.0, z]), _platform(t, 0.2 * t, 0.05))
    assert [k for k, _ in step.events] == ["abort"]
    assert "uncertain" in step.events[0][1]
    # while it stays uncertain the drone holds where the platform was last known
    held = guide.update(t + 0.1, np.array([0.2 * t, 0.0, z]), _platform(t, 0.5, 0.05))
    assert held.setpoint_m is not None
    assert held.velocity_m_s is not None
    assert held.setpoint_m[0] == pytest.approx(0.2 * t, abs=1e-9)
    assert np.all(held.velocity_m_s == 0.0)


def test_a_gap_between_updates_does_not_count_as_descent() -> None:
    spec = LandingSpec()
    guide = LandingGuide(spec)
    z = DECK_Z + 0.02 + spec.follow_height_m
    t = 0.0
    for k in range(25):
        t = k / 30
        step = guide.update(t, np.array([0.0, 0.0, z]), _platform(t))
    assert guide.stage is LandingStage.DESCEND
    assert step.setpoint_m is not None
    before = float(step.setpoint_m[2])
    after = guide.update(t + 1.0, np.array([0.0, 0.0, z]), _platform(t + 1.0))
    assert after.setpoint_m is not None
    assert before - float(after.setpoint_m[2]) <= spec.descent_speed_m_s * 0.1 + 1e-9
    assert guide.stage is LandingStage.DESCEND


def test_a_flare_without_touchdown_times_out() -> None:
    spec = LandingSpec(abort_after_s=1.0)
    guide = LandingGuide(spec)
    stuck_z = DECK_Z + 0.02 + 0.15  # its estimate stays 15 cm up: no touchdown
    z = DECK_Z + 0.02 + spec.follow_height_m
    kinds: list[str] = []
    for k in range(30 * 8):
        t = k / 30
        step = guide.update(t, np.array([0.0, 0.0, z]), _platform(t))
        kinds += [e for e, _ in step.events]
        if guide.stage is LandingStage.FLARE:
            z = stuck_z
        if "abort" in kinds:
            break
    assert "abort" in kinds
    assert "touchdown" not in kinds


def test_spec_is_validated() -> None:
    with pytest.raises(ValueError, match="flare_height_m"):
        LandingSpec(flare_height_m=0.5, follow_height_m=0.4)
    with pytest.raises(ValueError, match="touchdown"):
        LandingSpec(touchdown="drop")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="landing"):
        MissionSpec("x", "hover", (Waypoint((0, 0, 1), hold_s=20.0),), landing=LandingSpec())


def test_mission_file_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from navlab.missions import load_mission

    spec = load_mission("examples/missions/landing.yaml")
    assert spec.kind == "landing"
    assert spec.landing is not None
    assert spec.landing.touchdown == "cut"
    again = MissionSpec.from_json(spec.to_json())
    assert again == spec


def test_the_runner_streams_the_cut_until_the_drone_reports_it_disarmed() -> None:
    from navlab.missions import Action, MissionRunner, Phase, SafetyConfig

    spec = MissionSpec("land", "landing", (Waypoint((0.0, 0.0, 0.6), tolerance_m=0.1, hold_s=0.5),))
    runner = MissionRunner(spec, SafetyConfig(), start_m=(0.0, 0.0, 0.0))
    pos = np.array([0.0, 0.0, 0.02])
    actions = []
    landed = False
    for k in range(30 * 30):
        t = k / 30
        deck = _platform(t, 0.2 * t)
        out = runner.update(
            t,
            position_m=pos,
            since_camera_s=0.0,
            takeoff_done=k > 30,
            landed=landed,
            platform=deck,
            velocity_m_s=np.array([0.2, 0.0, 0.0]) if runner.landing else np.zeros(3),
        )
        actions.append(out.action)
        if out.setpoint_m is not None and out.action == Action.CONTROL:
            pos = np.array(out.setpoint_m)  # a perfect follower
        if actions.count(Action.CUT) >= 5:
            landed = True
        if runner.done:
            break
    assert runner.done
    assert runner.completed
    assert runner.land_reason == "landed on the platform"
    first = actions.index(Action.CUT)
    assert set(actions[first:-1]) == {Action.CUT}  # disarmed frames until confirmed
    assert runner.phase is Phase.DONE
