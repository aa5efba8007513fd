"""The simulated overhead camera: renders a real-time simulated world at the camera's rate."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from navlab.sim.render import Renderer
from navlab.sim.world import World
from navlab.vision.sources import Frame

__all__ = ["SimulatedCamera"]

FloatArray = NDArray[np.float64]


class SimulatedCamera:
    """A frame source that renders a real-time simulated world at the camera's rate.

    Frames are stamped with ``time.monotonic()`` at the instant the scene is taken (the
    clock the TCP links stamp telemetry with), and carry the world's truth for
    evaluation (:attr:`last_truth`).

    Parameters
    ----------
    world : World
        Advanced in real time by a :class:`PlutoServer`.
    lock : threading.Lock
        The server's lock around the world.
    renderer : Renderer
    seed : int
        Camera noise seed.
    stall_after_s : float, optional
        Stop delivering frames this long after the camera was made, s: :meth:`read`
        then blocks until :meth:`close`, as a hung USB camera's driver does (to rehearse
        the runtime's camera watchdog).
    """

    def __init__(
        self,
        world: World,
        lock: threading.Lock,
        renderer: Renderer,
        *,
        seed: int = 0,
        stall_after_s: float | None = None,
    ) -> None:
        self.world = world
        self.lock = lock
        self.renderer = renderer
        self.period_s = 1.0 / renderer.camera.fps
        self._rng = np.random.default_rng(seed)
        self._seq = 0
        self._next = time.monotonic()
        self._dropped = 0
        self.last_truth: FloatArray = np.zeros((world.n, 3))
        self.last_sim_time_s = 0.0
        self._stall_at = None if stall_after_s is None else self._next + stall_after_s
        self._closed = threading.Event()

    @property
    def dropped(self) -> int:
        """Frame periods skipped because the loop fell behind."""
        return self._dropped

    def read(self) -> Frame | None:
        """Wait for the next frame period, then take the scene and render it."""
        now = time.monotonic()
        if self._stall_at is not None and now >= self._stall_at:
            self._closed.wait()  # hung: nothing until the camera is closed
            return None
        if now < self._next:
            time.sleep(self._next - now)
        else:
            late = int((now - self._next) / self.period_s)
            self._dropped += late
            self._seq += late
            self._next += late * self.period_s
        self._next += self.period_s
        with self.lock:
            t = time.monotonic()
            scene = self.world.scene()
            self.last_truth = self.world.marker_positions().copy()
            self.last_sim_time_s = self.world.time_s
        image = self.renderer.render(scene, self._rng).image
        frame = Frame(image, self._seq, t, "simulated camera")
        self._seq += 1
        return frame

    def close(self) -> None:
        """Release a stalled :meth:`read`."""
        self._closed.set()

    def __iter__(self) -> Iterator[Frame]:
        """Frames forever."""
        while True:
            frame = self.read()
            if frame is None:
                return
            yield frame
