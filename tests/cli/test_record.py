"""Recording, replay and report on the command line: the contract and its errors."""

from __future__ import annotations

import json
import socket
from collections.abc import Callable
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tests.conftest import Ran

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def hover(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    """``navlab demo hover --seconds 2 --record run.mcap --json``."""
    from navlab.cli import main

    root = tmp_path_factory.mktemp("cli")
    path = root / "run.mcap"
    out = root / "out"
    with pytest.raises(SystemExit) as exc:
        main(["demo", "hover", "--seconds", "2", "--record", str(path), "--out", str(out),
              "--json"])  # fmt: skip
    assert exc.value.code in (0, None)
    return path, json.loads((out / "metrics.json").read_text())["hover"]


def test_demo_hover_records_every_frame_and_the_rc_stream(
    hover: tuple[Path, dict[str, object]],
) -> None:
    path, result = hover
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert summary.statistics is not None
    by_topic = {c.topic: c for c in summary.channels.values()}
    counts = {summary.channels[k].topic: n
              for k, n in summary.statistics.channel_message_counts.items()}  # fmt: skip
    schema = {t: summary.schemas[c.schema_id].name for t, c in by_topic.items()}
    assert schema["/camera/image"] == "foxglove.CompressedImage"
    assert schema["/scene"] == "foxglove.SceneUpdate"
    assert schema["/drone0/pose"] == "foxglove.PoseInFrame"
    assert by_topic["/drone0/state"].message_encoding == "json"
    frames = result["frames"]
    assert counts["/camera/image"] == frames
    assert counts["/drone0/state"] == frames
    assert "/camera/raw" not in counts  # raw frames only with --record-frames
    seconds = result["seconds"]
    assert isinstance(seconds, float)
    assert counts["/drone0/rc"] == pytest.approx(45.0 * seconds, rel=0.05)


def test_replay_and_report_of_the_demo_s_recording(
    hover: tuple[Path, dict[str, object]], navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    path, result = hover
    ran = navlab_main("replay", str(path), "--json")
    assert ran.code == 0, ran.err
    replayed = json.loads(ran.out)
    assert replayed["frames"] == result["frames"]
    assert replayed["differences"] == 0
    assert replayed["loc_err_mean_m"] == pytest.approx(result["loc_err_mean_m"], abs=2e-3)
    ran = navlab_main("report", str(path), "--out", str(tmp_path), "--json")
    assert ran.code == 0, ran.err
    report = json.loads(ran.out)
    assert report["hold_rms_xy_m"][0] == pytest.approx(result["hold_rms_xy_m"], abs=1e-4)
    assert (tmp_path / "hold.png").is_file()


def _one_error(ran: Ran) -> str:
    assert ran.code == 2, (ran.code, ran.err)
    lines = [ln for ln in ran.err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, ran.err
    assert "Traceback" not in ran.err
    return lines[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("demo", "hover", "--record-frames"), "--record-frames: only with --record FILE"),
        (("demo", "link", "--record", "x.mcap"), "--record: one flight at a time"),
        (("demo", "hover", "--live", "port"), "--live: expected [HOST:]PORT"),
        (("demo", "hover", "--live", "70000"), "--live: port 70000 is not within 0..65535"),
        (("demo", "hover", "--record", "x.mcap", "--record-format", "bag"),
         "--record-format must be mcap or ros2"),
        (("fly", str(EXAMPLES / "sim.yaml"), "--sim", "--no-record", "--record", "x.mcap"),
         "--no-record: not with --record"),
        (("replay", "README.md"), "not an MCAP recording"),
        (("replay", "missing.mcap"), "no such recording"),
        (("report", "missing.mcap"), "no such recording"),
        (("replay", "missing.mcap", "--estimator", "x"), "--estimator: expected FIELD=VALUE"),
    ],
)  # fmt: skip
def test_bad_input_is_one_message_and_exit_2(
    navlab_main: Callable[..., Ran], args: tuple[str, ...], message: str
) -> None:
    assert message in _one_error(navlab_main(*args))


def test_a_live_port_in_use_is_one_message_and_exit_2(
    navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        line = _one_error(navlab_main("demo", "hover", "--live", str(port), "--out", str(tmp_path)))
    assert f"--live 127.0.0.1:{port}: cannot serve there" in line


def test_without_the_viz_extra_recording_and_replay_name_the_extra(
    navlab_main: Callable[..., Ran], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from navlab.apps import record

    monkeypatch.setattr(record, "viz_available", lambda: False)
    hint = 'pip install "navlab[viz]"'
    assert hint in _one_error(navlab_main("demo", "hover", "--record", str(tmp_path / "r.mcap")))
    assert hint in _one_error(navlab_main("replay", str(tmp_path / "r.mcap")))
    assert hint in _one_error(navlab_main("report", str(tmp_path / "r.mcap")))


def test_a_truncated_recording_that_holds_nothing_is_one_message_and_exit_2(
    hover: tuple[Path, dict[str, object]], navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(hover[0].read_bytes()[:40])  # the magic and part of the header
    assert "not a navlab recording" in _one_error(navlab_main("replay", str(cut)))
    assert "not a navlab recording" in _one_error(navlab_main("report", str(cut)))


def test_fly_without_the_viz_extra_flies_unrecorded_and_says_so(
    navlab_main: Callable[..., Ran], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from navlab.apps import record

    monkeypatch.setattr(record, "viz_available", lambda: False)
    ran = navlab_main("fly", str(EXAMPLES / "sim.yaml"), "--sim", "--max-seconds", "2",
                      "--out", str(tmp_path), "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    assert 'not recording: the recording needs pip install "navlab[viz]"' in ran.err
    assert json.loads(ran.out)["recording"] is None
    assert list(tmp_path.iterdir()) == []
