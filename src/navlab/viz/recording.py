"""Read a navlab recording (MCAP), whole or cut short.

:func:`read_recording` reads every record in file order with ``mcap``'s stream reader,
so a file whose writer was killed (no summary, a torn last chunk) yields what it holds
up to the tear; :attr:`Recording.complete` says whether the end was reached. A file that
is not MCAP, or an MCAP file that navlab did not write, is refused with
:class:`~navlab.errors.InputError`.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory
from numpy.typing import NDArray

from navlab.errors import InputError
from navlab.viz.codec import CodecError, from_json

__all__ = ["RECORDING_FORMAT", "Recording", "read_recording"]

RECORDING_FORMAT = "navlab.recording/1"
"""The ``format`` of a recording's ``navlab`` metadata record (what replay accepts)."""


@dataclass(frozen=True, slots=True, eq=False)
class Recording:
    """What a recording holds.

    Attributes
    ----------
    path : Path
    metadata : dict of str to dict of str to str
        Metadata records by name (``navlab``: format, version, command, seed, ...).
    attachments : dict of str to bytes
        Attached files by name (``flight_config.json``, ``missions.json``, ...).
    topics : dict of str to (schema name, message encoding)
    messages : dict of str to list of (log time ns, bytes)
        Every message by topic, in file order.
    complete : bool
        The file ended with its footer (False: cut short, e.g. the run was killed).
    schemas : dict of str to mcap Schema
        Each topic's schema record (what decodes its protobuf messages).
    """

    path: Path
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    topics: dict[str, tuple[str, str]]
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    complete: bool = True
    schemas: dict[str, Schema] = field(default_factory=dict)

    def count(self, topic: str) -> int:
        """Messages on ``topic``."""
        return len(self.messages.get(topic, ()))

    def json(self, topic: str) -> Iterator[Any]:
        """The messages of a JSON topic, decoded."""
        for _, data in self.messages.get(topic, ()):
            yield json.loads(data)

    def attachment(self, name: str) -> Any:
        """A JSON attachment written by navlab's codec, rebuilt (config, missions).

        Raises
        ------
        InputError
            It is missing or not a navlab value.
        """
        data = self.attachments.get(name)
        if data is None:
            raise InputError(f"{self.path}: the recording has no {name} (not a navlab flight?)")
        try:
            return from_json(json.loads(data))
        except (CodecError, json.JSONDecodeError) as err:
            raise InputError(f"{self.path}: {name} is unreadable: {err}") from None

    def raw_frames(self) -> dict[int, NDArray[np.uint8]]:
        """The losslessly recorded frames (``/camera/raw``) by log time, ns."""
        if "/camera/raw" not in self.topics:
            return {}
        schema = self.schemas["/camera/raw"]
        decode = DecoderFactory().decoder_for("protobuf", schema)
        if decode is None:  # pragma: no cover - the factory knows protobuf
            return {}
        out = {}
        for t, data in self.messages["/camera/raw"]:
            msg = decode(data)
            img = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.width)
            out[t] = img
        return out


def read_recording(path: str | Path, *, topics: set[str] | None = None) -> Recording:
    """Read a recording (``topics``: keep only these messages; None: all).

    Raises
    ------
    InputError
        The file is missing, not MCAP, or not a navlab recording.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such recording")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    messages: dict[str, list[tuple[int, bytes]]] = {}
    complete = False
    with p.open("rb") as f:
        try:
            for rec in StreamReader(f).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is not None and (topics is None or ch.topic in topics):
                        messages.setdefault(ch.topic, []).append((rec.log_time, rec.data))
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Attachment):
                    attachments[rec.name] = rec.data
                elif isinstance(rec, Footer):
                    complete = True
        except EndOfFile:
            complete = False
        except (McapError, ValueError, KeyError) as err:
            if not channels and not metadata:
                why = str(err) or type(err).__name__
                raise InputError(f"{p}: not an MCAP recording ({why})") from None
            complete = False  # torn mid-record: keep what came before
        except Exception as err:  # zstd/lz4 on a torn chunk raise their own errors
            if not channels and not metadata:
                raise InputError(f"{p}: not an MCAP recording ({err})") from None
            complete = False
    fmt = metadata.get("navlab", {}).get("format")
    if fmt is None:
        raise InputError(f"{p}: an MCAP file, but not a navlab recording (no navlab metadata)")
    if fmt != RECORDING_FORMAT:
        raise InputError(f"{p}: recording format {fmt!r}; this navlab reads {RECORDING_FORMAT!r}")
    by_topic = {}
    schema_map = {}
    for ch in channels.values():
        s = schemas.get(ch.schema_id)
        by_topic[ch.topic] = (s.name if s is not None else "", ch.message_encoding)
        if s is not None:
            schema_map[ch.topic] = s
    return Recording(p, metadata, attachments, by_topic, messages, complete, schema_map)
