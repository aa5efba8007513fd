"""Streaming parser: recovery of every frame from garbage, chunking, counters, reset, fuzz."""

from __future__ import annotations

import re
import runpy
import struct
from collections import Counter
from collections.abc import Callable, Sequence
from itertools import pairwise
from pathlib import Path
from typing import Final

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navlab.msp import Frame, Parser, ParserStats, crc8_dvb_s2, encode, xor_checksum
from navlab.msp.framing import Direction

SETTINGS = settings(max_examples=80, deadline=None, database=None, derandomize=True)

DIRECTIONS: tuple[Direction, ...] = ("<", ">", "!")
DEFAULT_MAX_PAYLOAD: Final = 4096
FUZZ_SCRIPT: Final = Path(__file__).resolve().parents[2] / "benchmarks" / "fuzz_parser.py"
HEADER_LIKE: Final = (
    b"$",
    b"$$",
    b"$M",
    b"$X",
    b"$M<",
    b"$M>",
    b"$M!",
    b"$X<",
    b"$X>",
    b"$X!",
    b"$M$M<",
    b"$MX<",
    b"$Q<",
)


# -- strategies ------------------------------------------------------------------------
@st.composite
def frames(draw: st.DrawFn) -> Frame:
    """Any valid frame: v1 (short or jumbo) or v2, any direction, payload up to 300 bytes."""
    version = draw(st.sampled_from((1, 2)))
    cmd = draw(st.integers(0, 0xFF if version == 1 else 0xFFFF))
    flag = draw(st.integers(0, 0xFF)) if version == 2 else 0
    payload = draw(st.one_of(st.binary(max_size=24), st.binary(min_size=250, max_size=300)))
    return Frame(cmd, payload, draw(st.sampled_from(DIRECTIONS)), version, flag)


@st.composite
def fake_v1_header(draw: st.DrawFn) -> bytes:
    """A v1 header whose frame (complete here) carries a wrong checksum."""
    size = draw(st.integers(0, 40))
    cmd = draw(st.integers(0, 0xFF))
    body = draw(st.binary(min_size=size, max_size=size))
    check = xor_checksum(body, size ^ cmd) ^ draw(st.integers(1, 0xFF))
    return (
        b"$M"
        + draw(st.sampled_from(DIRECTIONS)).encode()
        + bytes((size, cmd))
        + body
        + bytes((check,))
    )


@st.composite
def fake_oversize_header(draw: st.DrawFn) -> bytes:
    """A jumbo v1 or a v2 header announcing more than the default max_payload."""
    size = draw(st.integers(DEFAULT_MAX_PAYLOAD + 1, 0xFFFF))
    direction = draw(st.sampled_from(DIRECTIONS)).encode()
    if draw(st.booleans()):
        return b"$M" + direction + struct.pack("<BBH", 0xFF, draw(st.integers(0, 0xFF)), size)
    return b"$X" + direction + struct.pack("<BHH", draw(st.integers(0, 0xFF)), 7, size)


def _truncated(wire: bytes) -> st.SearchStrategy[bytes]:
    return st.integers(1, len(wire) - 1).map(lambda k: wire[:k])


def _bit_flipped(wire: bytes) -> st.SearchStrategy[bytes]:
    def flip(pos_bit: tuple[int, int]) -> bytes:
        out = bytearray(wire)
        out[pos_bit[0]] ^= 1 << pos_bit[1]
        return bytes(out)

    return st.tuples(st.integers(0, len(wire) - 1), st.integers(0, 7)).map(flip)


GARBAGE_PIECE: Final = st.one_of(
    st.binary(max_size=24),
    st.sampled_from(HEADER_LIKE),
    fake_v1_header(),
    fake_oversize_header(),
    frames().map(Frame.encode).flatmap(_truncated),
    frames().map(Frame.encode).flatmap(_bit_flipped),
)
RAW_GARBAGE: Final = st.lists(GARBAGE_PIECE, max_size=5).map(b"".join)


