"""``navlab replay``: the recorded inputs through the loop again give the recorded outputs."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import Writer

from navlab.apps.replay import replay
from navlab.errors import InputError
from navlab.runtime.flight import FlightLog
from tests.recordings import record_hover


@pytest.fixture(scope="module")
def with_frames(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, FlightLog]:
    path = tmp_path_factory.mktemp("replay") / "frames.mcap"
    log, _ = record_hover(path, frames=True, max_seconds=3.5)  # raw frames: keep the file small
    return path, log


@pytest.fixture(scope="module")
def without_frames(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("replay") / "plain.mcap"
    record_hover(path, frames=False)
    return path


def test_replaying_the_frames_gives_zero_differences(with_frames: tuple[Path, FlightLog]) -> None:
    path, log = with_frames
    r = replay(path)
    assert r.source == "frames"
    assert r.frames == r.steps == len(log.t_s)
    assert r.differences == 0, r.first_difference
    assert r.differences_by_stage == {"detect": 0, "estimate": 0, "control": 0}
    assert r.complete
    assert r.loc_err_mean_m is not None
    assert r.loc_err_mean_m == r.recorded_loc_err_mean_m
    assert r.loc_err_mean_m < 0.02
    assert set(r.to_json()) >= {"frames", "differences", "loc_err_mean_m"}


def test_without_frames_the_recorded_detections_are_replayed(without_frames: Path) -> None:
    r = replay(without_frames)
    assert r.source == "detections"
    assert r.differences == 0, r.first_difference


def test_another_filter_tuning_changes_the_estimates_and_reports_its_error(
    without_frames: Path,
) -> None:
    r = replay(without_frames, estimator={"range_sigma_scale": "20", "use_altitude": "false"})
    assert r.settings == {"estimator": {"range_sigma_scale": 20.0, "use_altitude": False}}
    assert r.differences_by_stage["estimate"] > 0
    assert r.differences_by_stage["detect"] == 0
    assert r.loc_err_mean_m is not None
    assert r.recorded_loc_err_mean_m is not None
    assert r.loc_err_mean_m != r.recorded_loc_err_mean_m


def test_another_detector_threshold_changes_the_detections(
    with_frames: tuple[Path, FlightLog],
) -> None:
    r = replay(with_frames[0], detector={"min_contrast_dn": "250"})  # sees no marker
    assert r.settings == {"detector": {"min_contrast_dn": 250.0}}
    assert r.differences_by_stage["detect"] > 0.9 * r.frames


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"estimator": {"no_such_field": "1"}}, "estimator: no setting 'no_such_field'"),
        ({"estimator": {"use_altitude": "maybe"}}, "estimator.use_altitude: 'maybe' is not"),
        ({"detector": {"min_contrast_dn": "-5"}}, "detector:"),
    ],
)
def test_a_bad_setting_is_one_clear_error(
    without_frames: Path, kwargs: dict[str, dict[str, str]], message: str
) -> None:
    with pytest.raises(InputError, match=message):
        replay(without_frames, **kwargs)  # type: ignore[arg-type]


def test_a_recording_cut_short_is_replayed_as_far_as_it_goes(
    without_frames: Path, tmp_path: Path
) -> None:
    data = without_frames.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    whole = replay(without_frames)
    r = replay(cut)
    assert not r.complete
    assert 0 < r.steps < whole.steps
    assert r.differences == 0


def test_a_foreign_mcap_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        schema = w.register_schema("x", "jsonschema", b"{}")
        channel = w.register_channel("/x", "json", schema)
        w.add_message(channel, log_time=1, data=b"{}", publish_time=1)
        w.finish()  # type: ignore[no-untyped-call]
    with pytest.raises(InputError, match="not a navlab recording"):
        replay(path)


def test_a_file_that_is_not_mcap_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("hello, I am not a recording\n")
    with pytest.raises(InputError, match="not an MCAP recording"):
        replay(path)
    with pytest.raises(InputError, match="no such recording"):
        replay(tmp_path / "missing.mcap")
