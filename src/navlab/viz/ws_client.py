"""A small client of the Foxglove WebSocket protocol: a live view seen as a viewer sees it.

:class:`FoxgloveClient` connects to a server such as the one ``navlab fly --live`` starts
(:func:`foxglove.start_server`), reads its ``serverInfo`` and channel advertisements,
subscribes to topics by name and decodes the messages: ``json`` channels to dicts,
``protobuf`` channels to message objects built from the advertised schema. Tests use it
to check the live view end to end, ``navlab bench live`` to subscribe like Foxglove does.

The protocol (the ``foxglove.websocket.v1`` spec; the SDK's ``foxglove.sdk.v1`` speaks it
too): text frames are JSON objects with an ``op`` (``serverInfo`` first, then
``advertise``/``unadvertise`` whenever channels come and go, ``status``); the client
sends ``subscribe`` with ids of its choosing; each message arrives as a binary frame:
opcode ``0x01``, the subscription id (uint32), the log time (uint64, ns), the payload,
integers little-endian. A protobuf channel's schema is a base64 ``FileDescriptorSet``.

It needs ``websockets`` and ``protobuf``, which come with the ``viz`` extra
(``pip install "navlab[viz]"``). Every wait has a timeout: nothing here blocks for ever.
"""

from __future__ import annotations

import base64
import collections
import json
import struct
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from google.protobuf import (  # type: ignore[import-untyped, unused-ignore]
    descriptor_pb2,
    descriptor_pool,
    message_factory,
)
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidMessage
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

from navlab.errors import NavlabError

__all__ = ["SUBPROTOCOLS", "Channel", "FoxgloveClient", "FoxgloveConnectionError", "Message"]

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
"""Offered in this order of preference (the SDK's servers pick the first)."""

_HEADER = struct.Struct("<BIQ")  # opcode, subscription id, log time (ns)
_MESSAGE_DATA = 0x01
_MAX_FRAME = 256 * 1024 * 1024  # bytes: raw camera frames fit, a runaway frame does not


class FoxgloveConnectionError(NavlabError, ConnectionError):
    """No Foxglove server to talk to: not up in time, handshake refused, or gone."""


@dataclass(frozen=True, slots=True)
class Channel:
    """One advertised channel.

    Attributes
    ----------
    id : int
        The server's channel id (unique while advertised).
    topic, encoding, schema_name : str
        E.g. ``/camera/image``, ``protobuf``, ``foxglove.CompressedImage``.
    schema : str
        The schema as sent: base64 ``FileDescriptorSet`` for protobuf, JSON Schema text
        (possibly empty) for json.
    schema_encoding : str or None
        ``protobuf``, ``jsonschema``, ... (None when the server leaves it out).
    """

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema: str
    schema_encoding: str | None


@dataclass(frozen=True, slots=True)
class Message:
    """One decoded message.

    Attributes
    ----------
    topic : str
    channel_id : int
    log_time_ns : int
        The publisher's log time, ns since the epoch (navlab logs wall-clock times).
    receive_time_ns : int
        :func:`time.time_ns` when the frame was read here, ns.
    data : dict, protobuf message or bytes
        ``json``: the parsed object; ``protobuf``: a message of the advertised schema;
        any other encoding: the payload's bytes.
    size_bytes : int
        The payload's size, bytes.
    """

    topic: str
    channel_id: int
    log_time_ns: int
    receive_time_ns: int
    data: Any
    size_bytes: int