# -- an independent model of "garbage that cannot hide a frame" -------------------------
def rejection(buf: bytes | bytearray, i: int, max_payload: int) -> str | None:
    """How a parser must reject the candidate starting at ``buf[i]``, judged on ``buf`` alone.

    Returns ``"skip"`` (not a header), ``"oversize"`` or ``"checksum"``; None if the
    candidate is a valid frame or reaches past the end of ``buf`` (so what follows
    ``buf`` could complete it).
    """
    n = len(buf)
    if i + 2 >= n:
        return None
    proto, direction = buf[i + 1], buf[i + 2]
    if proto not in b"MX" or direction not in b"<>!":
        return "skip"
    if proto == ord("M"):
        if i + 4 >= n:
            return None
        size, body = buf[i + 3], i + 5
        if size == 0xFF:
            if i + 6 >= n:
                return None
            size, body = int.from_bytes(buf[i + 5 : i + 7], "little"), i + 7
        checksum: Callable[[bytes], int] = xor_checksum
    else:
        if i + 7 >= n:
            return None
        size, body = int.from_bytes(buf[i + 6 : i + 8], "little"), i + 8
        checksum = crc8_dvb_s2
    if size > max_payload:
        return "oversize"
    end = body + size
    if end >= n:
        return None
    return "checksum" if checksum(bytes(buf[i + 3 : end])) != buf[end] else None


def close_garbage(raw: bytes, max_payload: int = DEFAULT_MAX_PAYLOAD) -> tuple[bytes, Counter[str]]:
    """Replace every ``$`` whose candidate is not rejected within ``raw`` itself.

    The result can sit between valid frames without hiding or swallowing any of
    them. Returns it and the count of each kind of rejection it will cause.
    """
    buf = bytearray(raw)
    while True:
        starts = [i for i, byte in enumerate(buf) if byte == ord("$")]
        kinds = {i: rejection(buf, i, max_payload) for i in starts}
        open_starts = [i for i, kind in kinds.items() if kind is None]
        if not open_starts:
            return bytes(buf), Counter(kind for kind in kinds.values() if kind is not None)
        for i in open_starts:
            buf[i] = 0


def split(stream: bytes, cuts: Sequence[int]) -> list[bytes]:
    """``stream`` cut at the given offsets (any order, duplicates allowed)."""
    bounds = [0, *sorted(cuts), len(stream)]
    return [stream[a:b] for a, b in pairwise(bounds)]


def feed_all(parser: Parser, chunks: Sequence[bytes]) -> list[Frame]:
    """Feed every chunk, then flush; all frames in order."""
    out: list[Frame] = []
    for chunk in chunks:
        out += parser.feed(chunk)
    return out + parser.flush()


# -- recovery --------------------------------------------------------------------------
def test_docstring_example() -> None:
    """A reply split after its size byte comes out once the rest arrives."""
    parser = Parser()
    assert parser.feed(bytes.fromhex("ff 24 4d 3e 00")) == []
    assert parser.feed(bytes.fromhex("c8 c8")) == [Frame(200, b"", ">", 1, 0)]
    assert parser.stats == ParserStats(frames=1, bytes_in=7, garbage_bytes=1)


def test_model_keeps_interesting_garbage() -> None:
    """The closing model leaves rejected headers alone and only disarms open candidates."""
    fake = b"$M<\x03\x64abc\x00"  # complete, but the checksum should be 0x07
    oversize = b"$X>\x01\x02\x00\xff\xff"  # v2 header announcing 65535 bytes
    open_jumbo = b"$M<\xff\x01\x20\x00"  # announces 32 bytes that are not there
    closed, kinds = close_garbage(b"\x00$Q<" + fake + oversize + open_jumbo)
    assert closed == b"\x00$Q<" + fake + oversize + b"\x00" + open_jumbo[1:]
    assert kinds == Counter({"skip": 1, "checksum": 1, "oversize": 1})


@SETTINGS
@given(data=st.data())
def test_recovers_every_frame_between_garbage(data: st.DataObject) -> None:
    """Frames interleaved with header-like garbage all come back, in order, for any chunking."""
    inserted = data.draw(st.lists(frames(), max_size=6), label="frames")
    gaps = [
        close_garbage(data.draw(RAW_GARBAGE, label="garbage")) for _ in range(len(inserted) + 1)
    ]
    parts = [gaps[0][0]]
    for frame, (garbage, _) in zip(inserted, gaps[1:], strict=True):
        parts += [frame.encode(), garbage]
    stream = b"".join(parts)
    cuts = data.draw(st.lists(st.integers(0, len(stream)), max_size=12), label="cuts")

    parser = Parser()
    assert feed_all(parser, split(stream, cuts)) == inserted

    kinds = sum((k for _, k in gaps), Counter())
    stats = parser.stats
    assert stats.frames == len(inserted)
    assert stats.bytes_in == len(stream)
    assert stats.garbage_bytes == sum(len(g) for g, _ in gaps)
    assert stats.checksum_errors == kinds["checksum"]
    assert stats.oversize == kinds["oversize"]
    assert stats.truncated == 0
    assert parser.pending == 0


