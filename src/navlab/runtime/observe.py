"""What a runner shows an observer (a recorder, the live view): every step of the loop.

Both runners (:func:`~navlab.runtime.flight.fly_lockstep` and
:func:`~navlab.runtime.realtime.fly_realtime`) hand a :class:`FlightObserver` one
:class:`Step` per pipeline step, with everything the step was given (the frame, each
drone's telemetry, the time, the aborts and latency changes applied around it) and what
it produced. Given the same inputs in the same order, :class:`~navlab.runtime.pipeline.
Pipeline` produces the same outputs, which is what ``navlab replay`` checks.

An observer runs on the loop's thread: :meth:`FlightObserver.step` must only hand the
values on (a queue) and return; the work of encoding and sending happens elsewhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from navlab.missions import MissionSpec
from navlab.msp import LinkHealth, RcCommand, Telemetry
from navlab.runtime.pipeline import FlightConfig, FrameResult
from navlab.vision.sources import Frame

__all__ = ["FlightObserver", "Step"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Step:
    """One step of the loop: its inputs and its result.

    Attributes
    ----------
    frame : Frame or None
        The processed frame (its ``t_s`` on the run's clock), or None for a step the
        loop ran without one (:meth:`~navlab.runtime.pipeline.Pipeline.coast`).
    t_s : float
        The step's time on the run's clock (the frame's capture time), s.
    now_s : float or None
        The ``now_s`` the pipeline was given (None: its default, ``t_s``), s.
    telemetry : tuple of (Telemetry or None)
        Each drone's telemetry as the pipeline got it (run's clock).
    result : FrameResult
    aborts : tuple of (int, str)
        Aborts applied just before the step: (drone, reason); drone -1 is every drone.
    latency_after_s : tuple of (float or None)
        Each drone's one-way link latency handed to the pipeline after the step
        (:meth:`~navlab.runtime.pipeline.Pipeline.set_link_latency`), s; None: none.
    truth_m : ndarray of shape (N, 3) or None
        The simulator's true marker positions at the frame, m (simulated runs only).
    link_health : tuple of LinkHealth
        Each link's health read during the step (real-time runs; empty in lockstep).
    """

    frame: Frame | None
    t_s: float
    now_s: float | None
    telemetry: tuple[Telemetry | None, ...]
    result: FrameResult
    aborts: tuple[tuple[int, str], ...] = ()
    latency_after_s: tuple[float | None, ...] = ()
    truth_m: FloatArray | None = None
    link_health: tuple[LinkHealth, ...] = ()


class FlightObserver(Protocol):
    """Receives a flight as it happens (see the module's notes on threads)."""

    def begin(self, config: FlightConfig, missions: Sequence[MissionSpec]) -> None:
        """The loop's configuration and missions, before the first step."""

    def step(self, step: Step) -> None:
        """One step of the loop (the loop's thread)."""

    def rc_sent(self, drone: int, t_s: float, rc: RcCommand) -> None:
        """An RC frame left for ``drone`` at ``t_s`` (run's clock, s); the link's thread."""
