"""navlab's values survive the recording's JSON exactly, and foreign tags are refused."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navlab.apps.flight_demo import paper_arena
from navlab.missions import MissionEvent, MissionSpec
from navlab.missions.runner import EventKind, Phase
from navlab.msp import RcCommand
from navlab.runtime.flight import flight_config
from navlab.vision.detection import MarkerDetection
from navlab.viz.codec import CodecError, from_json, to_json


def _round_trip(value: object) -> object:
    return from_json(json.loads(json.dumps(to_json(value), allow_nan=False)))


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_every_double_survives_bit_for_bit(x: float) -> None:
    back = _round_trip(x)
    assert isinstance(back, float)
    if math.isnan(x):
        assert math.isnan(back)
    else:
        assert struct.pack("<d", back) == struct.pack("<d", x)


def test_arrays_keep_dtype_shape_and_non_finite_values() -> None:
    a = np.array([[1.5, np.nan], [np.inf, -np.inf]])
    back = _round_trip(a)
    assert isinstance(back, np.ndarray)
    assert back.dtype == a.dtype
    assert back.shape == (2, 2)
    np.testing.assert_array_equal(back, a)
    ints = np.arange(6, dtype=np.int32).reshape(3, 2)
    np.testing.assert_array_equal(_round_trip(ints), ints)
    assert _round_trip(ints).dtype == np.int32  # type: ignore[attr-defined]


def test_dataclasses_named_tuples_enums_and_bytes_come_back_equal() -> None:
    det = MarkerDetection((10.5, 20.25), (5.0, 4.5), 0.1, (2.0, 1.8), (10.4, 20.3), 80, 12, 96,
                          0.99, 0.01, id=None, yaw_rad=None, tracked=True)  # fmt: skip
    assert _round_trip(det) == det
    assert type(_round_trip(det)) is MarkerDetection
    event = MissionEvent(1.25, EventKind.REACHED, "waypoint 0")
    assert _round_trip(event) == event
    assert _round_trip(Phase.FLY) is Phase.FLY
    assert _round_trip(RcCommand(roll=1400, throttle=1600)) == RcCommand(roll=1400, throttle=1600)
    assert _round_trip(b"\x00\xff$M<") == b"\x00\xff$M<"
    assert _round_trip({1: "a", (2, 3): "b"}) == {1: "a", (2, 3): "b"}


def test_a_flight_configuration_and_its_missions_are_rebuilt_equal() -> None:
    cfg = flight_config(paper_arena())
    assert _round_trip(cfg) == cfg
    missions = (MissionSpec.hover((0.0, 0.0, 1.0), seconds=3.0), MissionSpec.paper_steps())
    back = _round_trip(missions)
    assert back == missions


@pytest.mark.parametrize(
    "data",
    [
        {"$dc": "os:system"},  # not navlab
        {"$dc": "subprocess:Popen", "args": ["true"]},
        {"$nt": "navlab.missions:MissionSpec"},  # a dataclass, not a named tuple
        {"$dc": "navlab.viz.codec:to_json"},  # not a type
        {"$enum": "navlab.missions.runner:MissionEvent", "v": 1},  # not an enum
        {"$dc": "navlab.missions:NoSuchThing"},
        {"$dc": "navlab.msp:RcCommand", "roll": "fast"},  # does not fit the type
        {"$b": "not base64!"},
    ],
)
def test_foreign_or_malformed_tags_are_refused(data: object) -> None:
    with pytest.raises(CodecError):
        from_json(data)


def test_a_value_of_an_unknown_type_is_refused() -> None:
    with pytest.raises(CodecError, match="cannot record a function"):
        to_json(lambda: None)
