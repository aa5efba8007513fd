"""``navlab replay``: run a recorded flight's loop again and compare it with the recording.

The recording holds every step's inputs (the frame or, without raw frames, its
detections; each drone's telemetry; the time; the aborts and link latencies applied
around it), the loop's configuration and the missions (see
:mod:`navlab.runtime.publish`). Replaying feeds the same inputs in the same order to a new
:class:`~navlab.runtime.pipeline.Pipeline` and compares each step's outputs, stage by
stage, with what was recorded:

- ``detect``: the markers found (only when raw frames were recorded);
- ``estimate``: identities, each drone's filter state, the platform's;
- ``control``: setpoints, phases, commands, events.

With the recorded settings every stage is deterministic, so a replay of an unchanged
navlab finds 0 differences. With other settings (``detector`` or ``estimator`` fields
changed) it shows what the change does on real data: the differences, and against the
simulator's truth (when it was recorded) the localization error before and after.
The loop is replayed open: the recorded telemetry stands, so a changed setting changes
the commands but not what the drone did.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from navlab.errors import InputError
from navlab.missions import Action, MissionSpec
from navlab.runtime.observe import Step
from navlab.runtime.pipeline import FlightConfig, FrameResult, Pipeline
from navlab.runtime.publish import FlightPublisher, PublishOptions, outputs_record
from navlab.vision.sources import Frame
from navlab.vision.whycon import WhyconConfig
from navlab.viz.codec import CodecError, from_json
from navlab.viz.recording import read_recording

__all__ = ["STAGES", "ReplayResult", "replay"]

STAGES = ("detect", "estimate", "control")
"""The stages replay compares, in pipeline order."""


@dataclass(frozen=True, slots=True)
class ReplayResult:
    """What a replay found.

    Attributes
    ----------
    frames : int
        Steps replayed that had a frame.
    steps : int
        Every step replayed (frames and steps without one).
    source : {"frames", "detections"}
        What the replay started from: the raw frames (the detector runs again) or,
        without them, the recorded detections.
    differences : int
        Steps whose outputs differ from the recording in any stage.
    differences_by_stage : dict of str to int
        Steps that differ, per stage of :data:`STAGES`.
    first_difference : dict or None
        The first step that differs: its ``seq``, ``t_s`` and stages.
    loc_err_mean_m : float or None
        Mean 3D distance of the replayed estimates from the recorded truth on the
        steps the recorded flight was under position control, m (None: no truth).
    recorded_loc_err_mean_m : float or None
        The same for the recorded estimates, m.
    complete : bool
        The recording ended properly (False: cut short; what was there was replayed).
    settings : dict of str to dict
        The settings changed for this replay (``detector``, ``estimator``).
    """

    frames: int
    steps: int
    source: str
    differences: int
    differences_by_stage: dict[str, int]
    first_difference: dict[str, Any] | None
    loc_err_mean_m: float | None
    recorded_loc_err_mean_m: float | None
    complete: bool
    settings: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object."""
        return {
            "frames": self.frames,
            "steps": self.steps,
            "source": self.source,
            "differences": self.differences,
            "differences_by_stage": dict(self.differences_by_stage),
            "first_difference": self.first_difference,
            "loc_err_mean_m": _round(self.loc_err_mean_m),
            "recorded_loc_err_mean_m": _round(self.recorded_loc_err_mean_m),
            "complete": self.complete,
            "settings": self.settings,
        }


def _round(x: float | None) -> float | None:
    return None if x is None else round(x, 6)


def _coerce(cls_name: str, hints: Mapping[str, Any], key: str, text: str) -> Any:
    """``text`` as the type of field ``key`` (bool, int, float or str)."""
    if key not in hints:
        raise InputError(f"{cls_name}: no setting {key!r} (known: {', '.join(sorted(hints))})")
    hint = hints[key]
    kinds = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    for kind in kinds:
        try:
            if kind is bool:
                if text.lower() in ("true", "1", "yes", "on"):
                    return True
                if text.lower() in ("false", "0", "no", "off"):
                    return False
                continue
            if kind in (int, float, str):
                return kind(text)
        except ValueError:
            continue
    raise InputError(f"{cls_name}.{key}: {text!r} is not a {hint}")


def _changed(obj: Any, changes: Mapping[str, str], what: str) -> tuple[Any, dict[str, Any]]:
    """``obj`` (a frozen dataclass) with ``changes`` (field → text) applied."""
    if not changes:
        return obj, {}
    hints = typing.get_type_hints(type(obj))
    init = {f.name for f in dataclasses.fields(obj) if f.init}
    values = {k: _coerce(what, {h: hints[h] for h in init}, k, v) for k, v in changes.items()}
    try:
        return dataclasses.replace(obj, **values), values
    except ValueError as err:
        raise InputError(f"{what}: {err}") from None


def _flying_error(
    states: list[np.ndarray], truth: list[np.ndarray], flying: list[np.ndarray]
) -> float | None:
    if not truth:
        return None
    est, tru, fly = np.asarray(states), np.asarray(truth), np.asarray(flying, dtype=bool)
    err = np.linalg.norm(est - tru, axis=2)[fly]
    return float(np.mean(err)) if err.size else None


