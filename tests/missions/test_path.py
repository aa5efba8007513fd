"""Path following through gates, flown by a point-mass drone with a first-order lag."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.missions import FlightPath, FollowSpec, FollowStep, Gate, PathFollower
from navlab.missions.path import MAX_STEP_S

FloatArray = NDArray[np.float64]

DT = 1.0 / 32.0
"""Update period, s (a camera at 32 fps; a binary fraction, so times add up exactly)."""

TAU_S = 0.25
"""Time constant of the drone's lag behind its setpoint, s."""


@dataclass
class Flight:
    """What a follow produced: per update the time, the step, the true and estimated position."""

    t_s: list[float]
    steps: list[FollowStep]
    true_m: FloatArray
    estimate_m: FloatArray

    def drone_speed_m_s(self) -> FloatArray:
        """The true speed between updates, m/s."""
        return np.asarray(np.linalg.norm(np.diff(self.true_m, axis=0), axis=1) / DT)

    def crossings(self) -> list[tuple[int, float, float]]:
        """(gate id, offset m, time s) of every crossing, in order."""
        return [(c.gate.id, c.offset_m, c.t_s) for s in self.steps for c in s.gate_passed]


def fly(
    path: FlightPath,
    *,
    noise_m: float = 0.0,
    until_s: float = 120.0,
    estimate: Callable[[FloatArray, FloatArray], FloatArray | None] | None = None,
) -> Flight:
    """Follow ``path`` from its start with a first-order-lag drone until done or ``until_s``.

    The drone moves towards the setpoint with time constant TAU_S (exact discretisation,
    no feed-forward: the harder case); the follower sees the true position plus seeded
    Gaussian noise, or what ``estimate(true, setpoint)`` returns.
    """
    rng = np.random.default_rng(7)
    follower = PathFollower(path)
    p = np.array(path.start_m)
    setpoint = p.copy()
    gain = 1.0 - math.exp(-DT / TAU_S)
    times: list[float] = []
    steps: list[FollowStep] = []
    true: list[FloatArray] = []
    seen: list[FloatArray] = []
    k = 0
    while (t := k * DT) <= until_s:
        est = p + rng.normal(0.0, noise_m, 3) if estimate is None else estimate(p, setpoint)
        step = follower.update(t, est)
        times.append(t)
        steps.append(step)
        true.append(p.copy())
        seen.append(np.full(3, np.nan) if est is None else np.asarray(est))
        if step.done:
            break
        setpoint = np.asarray(step.setpoint_m)
        p = p + gain * (setpoint - p)
        k += 1
    return Flight(times, steps, np.array(true), np.array(seen))


def curve(f: Callable[[FloatArray], FloatArray], lo: float, hi: float, n: int) -> FloatArray:
    """Points f(θ) for n values of θ evenly spaced over [lo, hi], shape (n, 3)."""
    return np.asarray(f(np.linspace(lo, hi, n)), dtype=np.float64)


def straight() -> FlightPath:
    """3 m along x at 1 m height through two hoops, 150 segments."""
    points = curve(lambda u: np.c_[u, 0.0 * u, 1.0 + 0.0 * u], 0.0, 3.0, 151)
    gates = (
        Gate((1.0, 0.0, 1.0), (1.0, 0.0, 0.0), 0.1, 1),
        Gate((2.0, 0.0, 1.0), (1, 0, 0), 0.1, 2),
    )
    return FlightPath(points, gates)


def arc() -> FlightPath:
    """A climbing half-turn of 1 m radius, gates a quarter and three quarters of the way."""

    def helix(u: FloatArray) -> FloatArray:
        return np.column_stack((np.sin(u), 1.0 - np.cos(u), 1.0 + 0.4 * u / math.pi))

    def tangent(u: float) -> tuple[float, float, float]:
        return (math.cos(u), math.sin(u), 0.4 / math.pi)

    points = curve(helix, 0.0, math.pi, 300)
    gates = tuple(
        Gate(tuple(helix(np.array([u]))[0]), tangent(u), 0.08, k + 1)
        for k, u in enumerate((math.pi / 4, 3 * math.pi / 4))
    )
    return FlightPath(points, gates)


