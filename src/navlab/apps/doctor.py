"""``navlab doctor``: check the installation and warm every compiled kernel.

:func:`run_doctor` checks Python, the packages, camera devices, the numba kernel cache
(warming it with :func:`~navlab.apps.warm.warm_kernels` when cold, then flying a short
lockstep hover from it) and a detection on a rendered frame.
"""

from __future__ import annotations

import glob
import importlib
import importlib.metadata
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from navlab.apps.flight_demo import paper_arena
from navlab.apps.render import render_arena
from navlab.apps.warm import KERNELS, kernel_cache, warm_kernels
from navlab.missions import MissionSpec
from navlab.runtime.flight import fly_lockstep
from navlab.vision.whycon import WhyconConfig, WhyconDetector

__all__ = ["Check", "DoctorReport", "run_doctor"]

#: Distribution names of the dependencies, and of each extra's packages.
REQUIRED = (
    "numpy", "numba", "opencv-python-headless", "scipy", "matplotlib", "pydantic", "PyYAML",
    "typer", "rich",
)  # fmt: skip
EXTRAS = {
    "plan": ("ompl",),
    "bus": ("eclipse-zenoh", "rosbags"),
    "viz": ("foxglove-sdk", "mcap"),
}


@dataclass(frozen=True, slots=True)
class Check:
    """One check of ``navlab doctor``.

    Attributes
    ----------
    name : str
    ok : bool
        False fails the doctor (exit 1); optional pieces that are absent stay ok.
    detail : str
        What was found, for humans.
    seconds : float
        Wall time of the check, s.
    """

    name: str
    ok: bool
    detail: str
    seconds: float


@dataclass(frozen=True, slots=True)
class DoctorReport:
    """Every check, in order."""

    checks: tuple[Check, ...]

    @property
    def ok(self) -> bool:
        """True when every check passed."""
        return all(c.ok for c in self.checks)

    def to_json(self) -> dict[str, Any]:
        """``{"ok", "checks": [{"name", "ok", "detail", "seconds"}]}``."""
        return {
            "ok": self.ok,
            "checks": [
                {"name": c.name, "ok": c.ok, "detail": c.detail, "seconds": round(c.seconds, 3)}
                for c in self.checks
            ],
        }


def _python() -> tuple[bool, str]:
    v = sys.version_info
    return v >= (3, 11), f"Python {v.major}.{v.minor}.{v.micro} ({sys.executable})"


def _packages() -> tuple[bool, str]:
    found, absent = [], []
    for dist in REQUIRED:
        try:
            found.append(f"{dist} {importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            absent.append(dist)
    extras = []
    for extra, dists in EXTRAS.items():
        have = []
        for dist in dists:
            try:
                importlib.metadata.version(dist)
                have.append(dist)
            except importlib.metadata.PackageNotFoundError:
                pass
        extras.append(f"{extra}: {'yes' if len(have) == len(dists) else 'no'}")
    detail = ", ".join(found) + "; extras " + ", ".join(extras)
    if absent:
        detail = "missing " + ", ".join(absent) + "; " + detail
    return not absent, detail


def _cameras() -> tuple[bool, str]:
    devices = sorted(glob.glob("/dev/video*"))
    if not devices:
        return True, "no /dev/video* devices (fine for the simulator)"
    opened = []
    for dev in devices:
        cap = cv2.VideoCapture(dev)
        try:
            if cap.isOpened():
                opened.append(dev)
        finally:
            cap.release()
    return True, f"{len(devices)} device(s) {', '.join(devices)}; opened: {', '.join(opened)}"


def _warm_flight() -> tuple[bool, str]:
    before = kernel_cache()
    compile_s = warm_kernels()  # the two-process compile when cold; a no-op when warm
    log = fly_lockstep(paper_arena(), [MissionSpec.hover(seconds=1.0)], seed=0, max_seconds=6.0)
    after = kernel_cache()
    airborne = float(log.truth_m[:, 0, 2].max()) if log.n else 0.0
    state = "were cached" if before.warm else f"compiled now in {compile_s:.0f} s"
    frames = int(log.t_s.size)
    ok = frames > 0 and airborne > 0.3 and after.warm
    return ok, (
        f"{frames} frames, climbed to {airborne:.2f} m; kernels {state} "
        f"({len(after.cached)}/{len(KERNELS)} cached in {after.path})"
    )


def _quick_detect() -> tuple[bool, str]:

    with tempfile.TemporaryDirectory(prefix="navlab-doctor-") as tmp:
        result = render_arena(None, out=Path(tmp) / "frame.png", seed=0)
        image = cv2.imread(str(result.image_path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        return False, f"could not read back the rendered frame {result.image_path}"
    truth = np.array([m["center_px"] for m in result.markers if m["visible"]])
    found = WhyconDetector(WhyconConfig(max_markers=len(result.markers) + 2)).detect(
        np.asarray(image, dtype=np.uint8)
    )
    miss_px = [float(np.min(np.hypot(*(truth - d.center_px).T))) for d in found]
    worst = max(miss_px, default=float("nan"))
    # a sanity check of the install, not a benchmark: every detection is a true marker
    ok = 2 * len(found) >= len(truth) and worst < 1.0
    return ok, (
        f"{len(found)} of {len(truth)} visible markers of the demo arena found, "
        f"each within {worst:.2f} px of the truth"
    )


def run_doctor(*, report: Callable[[Check], None] | None = None) -> DoctorReport:
    """Run every check (the flight warms the kernel cache); ``report`` sees each as it ends."""
    steps: list[tuple[str, Callable[[], tuple[bool, str]]]] = [
        ("python", _python),
        ("packages", _packages),
        ("cameras", _cameras),
        ("lockstep flight (warms the kernels)", _warm_flight),
        ("detect a rendered frame", _quick_detect),
    ]
    checks = []
    for name, fn in steps:
        t0 = time.perf_counter()
        try:
            ok, detail = fn()
        except Exception as err:  # a doctor reports what broke, whatever it is
            ok, detail = False, f"{type(err).__name__}: {err}"
        check = Check(name, ok, detail, time.perf_counter() - t0)
        checks.append(check)
        if report is not None:
            report(check)
    return DoctorReport(tuple(checks))