def test_header_spanning_into_a_real_frame_is_skipped() -> None:
    """A fake header whose announced size reaches into a real frame does not hide it."""
    real = encode(108, b"\x01\x02\x03\x04\x05\x06", direction=">")
    fake = b"$M>\x08\x6c"
    wire = fake + real
    assert xor_checksum(wire[3:13]) != wire[13]  # the fake candidate's checksum is wrong
    for chunk in (1, 2, 3, len(wire)):
        parser = Parser()
        got = feed_all(parser, [wire[i : i + chunk] for i in range(0, len(wire), chunk)])
        assert got == [Frame(108, b"\x01\x02\x03\x04\x05\x06", ">")]
        assert parser.stats.checksum_errors == 1
        assert parser.stats.garbage_bytes == len(fake)


def test_byte_by_byte_feeding() -> None:
    """Feeding one byte at a time yields each frame exactly when its last byte arrives."""
    wires = [encode(1), encode(2, b"$M<", direction=">"), encode(3, bytes(300), version=2)]
    parser = Parser()
    stream = b"".join(wires)
    ends = {sum(map(len, wires[: k + 1])) for k in range(len(wires))}
    for offset in range(len(stream)):
        got = parser.feed(stream[offset : offset + 1])
        assert len(got) == (1 if offset + 1 in ends else 0)
    assert parser.stats.frames == 3
    assert parser.stats.garbage_bytes == 0


@SETTINGS
@given(data=st.data())
def test_chunking_does_not_change_the_result(data: st.DataObject) -> None:
    """Any split of any frames-and-garbage stream gives the frames and counters of one feed."""
    pieces = data.draw(st.lists(st.one_of(frames().map(Frame.encode), RAW_GARBAGE), max_size=8))
    stream = b"".join(pieces)
    cuts = data.draw(st.lists(st.integers(0, len(stream)), max_size=16))
    max_payload = data.draw(st.sampled_from((0, 16, 300, DEFAULT_MAX_PAYLOAD)))
    whole, chunked = Parser(max_payload=max_payload), Parser(max_payload=max_payload)
    expected = feed_all(whole, [stream])
    assert feed_all(chunked, split(stream, cuts)) == expected
    assert chunked.stats == whole.stats


@SETTINGS
@given(
    chunks=st.lists(st.binary(max_size=200), max_size=10),
    max_payload=st.integers(0, 300),
)
def test_never_raises_on_arbitrary_bytes(chunks: list[bytes], max_payload: int) -> None:
    """Arbitrary bytes never raise; the counters stay consistent with the bytes fed."""
    parser = Parser(max_payload=max_payload)
    got = feed_all(parser, chunks)
    stats = parser.stats
    assert stats.bytes_in == sum(map(len, chunks))
    assert stats.frames == len(got)
    assert all(len(f.payload) <= max_payload for f in got)
    # Each frame spans at least its canonical encoding; everything else is garbage.
    assert stats.garbage_bytes + sum(len(f.encode()) for f in got) <= stats.bytes_in
    assert parser.pending == 0


@SETTINGS
@given(stream=st.binary(max_size=400))
def test_never_raises_and_recovers_a_trailing_frame(stream: bytes) -> None:
    """After arbitrary bytes and a flush, a parser still parses the next frame."""
    parser = Parser()
    parser.feed(stream)
    parser.flush()
    assert parser.feed(encode(5, b"ok")) == [Frame(5, b"ok", "<")]


# -- counters --------------------------------------------------------------------------
@pytest.mark.parametrize("version", [1, 2])
def test_checksum_error_is_counted_and_next_frame_found(version: int) -> None:
    """A frame with a bad checksum is dropped and counted; the next frame still parses."""
    wire = encode(108, b"\x01\x02", version=version)
    bad = wire[:-1] + bytes((wire[-1] ^ 0x5A,))
    parser = Parser()
    assert parser.feed(bad + wire) == [Frame(108, b"\x01\x02", "<", version)]
    stats = parser.stats
    assert stats.checksum_errors == 1
    assert stats.garbage_bytes == len(bad)
    assert stats.bad_frames == 1


@pytest.mark.parametrize("version", [1, 2])
def test_oversize_against_max_payload(version: int) -> None:
    """Payloads above max_payload are counted as oversize and skipped; at the limit they pass."""
    parser = Parser(max_payload=8)
    too_long = encode(1, bytes(9), version=version)
    at_limit = encode(1, bytes(8), version=version)
    assert parser.feed(too_long + at_limit) == [Frame(1, bytes(8), "<", version)]
    assert parser.stats.oversize == 1
    assert parser.stats.garbage_bytes == len(too_long)


