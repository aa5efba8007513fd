"""Fuzz the streaming MSP parser with random and mutated bytes.

Usage::

    python benchmarks/fuzz_parser.py [--bytes 2000000] [--seed 0]

Two phases share the byte budget, and both feed :class:`navlab.msp.Parser` in
random chunk sizes (1 byte to 4 KiB):

1. *Closed*: intact frames (v1, v1 jumbo, v2; some duplicated back to back)
   separated by runs of random bytes, header-like bytes and mutated frames
   (flipped bits, truncated, spliced). In each run every ``$`` whose candidate
   frame is not rejected within the run itself (it would reach into the next
   intact frame, or is valid by chance) is overwritten, so no run can hide a
   frame. The stream is cut into connections, each ending with an unfinished
   header that hides one more frame until the flush. Every intact frame must
   come back, in order, and the checksum/oversize/truncated/garbage counters
   must match an independent count.
2. *Raw*: the same kinds of segments without that precaution, plus pure random
   bytes, cut into connections that each end with a flush (so frames are also
   truncated). The parser must not raise and must give the same frames and
   counters as a second parser fed each connection at once. Intact frames that
   a bogus frame (valid by chance) swallowed are reported as ``lost_raw``, not
   asserted.

Prints one summary line and exits 0; a failed check raises (non-zero exit).
"""

from __future__ import annotations

import argparse
import random
import sys
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Final

from navlab.msp.framing import Direction, Frame, crc8_dvb_s2, xor_checksum
from navlab.msp.parser import Parser, ParserStats

MAX_PAYLOAD: Final = 1024
"""Parser limit: jumbo and v2 headers with mutated sizes often exceed it."""
MAX_CHUNK: Final = 4096
SMALL_CHUNK: Final = 8
MEDIUM_CHUNK: Final = 300
RUN_SEGMENTS: Final = 6
RAW_BLOCK: Final = 2048
CONNECTION_SEGMENTS: Final = 40
TAIL_PAYLOAD: Final = 100
DANGLING: Final = b"$M"
DUPLICATE_P: Final = 0.1
JUMBO_SIZE_BYTE: Final = 0xFF
DOLLAR: Final = ord("$")
V1_HEAD: Final = 5
V1_JUMBO_HEAD: Final = 7
V2_HEAD: Final = 8
DIRECTIONS: Final[tuple[Direction, ...]] = ("<", ">", "!")
HEADER_LIKE: Final = (b"$", b"$M", b"$X", b"$M<", b"$M>", b"$X<", b"$X>", b"$X!", b"$M!", b"$$M<")


def random_frame(rng: random.Random) -> Frame:
    version = rng.choice((1, 2))
    cmd = rng.randrange(256 if version == 1 else 0x10000)
    flag = rng.randrange(256) if version == 2 else 0
    size = rng.choice((0, rng.randrange(1, 32), rng.randrange(32, 320)))
    return Frame(cmd, rng.randbytes(size), rng.choice(DIRECTIONS), version, flag)


def flipped(rng: random.Random, wire: bytes) -> bytes:
    out = bytearray(wire)
    for _ in range(rng.randrange(1, 4)):
        out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
    return bytes(out)


def truncated(rng: random.Random, wire: bytes) -> bytes:
    return wire[: rng.randrange(1, len(wire))]


def spliced(rng: random.Random, wire: bytes) -> bytes:
    other = random_frame(rng).encode()
    return wire[: rng.randrange(1, len(wire))] + other[rng.randrange(len(other)) :]


def fake_header(rng: random.Random, _wire: bytes) -> bytes:
    head = rng.choice((b"$M", b"$X")) + rng.choice(DIRECTIONS).encode()
    return head + rng.randbytes(rng.randrange(1, 12))


def noise(rng: random.Random, _wire: bytes) -> bytes:
    data = bytearray(rng.randbytes(rng.randrange(1, 200)))
    for _ in range(rng.randrange(4)):
        at = rng.randrange(len(data) + 1)
        data[at:at] = rng.choice(HEADER_LIKE)
    return bytes(data)


MUTATIONS: Final[tuple[Callable[[random.Random, bytes], bytes], ...]] = (
    flipped,
    truncated,
    spliced,
    fake_header,
    noise,
)


