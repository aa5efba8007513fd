"""The safety supervisor: hold on short marker loss, land (latched) on everything worse."""

from __future__ import annotations

import math

import pytest

from navlab.missions import SafetyConfig, SafetyMonitor, SafetyStatus, Verdict

HOME = (0.0, 0.0, 1.0)


def check(
    monitor: SafetyMonitor,
    t_s: float,
    *,
    since_camera_s: float = 0.0,
    position_m: tuple[float, float, float] | None = HOME,
    battery_v: float | None = 4.0,
    link_ok: bool = True,
) -> SafetyStatus:
    return monitor.check(
        t_s,
        since_camera_s=since_camera_s,
        position_m=position_m,
        battery_v=battery_v,
        link_ok=link_ok,
    )


def test_all_well_is_ok() -> None:
    """A seen drone inside the arena on a good battery is OK, with no reason."""
    assert check(SafetyMonitor(SafetyConfig()), 0.0) == SafetyStatus(Verdict.OK, None)


def test_short_loss_holds_and_recovers() -> None:
    """A 1 s occlusion gives HOLD while it lasts and OK when the marker is back."""
    monitor = SafetyMonitor(SafetyConfig())
    assert check(monitor, 0.1, since_camera_s=0.1).verdict is Verdict.OK
    held = check(monitor, 0.5, since_camera_s=0.5)
    assert held == SafetyStatus(Verdict.HOLD, "marker lost for 0.5 s")
    assert check(monitor, 1.0, since_camera_s=1.0).verdict is Verdict.HOLD
    assert check(monitor, 1.1, since_camera_s=0.0).verdict is Verdict.OK
    assert monitor.latched is None


def test_long_loss_lands_and_latches() -> None:
    """Lost beyond lost_land_s lands, and the marker coming back does not undo it."""
    monitor = SafetyMonitor(SafetyConfig())
    assert check(monitor, 2.5, since_camera_s=2.5).verdict is Verdict.HOLD
    landed = check(monitor, 2.6, since_camera_s=2.6)
    assert landed == SafetyStatus(Verdict.LAND, "marker lost for 2.6 s")
    assert check(monitor, 5.0, since_camera_s=0.0) == landed
    assert monitor.latched == landed


def test_never_seen_lands() -> None:
    """since_camera_s = inf (never seen) in flight lands with a plain reason."""
    status = check(SafetyMonitor(SafetyConfig()), 0.0, since_camera_s=math.inf)
    assert status == SafetyStatus(Verdict.LAND, "marker not seen")


def test_no_position_counts_as_lost_even_with_fresh_camera_time() -> None:
    """Without a position the drone holds at once and lands after lost_land_s."""
    monitor = SafetyMonitor(SafetyConfig())
    nan = (math.nan, 0.0, 1.0)
    assert check(monitor, 10.0, position_m=None).reason == "no position estimate"
    assert check(monitor, 11.0, position_m=nan).verdict is Verdict.HOLD
    status = check(monitor, 12.6, position_m=None)
    assert status == SafetyStatus(Verdict.LAND, "marker lost for 2.6 s")


@pytest.mark.parametrize(
    ("position", "reason"),
    [
        ((2.31, 0.0, 1.0), "outside the arena: x=2.31 m"),
        ((-2.01, 0.0, 1.0), "outside the arena: x=-2.01 m"),
        ((0.0, 1.7, 1.0), "outside the arena: y=1.70 m"),
        ((0.0, 0.0, 2.6), "outside the arena: z=2.60 m"),
        ((0.0, 0.0, -0.3), "outside the arena: z=-0.30 m"),
    ],
)
def test_outside_the_arena_lands(position: tuple[float, float, float], reason: str) -> None:
    """A position outside the box on any axis, either side, lands and says where."""
    monitor = SafetyMonitor(SafetyConfig())
    assert check(monitor, 0.0, position_m=position) == SafetyStatus(Verdict.LAND, reason)
    assert check(monitor, 1.0).verdict is Verdict.LAND


def test_edge_of_the_arena_is_inside() -> None:
    """The box's faces belong to the arena."""
    assert check(SafetyMonitor(SafetyConfig()), 0.0, position_m=(2.0, -1.6, 2.5)).verdict is (
        Verdict.OK
    )


def test_battery_sag_is_debounced() -> None:
    """A dip shorter than battery_debounce_s is ignored; a sustained low lands."""
    monitor = SafetyMonitor(SafetyConfig(battery_low_v=3.3, battery_debounce_s=1.0))
    for t, v in [(0.0, 3.2), (0.5, 3.25), (0.9, 3.2), (1.0, 3.6), (1.5, 3.2), (2.4, 3.2)]:
        assert check(monitor, t, battery_v=v).verdict is Verdict.OK, t
    assert check(monitor, 2.5, battery_v=3.21) == SafetyStatus(Verdict.LAND, "battery low: 3.21 V")
    assert check(monitor, 3.0, battery_v=4.1).verdict is Verdict.LAND


