"""Soak: `navlab fly examples/sim.yaml --sim` for 10 minutes, watched from outside.

Memory (resident set) must not grow beyond 20 MB after the first minute, the thread
count must stay flat, and the RC stream's jitter (p99 of |interval − period| of the
frames the link sends) must stay within 10 ms in every minute. CI runs it as its own
step (``pytest -m soak``); the README's test command leaves it out (``-m "not soak"``
in the pytest options) to stay well under its time budget.

The simulated battery is made large (a real Pluto flies about 7 minutes) and the
mission is one long hover, so the ten minutes are one flight.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from navlab.files import read_yaml

pytestmark = [pytest.mark.slow, pytest.mark.soak, pytest.mark.timeout(900)]

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
HOVER_S = 595.0


def _status(pid: int) -> tuple[int, int]:
    """(resident set in kB, threads) of a running process, from /proc."""
    fields: dict[str, str] = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        fields[key] = value.strip()
    return int(fields["VmRSS"].split()[0]), int(fields["Threads"])


def test_ten_minutes_of_flight_do_not_leak(tmp_path: Path) -> None:
    """10 min of real-time flight: RSS growth ≤ 20 MB, threads flat, RC jitter p99 ≤ 10 ms."""
    arena = read_yaml(EXAMPLES / "sim.yaml", "arena file")
    sim = arena.setdefault("sim", {})
    sim.setdefault("battery", {})["capacity_mah"] = 20000.0
    (tmp_path / "arena.yaml").write_text(json.dumps(arena))
    mission = {
        "name": "soak",
        "kind": "hover",
        "waypoints": [{"position_m": [0.0, 0.0, 1.0]}],
        "hover_s": HOVER_S,
        "max_duration_s": HOVER_S + 60.0,
    }
    (tmp_path / "soak.yaml").write_text(json.dumps(mission))
    proc = subprocess.Popen(
        [
            sys.executable, "-m", "navlab", "fly", str(tmp_path / "arena.yaml"), "--sim",
            "--mission", str(tmp_path / "soak.yaml"), "--max-seconds", "660", "--json",
            "--no-record",  # 10 minutes at 120 fps would record gigabytes of images
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    samples: list[tuple[float, int, int]] = []
    t0 = time.monotonic()
    try:
        while proc.poll() is None:
            try:
                rss, threads = _status(proc.pid)
            except (FileNotFoundError, ProcessLookupError, KeyError):
                break
            samples.append((time.monotonic() - t0, rss, threads))
            time.sleep(5.0)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    result = json.loads(stdout)
    steady = [s for s in samples if 60.0 <= s[0] <= result["seconds"] - 10.0]
    base_rss = steady[0][1] if steady else 0
    growth_mb = (max(s[1] for s in steady) - base_rss) / 1024.0 if steady else float("nan")
    thread_counts = {s[2] for s in steady}
    link = result["links"][0]
    per_minute = link["rc_jitter_p99_per_minute_ms"]
    print(
        f"soak: {result['seconds']:.0f} s; RSS {base_rss / 1024:.0f} MB at 1 min, growth "
        f"{growth_mb:.1f} MB; threads {sorted(thread_counts)}; RC jitter p99 per minute "
        f"{per_minute} ms (whole run {link['rc_jitter_p99_ms']} ms); {result['frames']} frames, "
        f"{result['dropped']} dropped; hold {result['hold_rms_xy_m']} m"
    )
    assert result["seconds"] > 590.0  # take-off, 595 s of hover, landing
    assert result["landed"] == [True]
    assert result["land_reason"] == ["mission complete"]
    assert len(steady) > 50
    assert growth_mb <= 20.0, f"RSS grew {growth_mb:.1f} MB after the first minute"
    assert len(thread_counts) == 1, f"thread count changed: {sorted(thread_counts)}"
    assert len(per_minute) >= 9
    assert max(per_minute) <= 10.0, per_minute
    assert link["dead_connections"] == 0
