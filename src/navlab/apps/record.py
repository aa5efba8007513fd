"""Recording and live view for a command: what ``--record``, ``--live`` and friends open.

:func:`open_publisher` turns the command line's choices into a
:class:`~navlab.runtime.publish.FlightPublisher` (or a
:class:`~navlab.viz.rosbag.RosbagRecorder` for ``--record-format ros2``), checking them
first: the ``viz`` extra installed, a ``[HOST:]PORT`` that parses, a port that is free.
Each failure is one :class:`~navlab.errors.InputError` naming the flag.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import importlib.util
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import yaml

import navlab
from navlab.config import ArenaConfig
from navlab.errors import InputError

if TYPE_CHECKING:
    from navlab.vision import CameraModel

__all__ = [
    "INSTALL_HINT",
    "RecordChoice",
    "default_recording",
    "open_publisher",
    "parse_live",
    "publishing",
    "viz_available",
]

INSTALL_HINT = 'pip install "navlab[viz]"'

RecordFormat = Literal["mcap", "ros2"]


def viz_available() -> bool:
    """The ``viz`` extra (foxglove-sdk, mcap) is installed."""
    return all(importlib.util.find_spec(m) is not None for m in ("foxglove", "mcap"))


def _require_viz(flag: str) -> None:
    if not viz_available():
        raise InputError(f"{flag} needs the live view and recording extra: {INSTALL_HINT}")


def parse_live(spec: str) -> tuple[str, int]:
    """``[HOST:]PORT`` as (host, port); the host defaults to 127.0.0.1 (loopback only).

    Raises
    ------
    InputError
        Not ``[HOST:]PORT`` with a port within 0..65535.
    """
    host, sep, port_text = spec.rpartition(":")
    if not sep:
        host = "127.0.0.1"
    host = host.strip("[]") or "127.0.0.1"
    try:
        port = int(port_text)
    except ValueError:
        raise InputError(f"--live: expected [HOST:]PORT (e.g. 8765), got {spec!r}") from None
    if not 0 <= port <= 65535:
        raise InputError(f"--live: port {port} is not within 0..65535")
    return host, port


def default_recording(out: Path, label: str) -> Path:
    """``OUT/<label>-YYYYmmdd-HHMMSS.mcap``: a new file per run, never an old one overwritten."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    path = out / f"{label}-{stamp}.mcap"
    k = 1
    while path.exists():
        k += 1
        path = out / f"{label}-{stamp}-{k}.mcap"
    return path


@dataclass(frozen=True, slots=True)
class RecordChoice:
    """What the command line asked for.

    Attributes
    ----------
    record : Path or None
        The recording to write (None: none).
    live : str or None
        ``[HOST:]PORT`` of the live view (None: none).
    frames : bool
        Record every raw frame losslessly (what replay re-detects on).
    format : {"mcap", "ros2"}
        navlab's MCAP (Foxglove schemas) or a rosbag2 directory (MCAP storage, CDR).
    pace : bool
        Slow a lockstep run to real time (a live view people watch).
    on_live : callable, optional
        Called with the live view's URL (``ws://host:port``) once it serves.
    image_hz : float
        Camera images per second in the live view, Hz.
    """

    record: Path | None = None
    live: str | None = None
    frames: bool = False
    format: RecordFormat = "mcap"
    pace: bool = False
    on_live: Callable[[str], None] | None = None
    image_hz: float = 10.0

    @property
    def wanted(self) -> bool:
        """Anything to open."""
        return self.record is not None or self.live is not None


def open_publisher(
    choice: RecordChoice,
    *,
    arena: ArenaConfig,
    camera: CameraModel | None = None,
    command: str,
    seed: int | None = None,
    lockstep: bool,
    arena_file: Path | None = None,
    extra_metadata: Mapping[str, str] | None = None,
) -> Any:
    """The observer for ``choice`` (None when nothing was asked), opened.

    Parameters
    ----------
    choice : RecordChoice
    arena : ArenaConfig
        Drawn in the scene, attached to the recording (``arena.yaml``).
    camera : CameraModel, optional
        The flight's camera (default: the arena's first).
    command : str
        The command line, for the recording's metadata.
    seed : int, optional
    lockstep : bool
        A lockstep run: the loop waits for the publisher (a complete recording).
    arena_file : Path, optional
        The arena file as the user wrote it, attached too (``arena_file.yaml``), with
        the calibration files it names.

    Raises
    ------
    InputError
        The ``viz`` extra is missing, ``--live`` does not parse or its port is taken,
        the recording cannot be written.
    """
    if not choice.wanted:
        return None
    if choice.format == "ros2":
        if choice.live is not None:
            raise InputError("--live: not with --record-format ros2 (record mcap to watch live)")
        if importlib.util.find_spec("rosbags") is None:
            raise InputError(f"--record-format ros2 needs rosbags: {INSTALL_HINT}")
        from navlab.viz.rosbag import RosbagRecorder  # noqa: PLC0415 - the bus extra's rosbags

        assert choice.record is not None
        return RosbagRecorder(choice.record, frames=choice.frames, block=lockstep)
    _require_viz("--live" if choice.record is None else "--record")
    from navlab.runtime.publish import FlightPublisher, PublishOptions  # noqa: PLC0415 - viz extra
    from navlab.viz.scene import scene_setup  # noqa: PLC0415

    live = None if choice.live is None else parse_live(choice.live)
    cam = camera or arena.camera_models(None if arena_file is None else arena_file.parent)[0]
    meta = {
        "version": navlab.__version__,
        "command": command,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "runtime": "lockstep" if lockstep else "realtime",
        **({} if seed is None else {"seed": str(seed)}),
        **dict(extra_metadata or {}),
    }
    dumped = yaml.safe_dump(arena.model_dump(mode="json", exclude_none=True), sort_keys=False)
    files: dict[str, tuple[str, bytes]] = {"arena.yaml": ("application/yaml", dumped.encode())}
    if arena_file is not None and arena_file.is_file():
        files["arena_file.yaml"] = ("application/yaml", arena_file.read_bytes())
        for k, c in enumerate(arena.cameras):
            for name in (c.calibration, c.extrinsics):
                p = None if name is None else arena_file.parent / name
                if p is not None and p.is_file():
                    files[f"cameras.{k}/{name}"] = ("application/yaml", p.read_bytes())
    options = PublishOptions(
        image_hz=choice.image_hz, raw_frames=choice.frames, block=lockstep, pace=choice.pace
    )
    publisher = FlightPublisher(
        options,
        record=choice.record,
        live=live,
        setup=scene_setup(arena, cam),
        metadata=meta,
        attachments=files,
    )
    if choice.on_live is not None and publisher.port is not None:
        choice.on_live(f"ws://{publisher.live_host}:{publisher.port}")
    return publisher


@contextlib.contextmanager
def publishing(
    choice: RecordChoice | None,
    *,
    arena: ArenaConfig,
    command: str,
    seed: int | None = None,
    camera: CameraModel | None = None,
) -> Iterator[Any]:
    """A lockstep demo's observer (None when nothing was asked), closed on leaving.

    The loop waits for the publisher, so the recording has every step; with ``--live``
    the run is paced to real time so people can watch it.
    """
    if choice is None or not choice.wanted:
        yield None
        return
    if choice.live is not None and not choice.pace:
        choice = dataclasses.replace(choice, pace=True)
    observer = open_publisher(
        choice, arena=arena, camera=camera, command=command, seed=seed, lockstep=True
    )
    try:
        yield observer
    finally:
        observer.close()
