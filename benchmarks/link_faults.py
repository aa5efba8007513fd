"""Measure how a DroneLink handles a silent Wi-Fi and a bogus header, through the fault proxy.

Usage (from the repository root)::

    python benchmarks/link_faults.py [--repeats 5] [--stall 3.0] [--json]

Each repeat serves one virtual Pluto on loopback behind :class:`tests.faults.proxy.FaultProxy`,
opens a link, streams RC, then stalls the path for ``--stall`` seconds and resumes it. It
records how long the link took to declare the connection dead, how many RC frames of the
dead connection reached the drone after the path returned, how long until the link was
connected again, and the longest gap in telemetry around a v2 header announcing 4000 bytes.
Prints medians and ranges over the repeats (the machines are shared and noisy).
"""

from __future__ import annotations

import argparse
import json
import statistics
import struct
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.faults

from tests.faults.proxy import FaultProxy
from tests.faults.watch import AttitudeTimes

from navlab.msp import DroneLink, LinkConfig, RcCommand
from navlab.sim import Fleet, PlutoServer


def _until(predicate: object, timeout_s: float) -> float:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if predicate():  # type: ignore[operator]
            return time.monotonic() - t0
        time.sleep(0.002)
    return float("nan")


def one_run(stall_s: float, seed: int) -> dict[str, float]:
    """One stall and one bogus header; seconds and counts."""
    fleet = Fleet([(0.0, 0.0, 0.0)])
    config = LinkConfig(disarm_hold_s=0.1, land_timeout_s=2.0)
    with (
        PlutoServer(fleet, base_port=0) as server,
        FaultProxy(("127.0.0.1", server.ports[0]), seed=seed) as proxy,
        DroneLink(proxy.address, config) as link,
    ):
        link.set_rc(RcCommand.disarmed().with_sticks(roll=1400))
        time.sleep(0.5)
        proxy.stall()
        notice = _until(lambda: not link.health.connected, stall_s)
        time.sleep(max(stall_s - notice, 0.0))
        back_at = time.monotonic()
        proxy.resume()
        back = _until(lambda: link.health.connected, 5.0)
        time.sleep(0.3)
        stale = len(proxy.rc_frames(conn=0, after_s=back_at))
        with AttitudeTimes(link) as watch:
            time.sleep(0.3)
            proxy.inject(b"$X>\x00\x6c\x00" + struct.pack("<H", 4000))
            time.sleep(0.5)
        gap = max(watch.gaps())
        return {
            "notice_s": notice,
            "stale_rc_frames": float(stale),
            "back_s": back,
            "header_gap_s": gap,
            "rtt_ms": 1e3 * (link.health.rtt_s or float("nan")),
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--stall", type=float, default=3.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    runs = [one_run(args.stall, seed) for seed in range(args.repeats)]
    summary = {
        key: {
            "median": round(statistics.median(r[key] for r in runs), 4),
            "min": round(min(r[key] for r in runs), 4),
            "max": round(max(r[key] for r in runs), 4),
        }
        for key in runs[0]
    }
    if args.json:
        print(json.dumps({"repeats": args.repeats, "stall_s": args.stall, **summary}))
        return
    for key, v in summary.items():
        print(f"{key:16s} median {v['median']:8.4f}  [{v['min']:.4f}, {v['max']:.4f}]")


if __name__ == "__main__":
    main()