class FoxgloveClient:
    """A connection to a Foxglove WebSocket server (a context manager; see the module's notes).

    Not thread-safe: one thread reads and subscribes. Messages arrive only while it reads
    (:meth:`receive`, :meth:`collect`, :meth:`wait_for`); unread frames wait in a small
    buffer, then the server drops messages for this client as it would for a slow viewer.

    Parameters
    ----------
    url : str
        ``ws://HOST:PORT``.
    timeout_s : float
        Keep trying to connect (the server may still be starting) and to read the
        ``serverInfo`` for this long, s.
    retry_s : float
        Pause between connection attempts, s.

    Raises
    ------
    FoxgloveConnectionError
        No server answered within ``timeout_s``, or it refused the handshake.

    Attributes
    ----------
    subprotocol : str
        The subprotocol the server chose (one of :data:`SUBPROTOCOLS`).
    server_info : dict
        The server's ``serverInfo`` message (``name``, ``capabilities``, ...).
    channels : dict of int to Channel
        The channels advertised now, by id.
    statuses : list of dict
        The ``status`` messages received (level, message).
    """

    def __init__(self, url: str, *, timeout_s: float = 10.0, retry_s: float = 0.1) -> None:
        self.url = url
        self.server_info: dict[str, Any] = {}
        self.channels: dict[int, Channel] = {}
        self.statuses: list[dict[str, Any]] = []
        self._wanted: set[str] = set()
        self._subs: dict[int, int] = {}  # subscription id → channel id
        self._next_sub = 1
        self._pending: collections.deque[Message] = collections.deque()
        self._classes: dict[tuple[str, str], Any] = {}
        deadline = time.monotonic() + timeout_s
        self._ws = self._connect(deadline, retry_s)
        self.subprotocol = str(self._ws.subprotocol)
        try:
            while not self.server_info:
                self._read(deadline - time.monotonic())
        except TimeoutError:
            self.close()
            raise FoxgloveConnectionError(
                f"{url}: no serverInfo within {timeout_s:g} s of connecting"
            ) from None

    def _connect(self, deadline: float, retry_s: float) -> ClientConnection:
        last: Exception | None = None
        while True:
            left = deadline - time.monotonic()
            try:
                # entered, as websockets >= 17.1 wants (closed by close(), not a with block)
                ws = connect(self.url, subprotocols=[Subprotocol(p) for p in SUBPROTOCOLS],
                             open_timeout=max(left, 0.1), close_timeout=2.0, max_size=_MAX_FRAME,
                             proxy=None).__enter__()  # fmt: skip
            except (OSError, InvalidMessage) as err:  # not listening yet, or mid start-up
                last = err
            except InvalidHandshake as err:
                raise FoxgloveConnectionError(f"{self.url}: handshake refused ({err})") from None
            else:
                if ws.subprotocol is None:
                    ws.close()
                    raise FoxgloveConnectionError(f"{self.url}: chose none of {SUBPROTOCOLS}")
                return ws
            if time.monotonic() + retry_s >= deadline:
                raise FoxgloveConnectionError(
                    f"no Foxglove server at {self.url} in time ({type(last).__name__}: {last})"
                )
            time.sleep(retry_s)

    # -- channels and subscriptions -------------------------------------------------------
    @property
    def topics(self) -> dict[str, Channel]:
        """The advertised channels by topic (the first one of a topic advertised twice)."""
        out: dict[str, Channel] = {}
        for ch in self.channels.values():
            out.setdefault(ch.topic, ch)
        return out

    def wait_for(self, topics: Iterable[str], timeout_s: float = 5.0) -> dict[str, Channel]:
        """Read until every topic is advertised; their channels, by topic.

        Messages read meanwhile are kept for :meth:`receive`.

        Raises
        ------
        TimeoutError
            Some topic was not advertised within ``timeout_s`` (s); the message names them.
        """
        wanted = list(topics)
        deadline = time.monotonic() + timeout_s
        while missing := [t for t in wanted if t not in self.topics]:
            left = deadline - time.monotonic()
            try:
                if left <= 0:
                    raise TimeoutError
                msg = self._read(left)
            except TimeoutError:
                raise TimeoutError(
                    f"not advertised within {timeout_s:g} s: {missing} "
                    f"(advertised: {sorted(self.topics)})"
                ) from None
            if msg is not None:
                self._pending.append(msg)
        return {t: self.topics[t] for t in wanted}

    def subscribe(self, topics: Iterable[str]) -> None:
        """Subscribe to these topics: the channels advertised now and any advertised later."""
        self._wanted.update(topics)
        self._subscribe_wanted()

    def unsubscribe(self, topics: Iterable[str]) -> None:
        """Stop the messages of these topics."""
        drop = set(topics)
        self._wanted -= drop
        ids = [s for s, c in self._subs.items() if self.channels[c].topic in drop]
        if ids:
            self._ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": ids}))
        for s in ids:
            del self._subs[s]

    def _subscribe_wanted(self) -> None:
        have = set(self._subs.values())
        new = [c.id for c in self.channels.values() if c.topic in self._wanted and c.id not in have]
        subs = []
        for cid in new:
            self._subs[self._next_sub] = cid
            subs.append({"id": self._next_sub, "channelId": cid})
            self._next_sub += 1
        if subs:
            self._ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    # -- receiving --------------------------------------------------------------------------
    def receive(self, timeout_s: float = 1.0) -> Message | None:
        """The next message of a subscribed topic, or None after ``timeout_s`` (s).

        Raises
        ------
        FoxgloveConnectionError
            The server closed the connection.
        """
        deadline = time.monotonic() + timeout_s
        while not self._pending:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                msg = self._read(left)
            except TimeoutError:
                return None
            if msg is not None:
                return msg
        return self._pending.popleft()

    def collect(
        self,
        topics: Iterable[str],
        until: Callable[[dict[str, list[Message]]], bool] | None = None,
        timeout_s: float = 5.0,
    ) -> dict[str, list[Message]]:
        """Subscribe to ``topics`` and gather their messages, by topic.

        Parameters
        ----------
        topics : iterable of str
            Topics advertised later are subscribed as their advertisement arrives.
        until : callable, optional
            Stop as soon as ``until(messages)`` is true (checked after every message).
            Without it: gather for ``timeout_s``, or until the server closes.
        timeout_s : float
            At most this long, s.

        Raises
        ------
        TimeoutError
            ``until`` was not met within ``timeout_s`` (the message counts what came).
        FoxgloveConnectionError
            The server closed the connection before ``until`` was met.
        """
        out: dict[str, list[Message]] = {t: [] for t in topics}
        self.subscribe(out)
        deadline = time.monotonic() + timeout_s
        while until is None or not until(out):
            left = deadline - time.monotonic()
            try:
                msg = None if left <= 0 else self.receive(left)
            except FoxgloveConnectionError as err:
                if until is None:
                    return out
                raise FoxgloveConnectionError(f"{err}; received {_counts(out)}") from None
            if msg is not None and msg.topic in out:
                out[msg.topic].append(msg)
            elif left <= 0 or time.monotonic() >= deadline:
                if until is None:
                    return out
                raise TimeoutError(
                    f"condition not met within {timeout_s:g} s: received {_counts(out)} "
                    f"(advertised: {sorted(self.topics)})"
                )
        return out

    def _read(self, timeout_s: float) -> Message | None:
        """Read one frame (TimeoutError after ``timeout_s``); a subscribed message or None."""
        try:
            frame = self._ws.recv(timeout=max(timeout_s, 0.0))
        except ConnectionClosed as err:
            raise FoxgloveConnectionError(f"{self.url}: the server closed ({err})") from None
        if isinstance(frame, str):
            self._on_json(json.loads(frame))
            return None
        if len(frame) < _HEADER.size or frame[0] != _MESSAGE_DATA:
            return None  # time, service responses, ...: not asked for
        _, sub, log_ns = _HEADER.unpack_from(frame)
        cid = self._subs.get(sub)
        if cid is None or cid not in self.channels:
            return None  # unsubscribed meanwhile
        ch = self.channels[cid]
        payload = memoryview(frame)[_HEADER.size :]
        return Message(ch.topic, cid, log_ns, time.time_ns(), self._decode(ch, payload),
                       len(payload))  # fmt: skip

    def _on_json(self, msg: dict[str, Any]) -> None:
        op = msg.get("op")
        if op == "serverInfo":
            self.server_info = msg
        elif op == "advertise":
            for c in msg.get("channels", ()):
                self.channels[int(c["id"])] = Channel(
                    int(c["id"]), c["topic"], c["encoding"], c.get("schemaName", ""),
                    c.get("schema", ""), c.get("schemaEncoding"),
                )  # fmt: skip
            self._subscribe_wanted()
        elif op == "unadvertise":
            gone = {int(i) for i in msg.get("channelIds", ())}
            for cid in gone:
                self.channels.pop(cid, None)
            self._subs = {s: c for s, c in self._subs.items() if c not in gone}
        elif op == "status":
            self.statuses.append(msg)

    def _decode(self, ch: Channel, payload: memoryview) -> Any:
        if ch.encoding == "json":
            return json.loads(bytes(payload))
        if ch.encoding == "protobuf":
            return self._message_class(ch).FromString(bytes(payload))
        return bytes(payload)

    def _message_class(self, ch: Channel) -> Any:
        """The protobuf class of ``ch``'s schema, built once per schema."""
        key = (ch.schema_name, ch.schema)
        if key not in self._classes:
            fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(ch.schema))
            files = {f.name: f for f in fds.file}
            pool = descriptor_pool.DescriptorPool()
            added: set[str] = set()

            def add(name: str) -> None:  # dependencies first
                if name in added or name not in files:
                    return
                added.add(name)
                for dep in files[name].dependency:
                    add(dep)
                pool.Add(files[name])

            for name in files:
                add(name)
            desc = pool.FindMessageTypeByName(ch.schema_name)
            self._classes[key] = message_factory.GetMessageClass(desc)
        return self._classes[key]

    # -- closing ----------------------------------------------------------------------------
    def close(self) -> None:
        """Close the connection (again: nothing)."""
        self._ws.close()

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _counts(messages: dict[str, list[Message]]) -> dict[str, int]:
    return {t: len(m) for t, m in messages.items()}