def lemniscate(u: FloatArray) -> FloatArray:
    """Gerono's figure eight, 2 m × 1 m at 1 m height; it crosses itself at the origin."""
    return np.column_stack((np.sin(u), np.sin(u) * np.cos(u), np.ones_like(u)))


def figure_eight() -> FlightPath:
    """Start at (1, 0), through the crossing, round the far lobe, through it again, back.

    A gate at the crossing for each passage (their normals are each passage's
    direction, so each passage grazes the other's plane edge-on), one on the far lobe.
    """
    points = curve(lemniscate, math.pi / 2, 5 * math.pi / 2, 800)
    r = 1.0 / math.sqrt(2.0)
    gates = (
        Gate((0.0, 0.0, 1.0), (-r, r, 0.0), 0.1, 1),
        Gate((-1.0, 0.0, 1.0), (0.0, -1.0, 0.0), 0.1, 2),
        Gate((0.0, 0.0, 1.0), (r, r, 0.0), 0.1, 3),
    )
    return FlightPath(points, gates)


PATHS = {"straight": straight, "arc": arc, "figure-8": figure_eight}


@pytest.mark.parametrize("name", sorted(PATHS))
def test_every_gate_is_crossed_near_its_centre(name: str) -> None:
    """The lagging drone crosses every gate, in order, within 2 cm of its centre."""
    path = PATHS[name]()
    flight = fly(path)
    crossings = flight.crossings()
    assert [c[0] for c in crossings] == [g.id for g in path.gates]
    assert max(offset for _, offset, _ in crossings) < 0.02
    assert not any(s.gate_missed for s in flight.steps)


@pytest.mark.parametrize("name", sorted(PATHS))
def test_speeds_stay_within_the_limits_and_slow_for_the_gates(name: str) -> None:
    """Never above speed_m_s; at the gate speed from slow_from_m before each gate."""
    path = PATHS[name]()
    fs = path.follow
    flight = fly(path)
    ref = np.array([s.speed_m_s for s in flight.steps])
    s_ref = np.array([s.reference_m for s in flight.steps])
    drone = flight.drone_speed_m_s()
    assert ref.max() <= fs.speed_m_s + 1e-12
    assert drone.max() <= fs.speed_m_s + 1e-9
    assert ref.max() > 0.9 * fs.speed_m_s or name == "straight"  # it does get going
    for s_gate in path.gate_arc_m:
        zone = (s_ref >= s_gate - fs.slow_from_m) & (s_ref <= s_gate)
        assert zone.any()
        assert ref[zone].max() <= fs.gate_speed_m_s + 1e-12
    for _, _, t in flight.crossings():
        k = round(t / DT)
        assert drone[k - 1] <= fs.gate_speed_m_s + 1e-3
    # the reference's speed changes at most accel_m_s2 (a last step onto the end aside)
    accel = np.abs(np.diff(ref[:-2])) / DT
    assert accel.max() <= fs.accel_m_s2 * 1.05


@pytest.mark.parametrize("name", sorted(PATHS))
def test_done_at_the_end_in_about_the_nominal_time(name: str) -> None:
    """The follow ends with the drone at the path's end, close to duration_s()."""
    path = PATHS[name]()
    flight = fly(path)
    last = flight.steps[-1]
    assert last.done
    assert last.reference_m == pytest.approx(path.length_m)
    assert float(np.linalg.norm(flight.true_m[-1] - path.end_m)) <= path.follow.end_tolerance_m
    assert np.count_nonzero([s.done for s in flight.steps]) == 1
    np.testing.assert_array_equal(last.velocity_m_s, np.zeros(3))
    duration = flight.t_s[-1]
    assert path.duration_s() - 0.5 <= duration <= path.duration_s() + 2.0


