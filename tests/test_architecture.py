"""The import directions of docs/architecture.md hold for every module of src/navlab.

Each module's ``import``/``from`` statements (parsed, not executed; lazy imports inside
functions count too) are checked against the layering: cli → apps → runtime → domain.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "navlab"

DOMAIN = ("msp", "sim", "vision", "estimate", "control", "missions", "plan", "viz")
#: package → packages it must never import
FORBIDDEN: dict[str, tuple[str, ...]] = {
    **dict.fromkeys(DOMAIN, ("cli", "apps", "runtime", "bench")),
    "runtime": ("cli", "apps", "bench"),
    "apps": ("cli",),
    "bench": ("cli",),
    "config": ("cli", "apps", "runtime", "bench"),
    "course": ("cli", "apps", "runtime", "bench", "sim"),
}
for _p in ("msp", "vision", "control", "estimate", "plan"):
    FORBIDDEN[_p] = (*FORBIDDEN[_p], "sim")


def _package(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py")


def _imported(path: Path) -> set[str]:
    """The navlab sub-packages ``path`` imports (first component after ``navlab.``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if parts[0] == "navlab" and len(parts) > 1:
                found.add(parts[1])
    return found


MODULES = sorted(p for p in SRC.rglob("*.py") if _package(p) in FORBIDDEN)


def test_every_layer_has_modules() -> None:
    """The rules see the packages they talk about (a rename would silence them)."""
    assert {_package(p) for p in MODULES} == set(FORBIDDEN)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_imports_follow_the_layers(path: Path) -> None:
    """No module imports a package above its own layer."""
    bad = _imported(path) & set(FORBIDDEN[_package(path)])
    assert not bad, f"{path.relative_to(SRC)} imports navlab.{', navlab.'.join(sorted(bad))}"