def mutated_segment(rng: random.Random) -> bytes:
    return rng.choice(MUTATIONS)(rng, random_frame(rng).encode())


def rejection(buf: bytearray, i: int) -> str | None:
    """How the candidate at ``buf[i]`` is rejected using ``buf`` alone (None: it is not)."""
    n = len(buf)
    if i + 2 >= n:
        return None
    proto, direction = buf[i + 1], buf[i + 2]
    if proto not in b"MX" or direction not in b"<>!":
        return "skip"
    if proto == ord("M"):
        if i + V1_HEAD - 1 >= n:
            return None
        size, body = buf[i + 3], i + V1_HEAD
        if size == JUMBO_SIZE_BYTE:
            if i + V1_JUMBO_HEAD - 1 >= n:
                return None
            size, body = buf[i + 5] | buf[i + 6] << 8, i + V1_JUMBO_HEAD
        check: Callable[[bytearray], int] = xor_checksum
    else:
        if i + V2_HEAD - 1 >= n:
            return None
        size, body = buf[i + 6] | buf[i + 7] << 8, i + V2_HEAD
        check = crc8_dvb_s2
    if size > MAX_PAYLOAD:
        return "oversize"
    end = body + size
    if end >= n:
        return None
    return "checksum" if check(buf[i + 3 : end]) != buf[end] else None


def close_run(raw: bytes) -> tuple[bytes, Counter[str]]:
    """Overwrite each ``$`` of ``raw`` whose candidate frame is not rejected inside ``raw``."""
    buf = bytearray(raw)
    while True:
        kinds: dict[int, str | None] = {}
        at = buf.find(DOLLAR)
        while at >= 0:
            kinds[at] = rejection(buf, at)
            at = buf.find(DOLLAR, at + 1)
        open_at = [i for i, kind in kinds.items() if kind is None]
        if not open_at:
            return bytes(buf), Counter(kind for kind in kinds.values() if kind is not None)
        for i in open_at:
            buf[i] = 0


def chunks(rng: random.Random, stream: bytes) -> list[bytes]:
    out: list[bytes] = []
    pos = 0
    while pos < len(stream):
        limit = rng.choice((SMALL_CHUNK, MEDIUM_CHUNK, MAX_CHUNK))
        step = rng.randrange(1, limit + 1)
        out.append(stream[pos : pos + step])
        pos += step
    return out


def parse(parser: Parser, pieces: Sequence[bytes]) -> list[Frame]:
    frames: list[Frame] = []
    for piece in pieces:
        frames += parser.feed(piece)
    return frames + parser.flush()


def check(condition: bool, message: str) -> None:
    if not condition:
        raise AssertionError(message)


def hiding_tail(rng: random.Random) -> tuple[bytes, Frame]:
    """A connection's last bytes: an unfinished v1 header, a short frame it hides, then ``$M``.

    Until the flush the header waits for bytes that never come; the flush must count it
    as truncated, recover the hidden frame, and count the dangling ``$M`` (a header cut
    short) as truncated too.
    """
    hidden = Frame(rng.randrange(256), rng.randbytes(rng.randrange(TAIL_PAYLOAD)), "<")
    wire = hidden.encode()
    size = rng.choice([s for s in range(len(wire) + len(DANGLING), 255) if s != DOLLAR])
    cmd = rng.choice([c for c in range(256) if c != DOLLAR])
    head = b"$M" + rng.choice(DIRECTIONS).encode() + bytes((size, cmd))
    return head + wire + DANGLING, hidden


