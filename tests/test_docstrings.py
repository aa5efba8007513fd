"""Meta-test: every public function and class of the domain packages has a docstring.

Like python-control's docstring test: the numeric packages must document what they
take and give (shapes and units are in those docstrings), so an undocumented public
name fails here.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import navlab.apps
import navlab.control
import navlab.estimate
import navlab.missions
import navlab.msp
import navlab.runtime
import navlab.sim
import navlab.vision

PACKAGES = (
    navlab.msp,
    navlab.sim,
    navlab.vision,
    navlab.control,
    navlab.estimate,
    navlab.missions,
    navlab.runtime,
    navlab.apps,
)


def _public_objects() -> list[tuple[str, object]]:
    found: list[tuple[str, object]] = []
    for package in PACKAGES:
        for info in pkgutil.iter_modules(package.__path__, package.__name__ + "."):
            if info.name.rsplit(".", 1)[-1].startswith("_"):
                continue
            module = importlib.import_module(info.name)
            for name in getattr(module, "__all__", ()):
                obj = getattr(module, name)
                if inspect.isfunction(obj) or inspect.isclass(obj):
                    found.append((f"{info.name}.{name}", obj))
    return found


@pytest.mark.parametrize(
    ("name", "obj"), _public_objects(), ids=lambda v: v if isinstance(v, str) else ""
)
def test_public_api_is_documented(name: str, obj: object) -> None:
    """The object has a docstring of more than a few words."""
    doc = inspect.getdoc(obj) or ""
    assert len(doc.split()) >= 3, f"{name} needs a docstring"


def test_functions_with_array_arguments_give_shapes() -> None:
    """Public functions of sim and vision that take arrays say their shapes ("shape" or "(N")."""
    missing = []
    for name, obj in _public_objects():
        if not inspect.isfunction(obj) or not name.startswith(("navlab.sim", "navlab.vision")):
            continue
        annotations = " ".join(str(v) for v in obj.__annotations__.values())
        if "ArrayLike" in annotations or "NDArray" in annotations or "ndarray" in annotations:
            doc = inspect.getdoc(obj) or ""
            if "shape" not in doc and "(N" not in doc and "(H" not in doc:
                missing.append(name)
    assert not missing, f"document array shapes in: {missing}"
