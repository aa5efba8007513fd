"""What a real-time flight recorded: :class:`RealtimeResult`, and the compact :class:`Record`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from navlab.control.response import rms
from navlab.missions import MissionEvent
from navlab.msp import LinkHealth
from navlab.runtime.flight_metrics import hold_mask
from navlab.runtime.pipeline import COMPUTE_STAGES
from navlab.runtime.swarm_metrics import formation_rms, min_separation

__all__ = ["RealtimeResult", "Record"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class RealtimeResult:
    """What a real-time flight recorded.

    Attributes
    ----------
    seconds : float
        Wall-clock duration, s.
    frames : int
    dropped : int
        Frames the source dropped or the loop skipped.
    t_s : ndarray of shape (F,)
        Frame times since the start, s.
    estimate_m, setpoint_m : ndarray of shape (F, N, 3)
        Estimates and setpoints (NaN: none), m.
    truth_m : ndarray of shape (F, N, 3) or None
        The simulated truth (``--sim`` only), m.
    phase : ndarray of shape (F, N), object
    compute_s : ndarray of shape (F, 5)
        Wall-clock time of each compute stage, s.
    events : tuple of (drone, MissionEvent)
    link_lost : tuple of bool
        Each link ended disconnected or without telemetry.
    landed : tuple of bool
        Each drone reported disarmed at the end.
    interrupted : bool
        The run was stopped (Ctrl-C, SIGTERM) before its missions ended.
    emergency : bool
        The motors were cut by an emergency stop.
    camera_stalls : int
        Times the camera delivered no frame for longer than its timeout.
    completed : tuple of bool
        Each drone's mission ran to its end (not cut short by a safety landing, a
        stop or the time limit).
    land_reason : tuple of str or None
        Why each drone landed ("mission complete", "time", "stopped", or the safety
        reason: "marker lost for 2.5 s", "link lost", ...), None if it did not.
    link_health : tuple of LinkHealth
        Each link at the end of the run (reconnections, RC stream jitter, faults).
    """

    seconds: float
    frames: int
    dropped: int
    t_s: FloatArray
    estimate_m: FloatArray
    setpoint_m: FloatArray
    truth_m: FloatArray | None
    phase: NDArray[np.object_]
    compute_s: FloatArray
    events: tuple[tuple[int, MissionEvent], ...]
    link_lost: tuple[bool, ...]
    landed: tuple[bool, ...]
    interrupted: bool = False
    emergency: bool = False
    camera_stalls: int = 0
    completed: tuple[bool, ...] = ()
    land_reason: tuple[str | None, ...] = ()
    link_health: tuple[LinkHealth, ...] = ()

    def formation_rms_m(self, settle_s: float = 3.0) -> float | None:
        """RMS distance of every drone from its setpoint while all of them fly, m.

        From ``settle_s`` after the first frame in which every drone flies; the truth
        (on hardware: the estimates). None with one drone or without such frames.
        """
        if self.setpoint_m.shape[1] < 2:
            return None
        flying = np.all(self.phase == "fly", axis=1)
        if not flying.any():
            return None
        window = flying & (self.t_s >= self.t_s[np.argmax(flying)] + settle_s)
        pos = self.truth_m if self.truth_m is not None else self.estimate_m
        return formation_rms(pos, self.setpoint_m, window)

    def hold_rms_m(self, drone: int = 0, settle_s: float = 3.0) -> tuple[float, float]:
        """RMS hold error (horizontal, vertical), m.

        The truth (on hardware: the estimate) against setpoints held ``settle_s`` or longer
        (:func:`~navlab.runtime.flight_metrics.hold_mask`); NaN without a hold.
        """
        pos = (self.truth_m if self.truth_m is not None else self.estimate_m)[:, drone]
        sp = self.setpoint_m[:, drone]
        held = hold_mask(self.t_s, sp, self.phase[:, drone] == "fly", settle_s)
        if not held.any():
            return float("nan"), float("nan")
        err = pos[held] - sp[held]
        return rms(np.hypot(err[:, 0], err[:, 1])), rms(err[:, 2])

    def to_json(self) -> dict[str, Any]:
        """JSON-ready summary."""
        med = np.median(self.compute_s, axis=0) if len(self.compute_s) else np.zeros(5)
        hold_xy, hold_z = self.hold_rms_m()
        formation = self.formation_rms_m()
        separation = None if self.truth_m is None else min_separation(self.truth_m)
        loc = None
        if self.truth_m is not None:
            airborne = np.isin(self.phase[:, 0], ("fly", "hold"))
            err = np.linalg.norm(self.estimate_m[airborne, 0] - self.truth_m[airborne, 0], axis=1)
            loc = round(float(err.mean()), 4) if err.size else None
        return {
            "seconds": round(self.seconds, 2),
            "frames": self.frames,
            "dropped": self.dropped,
            "dropped_pct": round(100.0 * self.dropped / max(self.frames + self.dropped, 1), 3),
            "rc_jitter_ms": {"p95": [_ms(h.rc_jitter_p95_s) for h in self.link_health]},
            "hold_rms_xy_m": None if not np.isfinite(hold_xy) else round(hold_xy, 4),
            "hold_rms_z_m": None if not np.isfinite(hold_z) else round(hold_z, 4),
            "loc_err_mean_m": loc,
            "formation_rms_m": None if formation is None else round(formation, 4),
            "min_separation_m": None if separation is None else round(separation, 4),
            "compute_ms": {
                s: round(1e3 * float(v), 4) for s, v in zip(COMPUTE_STAGES, med, strict=True)
            },
            "events": [
                {"drone": i, "t_s": round(e.t_s, 3), "kind": e.kind, "detail": e.detail}
                for i, e in self.events
            ],
            "link_lost": list(self.link_lost),
            "landed": list(self.landed),
            "interrupted": self.interrupted,
            "emergency": self.emergency,
            "camera_stalls": self.camera_stalls,
            "completed": list(self.completed),
            "land_reason": list(self.land_reason),
            "links": [_link_json(h) for h in self.link_health],
        }


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else round(1e3 * seconds, 3)


def _link_json(h: LinkHealth) -> dict[str, Any]:
    """One link's ``links[]`` entry of ``navlab fly --json``."""
    return {
        "rtt_ms": _ms(h.rtt_s),
        "reconnects": h.reconnects,
        "dead_connections": h.dead_connections,
        "dropped_commands": h.dropped_commands,
        "faults": h.faults,
        "rc_jitter_p95_ms": _ms(h.rc_jitter_p95_s),
        "rc_jitter_p99_ms": _ms(h.rc_jitter_p99_s),
        "rc_jitter_p99_per_minute_ms": [_ms(v) for v in h.rc_jitter_p99_per_window_s],
    }