def test_progress_is_monotone_through_the_self_crossing() -> None:
    """On the figure eight, progress never goes back nor jumps to the other branch."""
    path = figure_eight()
    flight = fly(path, noise_m=0.003)
    progress = np.array([s.progress_m for s in flight.steps])
    assert np.all(np.diff(progress) >= 0.0)
    assert np.diff(progress).max() < 0.05  # no jump to the other passage, 3 m away
    # the estimate at each crossing projects onto its own passage
    s1, _, s3 = path.gate_arc_m
    crossings = flight.crossings()
    at = {gid: progress[round(t / DT)] for gid, _, t in crossings}
    assert at[1] == pytest.approx(s1, abs=0.05)
    assert at[3] == pytest.approx(s3, abs=0.05)
    assert max(offset for _, offset, _ in crossings) < 0.02


def test_setpoint_is_on_the_path_and_fed_forward_along_its_tangent() -> None:
    """Setpoint = the point at the reference's arc length; velocity = tangent × speed."""
    path = arc()
    flight = fly(path)
    for step in flight.steps[::10]:
        np.testing.assert_allclose(step.setpoint_m, path.point_at(step.reference_m))
        np.testing.assert_allclose(
            step.velocity_m_s, path.tangent_at(step.reference_m) * step.speed_m_s, atol=1e-12
        )
        assert not step.setpoint_m.flags.writeable
    gaps = [s.reference_m - s.progress_m for s in flight.steps]
    assert max(gaps) <= path.follow.lookahead_m + 1e-12


def test_waits_for_a_drone_that_does_not_follow() -> None:
    """A drone stuck at the start holds the reference a look-ahead ahead, at zero speed."""
    path = straight()
    stuck = np.array(path.start_m)
    flight = fly(path, until_s=5.0, estimate=lambda p, sp: stuck)
    last = flight.steps[-1]
    assert last.reference_m == pytest.approx(path.follow.lookahead_m)
    assert last.speed_m_s == 0.0
    np.testing.assert_array_equal(last.velocity_m_s, np.zeros(3))
    assert not last.done


def test_a_lost_estimate_stops_the_reference_at_the_look_ahead() -> None:
    """With no estimate the reference runs on to the look-ahead past the last one, then waits."""
    path = straight()
    follower = PathFollower(path)
    follower.update(0.0, path.start_m)
    steps = [follower.update(k * DT, None) for k in range(1, 200)]
    assert steps[-1].reference_m == pytest.approx(path.follow.lookahead_m)
    assert steps[-1].progress_m == 0.0
    assert steps[-1].speed_m_s == 0.0


def test_a_long_gap_advances_the_reference_by_one_short_step_only() -> None:
    """After a gap (the mission held the drone) the reference does not jump."""
    path = straight()
    follower = PathFollower(path)
    p = np.array(path.start_m)
    for k in range(40):
        step = follower.update(k * DT, p)
        p = np.asarray(step.setpoint_m)
    before = step.reference_m
    after = follower.update(40 * DT + 5.0, p).reference_m
    assert 0.0 < after - before <= path.follow.speed_m_s * MAX_STEP_S + 1e-12


def test_a_gate_left_behind_uncrossed_is_missed() -> None:
    """An estimate that goes round a corner gate without crossing its plane misses it."""
    xs = np.linspace(0.0, 1.0, 51)
    points = np.vstack(
        (np.c_[xs, 0 * xs, 1 + 0 * xs], np.c_[1 + 0 * xs[1:], xs[1:], 1 + 0 * xs[1:]])
    )
    path = FlightPath(points, (Gate((0.9, 0.0, 1.0), (1.0, 0.0, 0.0), 0.1, 7),))

    def cut_corner(p: FloatArray, sp: FloatArray) -> FloatArray:
        return np.array([min(sp[0], 0.85), sp[1] + (0.3 if sp[0] >= 0.85 else 0.0), 1.0])

    flight = fly(path, until_s=30.0, estimate=cut_corner)
    missed = [g.id for s in flight.steps for g in s.gate_missed]
    assert missed == [7]
    assert not flight.crossings()


