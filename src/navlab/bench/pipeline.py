"""``navlab bench pipeline``: per-stage compute of the closed loop with N drones.

For each drone count the drones take off from a grid under the paper's camera and hold
1 m in lockstep; the stages of every frame in which all of them fly (detect,
identify, estimate, control, encode: wall clock, this machine) are collected and their
medians reported, with ``compute_ms`` the median of the per-frame sums. The paper's
multi-drone figures for comparison: identification 27 ms, PID 100 ms per frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from navlab.apps.formation_demo import formation_arena
from navlab.missions import MissionSpec
from navlab.runtime.flight import fly_lockstep
from navlab.runtime.pipeline import COMPUTE_STAGES

__all__ = ["PipelineBench", "bench_pipeline"]

PAPER_MS = {"identify": 27.0, "control": 100.0}
"""The paper's per-frame identification and PID times with three drones, ms."""


@dataclass(frozen=True, slots=True)
class PipelineBench:
    """Results of :func:`bench_pipeline` (field names are a JSON contract).

    Attributes
    ----------
    drones : dict
        By drone count (``"10"``): the median of each of
        :data:`~navlab.runtime.pipeline.COMPUTE_STAGES` and ``compute_ms`` per frame, ms,
        and ``frames`` (how many frames the medians are over).
    """

    drones: dict[str, dict[str, float]]

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {"drones": self.drones, "paper_ms": PAPER_MS}


def bench_pipeline(
    counts: Sequence[int] = (1, 3, 10, 30),
    *,
    hold_s: float = 4.0,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> PipelineBench:
    """Fly ``counts`` drones (each count in turn) and time the pipeline's stages.

    Raises
    ------
    ValueError
        A count outside 1..50.
    """
    out: dict[str, dict[str, float]] = {}
    for n in counts:
        if not 1 <= n <= 50:
            raise ValueError(f"drone counts must be within 1..50, got {n}")
        arena = formation_arena(n)
        missions = [
            MissionSpec.hover((d.start_m[0], d.start_m[1], 1.0), hold_s) for d in arena.drones
        ]
        if progress is not None:
            progress(f"{n} drones")
        log = fly_lockstep(arena, missions, seed=seed, max_seconds=hold_s + 20.0)
        flying = np.all(log.phase == "fly", axis=1)
        rows = log.compute_s[flying] if flying.any() else log.compute_s
        med = np.median(rows, axis=0) * 1e3
        entry = {name: round(float(v), 4) for name, v in zip(COMPUTE_STAGES, med, strict=True)}
        entry["compute_ms"] = round(float(np.median(rows.sum(axis=1))) * 1e3, 4)
        entry["frames"] = int(rows.shape[0])
        out[str(n)] = entry
    return PipelineBench(out)