def replay(
    path: str | Path,
    *,
    detector: Mapping[str, str] | None = None,
    estimator: Mapping[str, str] | None = None,
    live: tuple[str, int] | None = None,
    progress: Callable[[float], None] | None = None,
    on_live: Callable[[int], None] | None = None,
) -> ReplayResult:
    """Replay a recording; see the module's notes.

    Parameters
    ----------
    path : str or Path
        The MCAP file.
    detector, estimator : mapping of str to str, optional
        Settings to change for the replay: :class:`~navlab.vision.whycon.WhyconConfig`
        and :class:`~navlab.estimate.EstimatorConfig` fields, values as text.
    live : (host, port), optional
        Serve the replay as a live Foxglove view, paced at the recording's speed.
    progress : callable, optional
        Called with the fraction done.
    on_live : callable, optional
        Called with the live server's port once it serves.

    Raises
    ------
    InputError
        Not a navlab recording, no steps in it, or an unknown setting.
    """
    rec = read_recording(path)
    cfg = rec.attachment("flight_config.json")
    missions = rec.attachment("missions.json")
    if not isinstance(cfg, FlightConfig) or not all(isinstance(m, MissionSpec) for m in missions):
        raise InputError(f"{rec.path}: its flight_config.json or missions.json is not a flight's")
    settings: dict[str, dict[str, Any]] = {}
    cfg_estimator, changed = _changed(cfg.estimator, estimator or {}, "estimator")
    if changed:
        settings["estimator"] = changed
        cfg = dataclasses.replace(cfg, estimator=cfg_estimator)
    whycon = WhyconConfig(outer_m=cfg.marker_outer_m, inner_m=cfg.marker_inner_m)
    whycon, changed = _changed(whycon, detector or {}, "detector")
    if changed:
        settings["detector"] = changed
    steps = rec.messages.get("/navlab/step", [])
    if not steps:
        raise InputError(f"{rec.path}: no steps recorded (the run ended before its first frame)")
    frames = rec.raw_frames()
    source = "frames" if frames else "detections"
    pipeline = Pipeline(cfg, missions, whycon=whycon)
    publisher = None
    if live is not None:
        publisher = FlightPublisher(PublishOptions(), live=live)
        publisher.begin(cfg, missions)
        if on_live is not None and publisher.port is not None:
            on_live(publisher.port)
    by_stage = dict.fromkeys(STAGES, 0)
    differences = 0
    first: dict[str, Any] | None = None
    n_frames = 0
    states: list[np.ndarray] = []
    recorded_states: list[np.ndarray] = []
    truth: list[np.ndarray] = []
    flying: list[np.ndarray] = []
    wall0 = time.monotonic()
    # what the loop logged (a resent command, a restarted filter) was logged in flight
    quiet = logging.getLogger("navlab.runtime.pipeline")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        for k, (t_ns, data) in enumerate(steps):
            try:
                s = json.loads(data)
                telemetry = from_json(s["telemetry"])
                recorded = s["outputs"]
            except (json.JSONDecodeError, KeyError, CodecError) as err:
                raise InputError(f"{rec.path}: step {k} is unreadable: {err}") from None
            result = _run_step(pipeline, s, telemetry, frames.get(t_ns), from_json)
            if result.seq >= 0:
                n_frames += 1
            mine = json.loads(json.dumps(outputs_record(result)))
            stages = [st for st in STAGES if st in recorded and mine[st] != recorded[st]]
            if source == "detections" and "detect" in stages:
                stages.remove("detect")  # the detections were the input
            for st in stages:
                by_stage[st] += 1
            if stages:
                differences += 1
                if first is None:
                    first = {"seq": result.seq, "t_s": s["t_s"], "stages": stages}
            for i, lat in enumerate(s.get("latency_after_s") or ()):
                if lat is not None:
                    pipeline.set_link_latency(i, float(lat))
            if s.get("truth_m") is not None:
                truth.append(np.asarray(from_json(s["truth_m"]), dtype=np.float64))
                states.append(np.array([d.state.position_m for d in result.drones]))
                old = from_json(recorded["estimate"])
                recorded_states.append(np.array([e[1].position_m for e in old[: cfg.n]]))
                commands = [c[2] for c in from_json(recorded["control"])]
                flying.append(np.array([c.action == Action.CONTROL for c in commands]))
            if publisher is not None:
                frame = None if result.seq < 0 else _frame(frames.get(t_ns), result, s)
                publisher.step(Step(frame, s["t_s"], s.get("now_s"), tuple(telemetry), result))
                lag = s["t_s"] - (time.monotonic() - wall0)
                if lag > 0:
                    time.sleep(lag)
            if progress is not None:
                progress((k + 1) / len(steps))
    finally:
        quiet.setLevel(level)
        if publisher is not None:
            publisher.close()
    return ReplayResult(
        frames=n_frames,
        steps=len(steps),
        source=source,
        differences=differences,
        differences_by_stage=by_stage,
        first_difference=first,
        loc_err_mean_m=_flying_error(states, truth, flying),
        recorded_loc_err_mean_m=_flying_error(recorded_states, truth, flying),
        complete=rec.complete,
        settings=settings,
    )


def _frame(image: np.ndarray | None, result: FrameResult, s: dict[str, Any]) -> Frame | None:
    return None if image is None else Frame(image, result.seq, float(s["t_s"]), "replay")


def _run_step(
    pipeline: Pipeline,
    s: dict[str, Any],
    telemetry: tuple[Any, ...],
    image: np.ndarray | None,
    decode: Callable[[Any], Any],
) -> FrameResult:
    """One recorded step through the pipeline: aborts, then the frame (or its detections)."""
    t_s = float(s["t_s"])
    now_s = s.get("now_s")
    for drone, reason in decode(s.get("aborts") or []):
        if drone < 0:
            pipeline.abort(t_s, reason)
        else:
            pipeline.abort_drone(drone, t_s, reason)
    if s["coast"]:
        return pipeline.coast(t_s, telemetry, now_s=now_s)
    seq = int(s["seq"])
    if image is not None:
        return pipeline.process(Frame(image, seq, t_s, "replay"), telemetry, now_s=now_s)
    markers = decode(s["outputs"]["detect"])
    return pipeline.process_detections(t_s, seq, markers, telemetry, now_s=now_s)