def test_a_gate_left_at_the_end_is_missed_when_done() -> None:
    """Reaching the end with a gate unresolved reports it missed then."""
    points = curve(lambda u: np.c_[u, 0.0 * u, 1.0 + 0.0 * u], 0.0, 1.0, 51)
    path = FlightPath(points, (Gate((0.97, 0.0, 1.0), (1.0, 0.0, 0.0), 0.1, 4),))
    follower = PathFollower(path)
    end = np.array(path.end_m)
    near = end - [0.05, 0.0, 0.0]  # never past the gate's plane
    k = 0
    while not (step := follower.update(k * DT, near)).done:
        assert k < 1000
        k += 1
    assert [g.id for g in step.gate_missed] == [4]
    assert follower.missed == (path.gates[0],)
    assert follower.next_gate is None
    assert np.linalg.norm(near - end) <= path.follow.end_tolerance_m


def test_path_geometry() -> None:
    """Arc lengths, points, tangents, projection windows, shifting and equality."""
    path = straight()
    assert path.length_m == pytest.approx(3.0)
    assert path.gate_arc_m == pytest.approx((1.0, 2.0))
    np.testing.assert_allclose(path.point_at(1.234), [1.234, 0.0, 1.0])
    np.testing.assert_allclose(path.point_at(-1.0), path.start_m)
    np.testing.assert_allclose(path.point_at(9.0), path.end_m)
    np.testing.assert_allclose(path.tangent_at(2.0), [1.0, 0.0, 0.0])
    assert path.project((1.5, 0.2, 1.0), 0.0, 3.0) == pytest.approx((1.5, 0.2))
    assert path.project((1.5, 0.2, 1.0), 0.0, 1.0)[0] == pytest.approx(1.0)
    assert not path.points_m.flags.writeable
    moved = path.shifted(0.5, -0.5, 0.25)
    np.testing.assert_allclose(moved.points_m - path.points_m, [[0.5, -0.5, 0.25]] * 151)
    assert moved.gates[0].centre_m == (1.5, -0.5, 1.25)
    assert moved.gate_arc_m == pytest.approx(path.gate_arc_m)
    assert straight() == path
    assert hash(straight()) == hash(path)
    assert moved != path


def test_projection_window_picks_the_passage() -> None:
    """The crossing of the figure eight projects onto whichever passage the window holds."""
    path = figure_eight()
    s1, _, s3 = path.gate_arc_m
    assert s3 - s1 > 2.5
    assert path.project((0.0, 0.0, 1.0), 0.0, s1 + 0.2)[0] == pytest.approx(s1, abs=1e-6)
    assert path.project((0.0, 0.0, 1.0), s1 + 0.5, path.length_m)[0] == pytest.approx(s3, abs=1e-6)


