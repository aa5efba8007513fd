"""Regenerate every figure in docs/img/ from the code, and the manifest docs/img/figures.json.

Run from a checkout with navlab installed from it (``pip install -e .``) or on
``PYTHONPATH=src``::

    python docs/make_figures.py            # about a minute once numba's kernels are cached

Every figure comes from the function the command line uses, with seed 0:

- ``drift.png``: ``navlab demo drift --seconds 10 --seed 0``;
- ``hold.png``, ``steps.png``: ``navlab demo hover|waypoints --seed 0``;
- ``tune_relay_x.png``, ``tune_step_x_h2.png``: ``navlab tune --sim --axis x --seed 0
  --out DIR`` (its ``relay_x.png`` and ``step_x_h2.png``; only the h2 rule and the defaults
  are flown here, and every flight of a tune is seeded alike, so they are the same flights);
- ``sim_frame.png``: ``navlab sim render --out sim_frame.png`` (the demo arena);
- ``landing_top.png``, ``landing_profile.png``: ``navlab demo landing --trials 1 --seed 0``
  (its first trial's figures);
- ``hoops_top.png``: ``navlab demo hoops --seed 0`` (its ``hoops_top.png``).

The manifest records, per figure, what it says (title, axis labels, legend entries, x
range: :func:`navlab.viz.figures.figure_spec`), the SHA-256 of the PNG written, and the
fingerprints of the sources it depends on, in two tiers: ``code``, the modules that draw
it and compute its data (``navlab.viz``, the apps module, the renderer for the frame, and
this script), and ``stack``, the rest of what those modules import (the loop, control,
simulator, vision, ...). ``tests/docs/test_figures.py`` fails when a ``code`` file changed
since the last run and reports (as a skip) a changed ``stack`` file.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

import navlab
from navlab.apps.course import hoops_figure
from navlab.apps.drift_demo import drift_demo_figure, run_drift_demo
from navlab.apps.flight_demo import flight_figures, paper_arena, run_flight_demo
from navlab.apps.hoops_demo import hoops_arena, run_hoops_demo
from navlab.apps.landing_demo import landing_figures, run_landing_demo
from navlab.apps.render import render_arena
from navlab.apps.tune import run_tune, tune_figures
from navlab.viz.figures import figure_spec, save_figure
from navlab.viz.provenance import file_sha256, module_closure

DOCS = Path(__file__).resolve().parent
REPO = DOCS.parent
SRC = REPO / "src"
IMG = DOCS / "img"
MANIFEST = "figures.json"
SEED = 0
REGENERATE = "python docs/make_figures.py"


@dataclass(frozen=True, slots=True)
class DocFigure:
    """One figure of docs/img and where it comes from.

    Attributes
    ----------
    file : str
        Its name in docs/img (README links it).
    command : str
        The command line that makes the same figure.
    module : str
        The apps module that computes its data and draws it (through ``navlab.viz``).
    draws : tuple of str
        Further modules whose code draws it (the renderer for a camera frame).
    """

    file: str
    command: str
    module: str
    draws: tuple[str, ...] = ()


FIGURES = (
    DocFigure("drift.png", "navlab demo drift --seconds 10 --seed 0", "navlab.apps.drift_demo"),
    DocFigure("hold.png", "navlab demo hover --seed 0", "navlab.apps.flight_demo"),
    DocFigure("steps.png", "navlab demo waypoints --seed 0", "navlab.apps.flight_demo"),
    DocFigure(
        "tune_relay_x.png",
        "navlab tune --sim --axis x --seed 0 (relay_x.png)",
        "navlab.apps.tune",
        ("navlab.apps.tune_report",),
    ),
    DocFigure(
        "tune_step_x_h2.png",
        "navlab tune --sim --axis x --rule h2 --seed 0 (step_x_h2.png)",
        "navlab.apps.tune",
        ("navlab.apps.tune_report",),
    ),
    DocFigure(
        "sim_frame.png",
        "navlab sim render --out sim_frame.png",
        "navlab.apps.render",
        ("navlab.sim.render", "navlab.sim._render_kernels", "navlab.sim.scene"),
    ),
    DocFigure(
        "landing_top.png", "navlab demo landing --trials 1 --seed 0", "navlab.apps.landing_demo"
    ),
    DocFigure(
        "landing_profile.png",
        "navlab demo landing --trials 1 --seed 0",
        "navlab.apps.landing_demo",
    ),
    DocFigure(
        "hoops_top.png",
        "navlab demo hoops --seed 0 (hoops_top.png)",
        "navlab.apps.hoops_demo",
        ("navlab.apps.course", "navlab.viz.course_figures"),
    ),
)
"""Every figure in docs/img."""


def drift() -> dict[str, Figure]:
    """``drift.png``: 10 s of neutral sticks after the take-off."""
    return {"drift.png": drift_demo_figure(run_drift_demo(seconds=10.0, seed=SEED))}


def hover() -> dict[str, Figure]:
    """``hold.png``: the 20 s hover at 1 m."""
    return flight_figures("hover", run_flight_demo("hover", seed=SEED).log)


def waypoints() -> dict[str, Figure]:
    """``steps.png``: the A → B → C → A steps."""
    return flight_figures("waypoints", run_flight_demo("waypoints", seed=SEED).log)


def tune_x() -> dict[str, Figure]:
    """``tune_relay_x.png``, ``tune_step_x_h2.png``: the x relay and the h2 step."""
    arena = paper_arena()
    result = run_tune(arena, axes=("x",), rules=("h2",), sim=True, seed=SEED)
    made = tune_figures(result.axes["x"], arena.controller_config(), sim=True)
    return {"tune_relay_x.png": made["relay_x.png"], "tune_step_x_h2.png": made["step_x_h2.png"]}


def landing() -> dict[str, Figure]:
    """``landing_top.png``, ``landing_profile.png``: the landing demo's first trial."""
    result = run_landing_demo(trials=1, seed=SEED)
    assert result.log is not None
    return landing_figures(result.log)


