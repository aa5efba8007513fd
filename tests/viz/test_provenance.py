"""Source closures and fingerprints for the docs' figure manifest."""

from __future__ import annotations

from pathlib import Path

import pytest

import navlab
from navlab.viz.provenance import file_sha256, imported_modules, module_closure, module_path

SRC = Path(navlab.__file__).resolve().parent.parent


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_closure_follows_imports_and_parent_packages(tmp_path: Path) -> None:
    """Absolute, relative, ``from a import module`` and function-level imports, and parents."""
    _write(
        tmp_path,
        {
            "navlab/__init__.py": "",
            "navlab/a/__init__.py": "",
            "navlab/a/top.py": "from . import sib\nfrom navlab.b import thing\n",
            "navlab/a/sib.py": "def f():\n    import navlab.c.deep\n",
            "navlab/b.py": "import os\nthing = 1\n",
            "navlab/c/__init__.py": "",
            "navlab/c/deep.py": "from ..b import thing\n",
            "navlab/unused.py": "",
        },
    )
    closure = module_closure(["navlab.a.top"], tmp_path)
    assert list(closure) == [
        "navlab",
        "navlab.a",
        "navlab.a.sib",
        "navlab.a.top",
        "navlab.b",
        "navlab.c",
        "navlab.c.deep",
    ]
    assert closure["navlab.a"] == tmp_path / "navlab/a/__init__.py"
    assert imported_modules("navlab.b", tmp_path) == set()  # os is not navlab's


def test_missing_module_is_an_error(tmp_path: Path) -> None:
    """A module without a source file cannot be fingerprinted."""
    assert module_path("navlab.nothing", tmp_path) is None
    with pytest.raises(FileNotFoundError, match=r"navlab\.nothing"):
        module_closure(["navlab.nothing"], tmp_path)


def test_figure_modules_reach_the_simulator_but_not_the_cli() -> None:
    """The drift demo's closure holds the figures, the world and the link, not the CLI."""
    closure = module_closure(["navlab.apps.drift_demo"], SRC)
    assert {"navlab.viz.figures", "navlab.sim.world", "navlab.runtime.lockstep"} <= set(closure)
    assert not any(name.startswith("navlab.cli") for name in closure)


def test_fingerprint_ignores_line_endings_only(tmp_path: Path) -> None:
    """CRLF and LF copies hash alike; a changed character does not."""
    lf, crlf, other = tmp_path / "lf.py", tmp_path / "crlf.py", tmp_path / "other.py"
    lf.write_bytes(b"x = 1\ny = 2\n")
    crlf.write_bytes(b"x = 1\r\ny = 2\r\n")
    other.write_bytes(b"x = 1\ny = 3\n")
    assert file_sha256(lf) == file_sha256(crlf)
    assert file_sha256(lf) != file_sha256(other)


def test_closures_can_share_one_parse(tmp_path: Path) -> None:
    """With a shared cache each module is parsed once; the closures are the same."""
    _write(
        tmp_path, {"navlab/__init__.py": "", "navlab/a.py": "import navlab.b\n", "navlab/b.py": ""}
    )
    cache: dict[str, set[str]] = {}
    first = module_closure(["navlab.a"], tmp_path, imports=cache)
    assert cache["navlab.a"] == {"navlab.b"}
    (tmp_path / "navlab/a.py").write_text("", encoding="utf-8")  # the cache is not re-read
    assert module_closure(["navlab.a"], tmp_path, imports=cache) == first
    assert module_closure(["navlab.a"], tmp_path) == {
        "navlab": tmp_path / "navlab/__init__.py",
        "navlab.a": tmp_path / "navlab/a.py",
    }