def test_smooth_tangent_across_vertices() -> None:
    """At a vertex the tangent is the mean of the two segments' directions."""
    path = FlightPath(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0]]))
    r = 1.0 / math.sqrt(2.0)
    np.testing.assert_allclose(path.tangent_at(1.0), [r, r, 0.0])
    np.testing.assert_allclose(path.tangent_at(0.0), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(path.tangent_at(2.0), [0.0, 1.0, 0.0])


def test_duration_of_a_plain_path() -> None:
    """No gates: speed up at accel, cruise, slow down: L / v + v / a."""
    points = curve(lambda u: np.c_[u, 0.0 * u, 1.0 + 0.0 * u], 0.0, 4.0, 201)
    fs = FollowSpec()
    path = FlightPath(points, (), fs)
    expected = 4.0 / fs.speed_m_s + fs.speed_m_s / fs.accel_m_s2
    assert path.duration_s() == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_m_s": 0.0}, "speed_m_s must be > 0"),
        ({"speed_m_s": math.nan}, "speed_m_s must be > 0"),
        ({"gate_speed_m_s": -0.1}, "gate_speed_m_s must be > 0"),
        ({"lookahead_m": 0.0}, "lookahead_m must be > 0"),
        ({"slow_from_m": -1.0}, "slow_from_m must be >= 0"),
        ({"accel_m_s2": math.inf}, "accel_m_s2 must be > 0"),
        ({"end_tolerance_m": 0.0}, "end_tolerance_m must be > 0"),
        ({"gate_speed_m_s": 0.6}, r"gate_speed_m_s \(0.6\) must not exceed speed_m_s"),
        ({"gate_lookahead_m": 0.3}, "gate_lookahead_m .* must not exceed lookahead_m"),
    ],
)
def test_bad_follow_specs_raise(kwargs: dict[str, float], message: str) -> None:
    """FollowSpec names the bad field."""
    with pytest.raises(ValueError, match=message):
        FollowSpec(**kwargs)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (((0.0, 0.0), (1.0, 0.0, 0.0), 0.1, 1), "centre_m must be 3 finite numbers"),
        (((0.0, 0.0, math.nan), (1.0, 0.0, 0.0), 0.1, 1), "centre_m must be 3 finite"),
        (((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.1, 1), "normal must not be zero"),
        (((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), 0.0, 1), "radius_m must be > 0"),
        (((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), 0.1, True), "id must be an integer"),
    ],
)
def test_bad_gates_raise(args: tuple[object, ...], message: str) -> None:
    """Gate names the bad field; its normal is normalised."""
    with pytest.raises(ValueError, match=message):
        Gate(*args)  # type: ignore[arg-type]
    assert Gate((0.0, 0.0, 1.0), (0.0, 3.0, 4.0), 0.1, 1).normal == (0.0, 0.6, 0.8)


LINE = np.c_[np.linspace(0.0, 3.0, 31), np.zeros(31), np.ones(31)]


@pytest.mark.parametrize(
    ("points", "gates", "message"),
    [
        (LINE[:, :2], (), r"shape \(N, 3\) with N >= 2"),
        (LINE[:1], (), r"shape \(N, 3\) with N >= 2"),
        (np.where(LINE == 3.0, np.nan, LINE), (), "finite"),
        (LINE - [0.0, 0.0, 1.0], (), r"points_m\.0: z must be above the floor"),
        (np.vstack((LINE[:3], LINE[2:])), (), r"points_m\.2 and points_m\.3 coincide"),
        (LINE, (Gate((5.0, 0.0, 1.0), (1, 0, 0), 0.1, 3),), r"gates\.0 \(id 3\): .*never"),
        (
            LINE,
            (Gate((1.0, 0.15, 1.0), (1, 0, 0), 0.1, 3),),
            r"gates\.0 \(id 3\): the path passes 15\.0 cm from the centre, outside",
        ),
        (
            LINE,
            (Gate((2.0, 0.0, 1.0), (1, 0, 0), 0.1, 1), Gate((1.0, 0.0, 1.0), (1, 0, 0), 0.1, 2)),
            r"gates\.1 \(id 2\): the path never crosses .* after the previous gate",
        ),
        (LINE, (Gate((1.0, 0.0, 1.0), (1, 0, 1.9), 0.1, 5),), r"gates\.0 \(id 5\): .*60°"),
    ],
)
def test_bad_paths_raise(points: FloatArray, gates: tuple[Gate, ...], message: str) -> None:
    """FlightPath checks its points and that it passes through every gate, in order."""
    with pytest.raises(ValueError, match=message):
        FlightPath(points, gates)


def test_time_must_not_go_backwards() -> None:
    """The follower keeps no clock but refuses time running backwards or a bad position."""
    follower = PathFollower(straight())
    follower.update(1.0, (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="backwards"):
        follower.update(0.5, (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        follower.update(1.5, (0.0, 0.0))