def hoops() -> dict[str, Figure]:
    """``hoops_top.png``: the three-hoop course, planned and flown."""
    result = run_hoops_demo(seed=SEED)
    arena = hoops_arena(3, SEED)
    flown = result.log.body_m[:, 0, :]
    return {"hoops_top.png": hoops_figure(arena, result.plan, flown, view="top")}


BUILDERS: tuple[Callable[[], dict[str, Figure]], ...] = (
    drift,
    hover,
    waypoints,
    tune_x,
    landing,
    hoops,
)
"""The matplotlib figures, by the flights that make them (``sim_frame.png`` is rendered)."""


def sim_frame(out: Path) -> dict[str, Any]:
    """Render ``sim_frame.png`` into ``out``; returns its spec (size and ground truth)."""
    res = render_arena(out=out / "sim_frame.png", seed=SEED)
    return {
        "title": None,
        "image": {"width": res.camera["width"], "height": res.camera["height"]},
        "markers": [{"id": m["id"], "visible": m["visible"]} for m in res.markers],
    }


_IMPORTS: dict[str, set[str]] = {}
"""What each module imports, parsed once per run (the sources do not change during it)."""


def sources(fig: DocFigure) -> tuple[list[str], list[str]]:
    """The repository paths of a figure's ``code`` and ``stack`` tiers, sorted.

    ``code``: ``navlab.viz`` modules, ``fig.module``, ``fig.draws`` and this script;
    ``stack``: every other module they import, directly or not.
    """
    closure = module_closure([fig.module, *fig.draws], SRC, imports=_IMPORTS)
    drawing = {fig.module, *fig.draws}
    code: list[str] = []
    stack: list[str] = []
    for name, path in closure.items():
        rel = path.relative_to(REPO).as_posix()
        is_code = name in drawing or name == "navlab.viz" or name.startswith("navlab.viz.")
        (code if is_code else stack).append(rel)
    code.append(Path(__file__).resolve().relative_to(REPO).as_posix())
    return sorted(code), sorted(stack)


def tier_sha256(paths: list[str]) -> str:
    """One fingerprint of several repository files: SHA-256 over their paths and hashes."""
    lines = "".join(f"{p} {file_sha256(REPO / p)}\n" for p in sorted(paths))
    return hashlib.sha256(lines.encode()).hexdigest()


def manifest_entry(fig: DocFigure, spec: dict[str, Any], png: Path) -> dict[str, Any]:
    """One figure's manifest entry (see the module docstring)."""
    code, stack = sources(fig)
    return {
        "command": fig.command,
        "module": fig.module,
        "png_sha256": file_sha256(png),
        "spec": spec,
        "code": code,
        "stack": {"files": len(stack), "sha256": tier_sha256(stack)},
    }


def main(argv: list[str] | None = None) -> int:
    """Regenerate the figures and the manifest; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=IMG, help="directory (default docs/img)")
    args = parser.parse_args(argv)
    here = Path(navlab.__file__).resolve()
    if not here.is_relative_to(SRC):
        print(
            f"navlab is imported from {here.parent}, not this checkout's {SRC}: run with "
            "PYTHONPATH=src or pip install -e .",
            file=sys.stderr,
        )
        return 2
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    specs: dict[str, dict[str, Any]] = {}
    start = time.perf_counter()
    for build in BUILDERS:
        t0 = time.perf_counter()
        for name, figure in build().items():
            save_figure(figure, out / name)
            specs[name] = figure_spec(figure)
        print(f"{build.__name__}: {time.perf_counter() - t0:.1f} s", flush=True)
    t0 = time.perf_counter()
    specs["sim_frame.png"] = sim_frame(out)
    print(f"sim_frame: {time.perf_counter() - t0:.1f} s", flush=True)
    entries = {f.file: manifest_entry(f, specs[f.file], out / f.file) for f in FIGURES}
    files = sorted({p for f in FIGURES for tier in sources(f) for p in tier})
    manifest = {
        "regenerate": REGENERATE,
        "seed": SEED,
        "sources": {p: file_sha256(REPO / p) for p in files},
        "figures": entries,
    }
    text = json.dumps(manifest, indent=1, ensure_ascii=False) + "\n"
    (out / MANIFEST).write_text(text, encoding="utf-8")
    print(f"{len(entries)} figures and {MANIFEST} in {out}: {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
