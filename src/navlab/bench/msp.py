"""``navlab bench msp``: cost of encoding an RC frame and throughput of the stream parser.

The paper's ROS driver spent 190 ms per MSP packet; targets here are ≤ 10 µs to
encode one SET_RAW_RC frame and ≥ 2 MB/s of parsed telemetry.
"""

from __future__ import annotations

import random
import statistics
import time
from dataclasses import asdict, dataclass

from navlab.bench.timing import median_time_s
from navlab.msp import RcCommand, encode
from navlab.msp.messages import Altitude, Analog, Attitude, RcChannels, Status, rc_frame
from navlab.msp.parser import Parser

__all__ = ["MspBench", "bench_msp", "telemetry_stream"]


@dataclass(frozen=True, slots=True)
class MspBench:
    """Results of :func:`bench_msp` (field names are a JSON contract).

    Attributes
    ----------
    encode_us : float
        Median µs to build one SET_RAW_RC frame from an :class:`RcCommand`
        (:func:`~navlab.msp.messages.rc_frame`, what the link's writer does per tick).
    parse_mb_s : float
        Median parser throughput on a telemetry reply stream, MB/s (10⁶ bytes).
    parse_garbage_mb_s : float
        Same with 10 % random garbage interleaved.
    stream_bytes : int
        Size of the parsed stream, bytes.
    repeats : int
    """

    encode_us: float
    parse_mb_s: float
    parse_garbage_mb_s: float
    stream_bytes: int
    repeats: int

    def to_json(self) -> dict[str, float | int]:
        """JSON-ready dict."""
        return asdict(self)


def telemetry_stream(n_bytes: int, *, garbage: float = 0.0, seed: int = 0) -> bytes:
    """A realistic reply stream (attitude, altitude, analog, RC, status, acks) of ≈ ``n_bytes``."""
    rng = random.Random(seed)
    frames = [
        encode(108, Attitude(0.01, -0.02, 1.0).to_payload(), direction=">"),
        encode(109, Altitude(1.23, 0.05).to_payload(), direction=">"),
        encode(110, Analog(3.9, 120, 1023, 4.5).to_payload(), direction=">"),
        encode(105, RcChannels((1500,) * 8).to_payload(), direction=">"),
        encode(101, Status(None, 384, 0, 7, 11).to_payload(), direction=">"),
        encode(200, direction=">"),
    ]
    out = bytearray()
    while len(out) < n_bytes:
        out += rng.choice(frames)
        if garbage and rng.random() < garbage * 2:
            out += rng.randbytes(rng.randint(1, 16))
    return bytes(out)


def _parse_mb_s(stream: bytes, repeats: int, chunk: int = 4096) -> float:
    rates = []
    for _ in range(repeats):
        parser = Parser()
        t0 = time.perf_counter()
        for i in range(0, len(stream), chunk):
            parser.feed(stream[i : i + chunk])
        rates.append(len(stream) / (time.perf_counter() - t0) / 1e6)
    return statistics.median(rates)


def bench_msp(*, repeats: int = 7, stream_bytes: int = 1_000_000) -> MspBench:
    """Measure encode time and parse throughput (medians over ``repeats``)."""
    rc = RcCommand.armed_neutral().with_sticks(roll=1512, pitch=1488, throttle=1530)
    encode_s = median_time_s(lambda: rc_frame(rc), number=20_000, repeats=repeats)
    clean = telemetry_stream(stream_bytes)
    dirty = telemetry_stream(stream_bytes, garbage=0.1, seed=1)
    return MspBench(
        encode_us=round(encode_s * 1e6, 3),
        parse_mb_s=round(_parse_mb_s(clean, repeats), 3),
        parse_garbage_mb_s=round(_parse_mb_s(dirty, repeats), 3),
        stream_bytes=len(clean),
        repeats=repeats,
    )