def test_oversize_jumbo_with_default_limit() -> None:
    """A 5000-byte jumbo frame is oversize for the default 4096-byte limit."""
    parser = Parser()
    wire = encode(1, bytes(5000))
    assert parser.feed(wire) == []
    assert parser.stats.oversize == 1
    assert Parser(max_payload=5000).feed(wire) == [Frame(1, bytes(5000), "<")]


def test_max_payload_zero_accepts_only_empty_frames() -> None:
    """With max_payload=0 only empty frames pass."""
    parser = Parser(max_payload=0)
    assert parser.feed(encode(1, b"\x00") + encode(2)) == [Frame(2, b"", "<")]
    assert parser.stats.oversize == 1


def test_negative_max_payload_is_rejected() -> None:
    """A negative max_payload raises ValueError."""
    with pytest.raises(ValueError, match="max_payload must be >= 0, got -1"):
        Parser(max_payload=-1)


@pytest.mark.parametrize("version", [1, 2])
def test_truncated_after_flush(version: int) -> None:
    """An incomplete frame waits for more bytes; flush abandons it as truncated."""
    wire = encode(109, bytes(6), version=version)
    parser = Parser()
    assert parser.feed(wire[:-1]) == []
    assert parser.pending == len(wire) - 1
    assert parser.flush() == []
    stats = parser.stats
    assert stats.truncated == 1
    assert stats.garbage_bytes == len(wire) - 1
    assert stats.frames == 0
    assert parser.pending == 0


def test_flush_recovers_frames_behind_an_incomplete_header() -> None:
    """A header announcing more bytes than ever arrive hides the frames after it until flush."""
    real = encode(110, b"\x07", direction=">")
    parser = Parser()
    assert parser.feed(b"$M>\x40\x01" + real) == []
    assert parser.flush() == [Frame(110, b"\x07", ">")]
    assert parser.stats.truncated == 1
    assert parser.stats.garbage_bytes == 5


def test_garbage_bytes_counted() -> None:
    """Bytes before, between and after frames are counted as garbage."""
    parser = Parser()
    frame = encode(101)
    got = parser.feed(b"hello" + frame + b"\x00\xff" + frame + b"world")
    assert len(got) == 2
    assert parser.stats.garbage_bytes == 12
    assert parser.stats.bytes_in == 12 + 2 * len(frame)


def test_lone_dollar_waits_then_counts_as_garbage() -> None:
    """A trailing '$' is kept until more bytes come, and flushed as garbage."""
    parser = Parser()
    assert parser.feed(b"$") == []
    assert parser.pending == 1
    assert parser.flush() == []
    assert parser.stats.garbage_bytes == 1
    assert parser.stats.truncated == 0


def test_reset_drops_buffered_bytes_without_counting() -> None:
    """reset() empties the buffer, keeps the counters, and the parser works afterwards."""
    wire = encode(108, b"\x01\x02\x03")
    parser = Parser()
    parser.feed(b"xx" + wire[:5])
    before = parser.stats
    parser.reset()
    assert parser.pending == 0
    assert parser.stats == before
    assert parser.feed(wire) == [Frame(108, b"\x01\x02\x03", "<")]
    assert parser.flush() == []
    assert parser.stats.truncated == 0


def test_stats_snapshot_and_bad_frames() -> None:
    """Stats are immutable snapshots; bad_frames sums checksum, oversize and truncated."""
    stats = ParserStats(checksum_errors=2, oversize=3, truncated=4)
    assert stats.bad_frames == 9
    parser = Parser(max_payload=1)
    snapshot = parser.stats
    parser.feed(encode(1, b"ab") + encode(1, b"a")[:-1])
    parser.flush()
    assert snapshot == ParserStats()
    assert parser.stats.bad_frames == 2
    with pytest.raises(AttributeError):
        snapshot.frames = 1  # type: ignore[misc]


# -- the fuzz script -------------------------------------------------------------------
def test_fuzz_script_runs(capsys: pytest.CaptureFixture[str]) -> None:
    """benchmarks/fuzz_parser.py passes on 200 000 bytes and prints a one-line summary."""
    namespace = runpy.run_path(str(FUZZ_SCRIPT))
    assert namespace["main"](["--bytes", "200000", "--seed", "7"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1
    assert re.search(r"\bchecksum_errors=\d+", lines[0])
    fed = re.search(r"\bbytes=(\d+)", lines[0])
    assert fed is not None
    assert int(fed.group(1)) >= 200_000
