"""The hoops acceptance over many seeds: `navlab demo hoops` flown and judged per seed.

Each seed moves and turns the course's hoops, and seeds the camera noise, the sensors and
the planner. Prints one JSON line per seed, then a summary line: seeds with every hoop
passed and no collision, plan time (median, max), path length ratio (median, max), hoop
pose errors (max), minimum clearance (min)::

    python benchmarks/hoops_seeds.py --seeds 20            # seeds 0..19, ~15 s each
    python benchmarks/hoops_seeds.py --first 10 --seeds 10 --planner bitstar
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from typing import Any

from navlab.apps.hoops_demo import run_hoops_demo
from navlab.errors import NavlabError


def run_seed(seed: int, planner: str) -> dict[str, Any]:
    """One seed's demo JSON without the per-leg details (an error is reported, not raised)."""
    try:
        out = run_hoops_demo(seed=seed, planner=planner).to_json()
    except NavlabError as err:
        return {"seed": seed, "error": str(err), "ok": False}
    out.pop("legs")
    out.pop("figures")
    return out


def summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts and medians over the seeds that planned."""
    flown = [r for r in runs if "error" not in r]

    def col(key: str) -> list[float]:
        return [float(r[key]) for r in flown]

    def spread(key: str) -> dict[str, float] | None:
        values = col(key)
        return {"median": statistics.median(values), "max": max(values)} if values else None

    offsets = [float(p["offset_m"] or 0.0) for r in flown for p in r["passes"]]
    return {
        "seeds": len(runs),
        "ok": sum(bool(r["ok"]) for r in runs),
        "not_planned": len(runs) - len(flown),
        "collisions": sum(int(r["collisions"]) for r in flown),
        "plan_time_s": spread("plan_time_s"),
        "path_len_ratio": spread("path_len_ratio"),
        "hoop_pose_err_m_max": max(col("hoop_pose_err_m"), default=None),
        "hoop_pose_err_deg_max": max(col("hoop_pose_err_deg"), default=None),
        "min_clearance_m": min(col("min_clearance_m"), default=None),
        "pass_offset_m_max": max(offsets, default=None),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the seeds; exit 1 unless at least 95 % of them were ok."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--seeds", type=int, default=20, help="number of seeds (default 20)")
    parser.add_argument("--planner", default="rrtstar", help="rrtstar, informed or bitstar")
    args = parser.parse_args(argv)
    runs = []
    for seed in range(args.first, args.first + args.seeds):
        run = run_seed(seed, args.planner)
        print(json.dumps(run), flush=True)
        runs.append(run)
    result = summary(runs)
    print(json.dumps({"summary": result}), flush=True)
    return 0 if result["ok"] >= 0.95 * len(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