def closed_phase(rng: random.Random, budget: int) -> tuple[ParserStats, int, int]:
    """Intact frames between closed runs, over connections that end in a hiding tail.

    Every intact frame must be recovered and every counter must match. Returns the
    stats, the number of intact frames and the number of chunks fed.
    """
    parser = Parser(max_payload=MAX_PAYLOAD)
    kinds: Counter[str] = Counter()
    n_intact = n_chunks = garbage = size = connections = 0
    while size < budget:
        parts: list[bytes] = []
        intact: list[Frame] = []
        for _ in range(rng.randrange(1, CONNECTION_SEGMENTS)):
            run, run_kinds = close_run(
                b"".join(mutated_segment(rng) for _ in range(rng.randrange(RUN_SEGMENTS + 1)))
            )
            kinds += run_kinds
            frame = random_frame(rng)
            copies = 2 if rng.random() < DUPLICATE_P else 1
            parts += [run, *(frame.encode() for _ in range(copies))]
            intact += [frame] * copies
            garbage += len(run)
        tail, hidden = hiding_tail(rng)
        parts.append(tail)
        intact.append(hidden)
        garbage += len(tail) - len(hidden.encode())
        stream = b"".join(parts)
        pieces = chunks(rng, stream)
        recovered = parse(parser, pieces)
        check(recovered == intact, f"closed phase: {len(recovered)} frames out, {len(intact)} in")
        check(parser.pending == 0, "closed phase: bytes left after flush")
        connections += 1
        n_intact += len(intact)
        n_chunks += len(pieces)
        size += len(stream)
    stats = parser.stats
    check(stats.bytes_in == size, "closed phase: bytes_in")
    check(stats.frames == n_intact, "closed phase: frames")
    check(stats.garbage_bytes == garbage, f"closed phase: garbage {stats.garbage_bytes}/{garbage}")
    check(stats.checksum_errors == kinds["checksum"], "closed phase: checksum_errors")
    check(stats.oversize == kinds["oversize"], "closed phase: oversize")
    check(stats.truncated == 2 * connections, "closed phase: truncated")
    return stats, n_intact, n_chunks


def raw_phase(rng: random.Random, budget: int) -> tuple[ParserStats, int, int, int]:
    """Unclosed mutations and pure noise over several connections (a flush after each).

    Returns stats, intact frames sent, intact frames lost, chunks fed.
    """
    connections: list[bytes] = []
    intact: list[Frame] = []
    size = 0
    while size < budget:
        parts: list[bytes] = []
        for _ in range(rng.randrange(1, CONNECTION_SEGMENTS)):
            roll = rng.randrange(3)
            if roll == 0:
                piece = rng.randbytes(rng.randrange(1, RAW_BLOCK))
            elif roll == 1:
                piece = mutated_segment(rng)
            else:
                frame = random_frame(rng)
                intact.append(frame)
                piece = frame.encode()
            parts.append(piece)
            size += len(piece)
        connections.append(b"".join(parts))
    chunked, whole = Parser(max_payload=MAX_PAYLOAD), Parser(max_payload=MAX_PAYLOAD)
    recovered: list[Frame] = []
    n_chunks = 0
    for stream in connections:
        pieces = chunks(rng, stream)
        n_chunks += len(pieces)
        got = parse(chunked, pieces)
        check(got == parse(whole, [stream]), "raw phase: chunking changed the frames")
        recovered += got
    stats = chunked.stats
    check(stats == whole.stats, "raw phase: chunking changed the counters")
    check(stats.bytes_in == size, "raw phase: bytes_in")
    check(stats.garbage_bytes <= size, "raw phase: garbage_bytes")
    check(chunked.pending == 0, "raw phase: bytes left after flush")
    # Reported, not asserted: a mutated header right before an intact frame may be valid by chance.
    lost = (Counter(intact) - Counter(recovered)).total()
    return stats, len(intact), lost, n_chunks


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--bytes", type=int, default=2_000_000, help="bytes to feed (total)")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    closed_budget = args.bytes // 2
    a, intact_a, chunks_a = closed_phase(rng, closed_budget)
    b, intact_b, lost, chunks_b = raw_phase(rng, args.bytes - a.bytes_in)
    print(
        f"fuzz_parser: seed={args.seed} bytes={a.bytes_in + b.bytes_in} "
        f"chunks={chunks_a + chunks_b} intact={intact_a + intact_b} "
        f"intact_closed={intact_a} lost_raw={lost}/{intact_b} "
        f"frames={a.frames + b.frames} checksum_errors={a.checksum_errors + b.checksum_errors} "
        f"oversize={a.oversize + b.oversize} truncated={a.truncated + b.truncated} "
        f"garbage_bytes={a.garbage_bytes + b.garbage_bytes}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