def test_missing_battery_readings_neither_start_nor_reset_the_timer() -> None:
    """battery_v=None between low readings keeps the low-battery timer running."""
    monitor = SafetyMonitor(SafetyConfig(battery_debounce_s=1.0))
    assert check(monitor, 0.0, battery_v=None).verdict is Verdict.OK
    assert check(monitor, 0.2, battery_v=3.1).verdict is Verdict.OK
    assert check(monitor, 0.8, battery_v=None).verdict is Verdict.OK
    assert check(monitor, 1.2, battery_v=3.1).verdict is Verdict.LAND


def test_link_loss_lands_first() -> None:
    """A lost link lands at once and takes precedence over other reasons."""
    monitor = SafetyMonitor(SafetyConfig())
    status = check(monitor, 0.0, link_ok=False, position_m=(3.0, 0.0, 1.0))
    assert status == SafetyStatus(Verdict.LAND, "command link lost")


def test_preflight() -> None:
    """Preflight waits for the marker, refuses outside the arena or on a low battery."""
    monitor = SafetyMonitor(SafetyConfig())
    seen = {"since_camera_s": 0.0, "position_m": (0.0, 0.0, 0.02), "battery_v": 4.1}
    assert monitor.preflight(**seen).verdict is Verdict.OK  # type: ignore[arg-type]
    status = monitor.preflight(since_camera_s=math.inf, position_m=None, battery_v=4.1)
    assert status == SafetyStatus(Verdict.HOLD, "marker not seen")
    status = monitor.preflight(since_camera_s=0.0, position_m=(0.0, 0.0, 0.0), link_ok=False)
    assert status.verdict is Verdict.HOLD
    status = monitor.preflight(since_camera_s=0.0, position_m=(2.5, 0.0, 0.0))
    assert status == SafetyStatus(Verdict.LAND, "outside the arena: x=2.50 m")
    status = monitor.preflight(since_camera_s=0.0, position_m=(0.0, 0.0, 0.0), battery_v=3.2)
    assert status == SafetyStatus(Verdict.LAND, "battery low: 3.20 V")
    assert monitor.latched is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lost_hold_s": -0.1}, "lost_hold_s"),
        ({"lost_land_s": 0.1, "lost_hold_s": 0.2}, "lost_land_s"),
        ({"bounds_min_m": (0.0, 0.0, 0.0), "bounds_max_m": (1.0, 0.0, 1.0)}, "bounds on y"),
        ({"bounds_min_m": (0.0, 0.0)}, "3 numbers"),
        ({"battery_debounce_s": -1.0}, "battery_debounce_s"),
    ],
)
def test_bad_config_raises(kwargs: dict[str, object], message: str) -> None:
    """SafetyConfig names the bad threshold."""
    with pytest.raises(ValueError, match=message):
        SafetyConfig(**kwargs)  # type: ignore[arg-type]


def test_position_shape_is_checked() -> None:
    """A position that is not 3 numbers is a ValueError."""
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        SafetyMonitor(SafetyConfig()).check(0.0, since_camera_s=0.0, position_m=(1.0, 2.0))


def test_slow_link_lands_after_its_debounce_and_blocks_take_off() -> None:
    """One-way latency above the limit for 2 s (net) lands; dips do not reset the timer."""
    mon = SafetyMonitor(SafetyConfig())
    here = (0.0, 0.0, 1.0)
    t = 0.0
    for k in range(30):  # 1.5 s above, with every 4th reading a dip below the limit
        latency = 0.05 if k % 4 == 3 else 0.16
        assert mon.check(
            t, since_camera_s=0.0, position_m=here, link_latency_s=latency
        ).verdict in (Verdict.OK,)
        t += 0.05
    status = SafetyStatus(Verdict.OK)
    while status.verdict is Verdict.OK and t < 10.0:
        status = mon.check(t, since_camera_s=0.0, position_m=here, link_latency_s=0.16)
        t += 0.05
    assert status == SafetyStatus(Verdict.LAND, "command link too slow: 160 ms one way")
    assert 2.0 < t < 3.2
    pre = SafetyMonitor(SafetyConfig()).preflight(
        since_camera_s=0.0, position_m=(0.0, 0.0, 0.0), link_latency_s=0.2
    )
    assert pre == SafetyStatus(Verdict.HOLD, "command link too slow: 200 ms one way")
    quiet = SafetyMonitor(SafetyConfig())
    for k in range(100):
        assert quiet.check(0.05 * k, since_camera_s=0.0, position_m=here, link_latency_s=0.08) == (
            SafetyStatus(Verdict.OK)
        )