class Record:
    """The flight record in numpy blocks (about 150 bytes a frame for one drone).

    A 10-minute flight at 120 fps is 72 000 frames: Python lists of small arrays would
    take ~50 MB; these blocks take ~10 MB.
    """

    BLOCK = 4096

    def __init__(self, n: int, stages: int) -> None:
        self.n = n
        self.stages = stages
        self._blocks: list[tuple[FloatArray, ...]] = []
        self._phases: list[NDArray[np.int8]] = []
        self._k = self.BLOCK
        self._truth = False
        self._names: dict[str, int] = {}

    def add(
        self,
        t_s: float,
        *,
        est: list[Any],
        sp: list[Any],
        truth: FloatArray | None,
        phases: list[str],
        compute: list[float],
    ) -> None:
        """Record one frame.

        Its time (s), per-drone estimates and setpoints (m), the truth when simulated
        (N, 3), the phases and the compute time of each stage (s).
        """
        if self._k == self.BLOCK:
            b, n = self.BLOCK, self.n
            self._blocks.append(
                (
                    np.empty(b),
                    np.empty((b, n, 3)),
                    np.empty((b, n, 3)),
                    np.full((b, n, 3), np.nan),
                    np.empty((b, self.stages)),
                )
            )
            self._phases.append(np.empty((b, n), np.int8))
            self._k = 0
        t, e, s, tr, c = self._blocks[-1]
        k = self._k
        t[k] = t_s
        e[k] = est
        s[k] = sp
        if truth is not None:
            tr[k] = truth
            self._truth = True
        c[k] = compute
        self._phases[-1][k] = [self._names.setdefault(p, len(self._names)) for p in phases]
        self._k += 1

    def arrays(
        self,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, NDArray[Any], FloatArray]:
        """Times (F,), estimates, setpoints, truth (F, N, 3), phases (F, N), compute (F, S)."""
        if not self._blocks:
            z = np.zeros((0, self.n, 3))
            phases = np.zeros((0, self.n), dtype=object)
            return np.zeros(0), z, z.copy(), None, phases, np.zeros((0, self.stages))
        cut = [self.BLOCK] * (len(self._blocks) - 1) + [self._k]
        parts = [tuple(a[:m] for a in blk) for blk, m in zip(self._blocks, cut, strict=True)]
        t, e, s, tr, c = (np.concatenate([p[j] for p in parts]) for j in range(5))
        names = np.array(sorted(self._names, key=self._names.__getitem__), dtype=object)
        codes = np.concatenate([p[:m] for p, m in zip(self._phases, cut, strict=True)])
        return t, e, s, (tr if self._truth else None), names[codes], c
