"""docs/img is what the code draws now: the manifest ``docs/make_figures.py`` writes is current.

``docs/img/figures.json`` records, per figure, the fingerprints of its sources in two
tiers (see the script's docstring) and what the figure says. Here:

- a changed ``code`` file (``navlab.viz``, the apps module that computes and draws the
  figure, the renderer for the frame, the script) fails: the figure code moved on
  without the figures;
- a changed ``stack`` file (the loop, control, simulator, vision, ... that the figure's
  data flows through) is reported as a skip: most such edits leave the figures as they
  are, and failing the suite on each would make every change there regenerate docs;
- the drift figure (10 s of simulated flight, under a second once numba's kernels are
  compiled) is drawn again and must say exactly what the manifest says, which catches
  a change of behaviour in the simulator and the demo for that figure.
"""

from __future__ import annotations

import importlib.util
import json
import re
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

import navlab
from navlab.viz.figures import figure_spec
from navlab.viz.provenance import file_sha256

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "docs" / "make_figures.py"
RUN = "run `python docs/make_figures.py` and commit docs/img"

pytestmark = pytest.mark.timeout(60)


@pytest.fixture(scope="module")
def script() -> ModuleType:
    """docs/make_figures.py as a module (its builders, figure list and source tiers)."""
    if not Path(navlab.__file__).resolve().is_relative_to(REPO / "src"):
        pytest.skip(f"navlab is imported from {navlab.__file__}, not this checkout")
    spec = importlib.util.spec_from_file_location("make_figures", SCRIPT)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def manifest(script: ModuleType) -> dict[str, Any]:
    """docs/img/figures.json."""
    path = script.IMG / script.MANIFEST
    assert path.is_file(), f"{path} is missing: {RUN}"
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def test_manifest_covers_docs_img_and_the_readme(
    script: ModuleType, manifest: dict[str, Any]
) -> None:
    """The script's figures, the manifest, the PNGs in docs/img and README's links agree."""
    listed = set(manifest["figures"])
    assert listed == {f.file for f in script.FIGURES}, f"the figure list changed: {RUN}"
    on_disk = {p.name for p in script.IMG.glob("*.png")}
    assert on_disk == listed, f"docs/img holds PNGs the script does not make: {on_disk - listed}"
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    linked = set(re.findall(r"docs/img/([\w.-]+\.png)", readme))
    assert linked <= listed, f"README links figures nobody makes: {linked - listed}"


def test_pngs_are_the_ones_the_script_wrote(script: ModuleType, manifest: dict[str, Any]) -> None:
    """Each PNG's SHA-256 is the one recorded when the script wrote it."""
    changed = [
        name
        for name, entry in manifest["figures"].items()
        if file_sha256(script.IMG / name) != entry["png_sha256"]
    ]
    assert not changed, f"{changed} were not written by docs/make_figures.py's last run: {RUN}"


def test_figure_code_unchanged_since_the_figures_were_drawn(
    script: ModuleType, manifest: dict[str, Any]
) -> None:
    """The modules that draw each figure and compute its data are as they were then."""
    stale: dict[str, list[str]] = {}
    for fig in script.FIGURES:
        entry = manifest["figures"][fig.file]
        code, _ = script.sources(fig)
        changed = [p for p in code if manifest["sources"].get(p) != file_sha256(REPO / p)]
        if code != entry["code"]:
            changed.append(f"the code tier is now {code}")
        if changed:
            stale[fig.file] = changed
    assert not stale, (
        "docs/img is out of date: the code that draws these figures changed since "
        f"docs/make_figures.py last ran: {stale}; {RUN}"
    )


def test_simulation_stack_unchanged_since_the_figures_were_drawn(
    script: ModuleType, manifest: dict[str, Any]
) -> None:
    """Reported, not failed: the modules the figures' data flows through are unchanged."""
    changed: set[str] = set()
    for fig in script.FIGURES:
        _, stack = script.sources(fig)
        if script.tier_sha256(stack) != manifest["figures"][fig.file]["stack"]["sha256"]:
            files = {p for p in stack if manifest["sources"].get(p) != file_sha256(REPO / p)}
            changed |= files or {f"the modules {fig.file}'s code imports"}
    if changed:
        pytest.skip(
            f"docs/img may be out of date: {len(changed)} source(s) the figures depend on "
            f"changed since docs/make_figures.py last ran ({', '.join(sorted(changed)[:5])}"
            f"{', ...' if len(changed) > 5 else ''}); if they change a figure, {RUN}"
        )


def test_drift_figure_drawn_now_says_what_the_manifest_says(
    script: ModuleType, manifest: dict[str, Any]
) -> None:
    """drift.png again (10 s simulated, seed 0): same title, labels, x range and legend."""
    spec = json.loads(json.dumps(figure_spec(script.drift()["drift.png"]), ensure_ascii=False))
    assert spec == manifest["figures"]["drift.png"]["spec"], (
        f"the drift figure drawn now differs from docs/img/drift.png's: {RUN}"
    )
