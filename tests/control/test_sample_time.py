"""Tests of the paper's loop sample-time budget."""

from __future__ import annotations

import math

import pytest

from navlab.control import SampleTime, sample_time_s


def test_sample_time_adds_frame_pid_and_buffer() -> None:
    """T = 1/fps + t_pid + t_buffer."""
    assert sample_time_s(30.0, 0.002, 0.01) == pytest.approx(1 / 30 + 0.012)
    assert sample_time_s(10.0, 0.0) == pytest.approx(0.1)


def test_sample_time_value_matches_function_and_serialises() -> None:
    """SampleTime.from_fps holds the same total; to_json gives its fields."""
    st = SampleTime.from_fps(60.0, 0.001, 0.004)
    assert st.total_s == pytest.approx(sample_time_s(60.0, 0.001, 0.004))
    assert st.to_json() == {
        "fps": 60.0,
        "frame_s": st.frame_s,
        "pid_s": 0.001,
        "buffer_s": 0.004,
        "total_s": st.total_s,
    }


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.0, 0.0, 0.0), "fps"),
        ((math.inf, 0.0, 0.0), "fps"),
        ((30.0, -0.001, 0.0), "pid_time_s"),
        ((30.0, 0.0, math.nan), "buffer_s"),
    ],
)
def test_sample_time_validation(args: tuple[float, float, float], match: str) -> None:
    """Bad arguments raise ValueError naming the argument."""
    with pytest.raises(ValueError, match=match):
        sample_time_s(*args)


def test_inconsistent_sample_time_is_rejected() -> None:
    """Fields that do not add up raise ValueError naming the field."""
    with pytest.raises(ValueError, match="total_s"):
        SampleTime(30.0, 1 / 30, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="frame_s"):
        SampleTime(30.0, 0.1, 0.0, 0.0, 0.1)
