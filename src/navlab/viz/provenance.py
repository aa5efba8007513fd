"""Which source files a figure depends on, and their fingerprints (docs/img's manifest).

A figure is determined by the code that computes its data and draws it. Starting from
the module that makes it, :func:`module_closure` follows the ``navlab`` imports found in
the source (statically, with :mod:`ast`: also imports inside functions, nothing is
executed) to every module the figure's code can reach, with the packages whose
``__init__`` runs on the way. :func:`file_sha256` fingerprints one file's text.
"""

from __future__ import annotations

import ast
import hashlib
from collections.abc import Iterable
from pathlib import Path

__all__ = ["file_sha256", "imported_modules", "module_closure", "module_path"]

_ROOT_PACKAGE = "navlab"


def module_path(name: str, root: Path) -> Path | None:
    """The source file of module ``name`` under ``root`` (the directory holding ``navlab``).

    Parameters
    ----------
    name : str
        Dotted module name, e.g. ``navlab.viz.figures``.
    root : Path
        The source root (``src/``).

    Returns
    -------
    Path or None
        ``root/a/b.py`` or ``root/a/b/__init__.py``; None if neither exists (a name
        imported from a module rather than a module).
    """
    base = root.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _package_of(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def imported_modules(name: str, root: Path) -> set[str]:
    """The ``navlab`` modules that module ``name``'s source imports, anywhere in the file.

    ``from a import b`` counts ``a`` and, when ``a.b`` is a module, ``a.b``; relative
    imports are resolved against ``name``'s package.

    Parameters
    ----------
    name : str
        Dotted module name.
    root : Path
        The source root.

    Raises
    ------
    FileNotFoundError
        ``name`` has no source file under ``root``.
    """
    path = module_path(name, root)
    if path is None:
        raise FileNotFoundError(f"no source for module {name!r} under {root}")
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = _package_of(name, path).split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{a.name}" for a in node.names)
    return {
        m
        for m in found
        if (m == _ROOT_PACKAGE or m.startswith(_ROOT_PACKAGE + "."))
        and module_path(m, root) is not None
    }


def module_closure(
    names: Iterable[str], root: Path, *, imports: dict[str, set[str]] | None = None
) -> dict[str, Path]:
    """Every ``navlab`` module that importing ``names`` can reach, with its source file.

    Parent packages are included (importing ``a.b.c`` runs ``a/__init__.py`` and
    ``a/b/__init__.py``).

    Parameters
    ----------
    names : iterable of str
        Dotted module names to start from.
    root : Path
        The source root.
    imports : dict of str to set of str, optional
        A cache of :func:`imported_modules` per module, filled in place: pass the same
        dict to closures of one unchanged source tree to parse each file once.

    Returns
    -------
    dict of str to Path
        Module name to source file, sorted by name.
    """
    seen: dict[str, Path] = {}
    cache = {} if imports is None else imports
    todo = list(names)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        path = module_path(name, root)
        if path is None:
            raise FileNotFoundError(f"no source for module {name!r} under {root}")
        seen[name] = path
        parts = name.split(".")
        todo.extend(".".join(parts[:n]) for n in range(1, len(parts)))
        if name not in cache:
            cache[name] = imported_modules(name, root)
        todo.extend(cache[name] - seen.keys())
    return dict(sorted(seen.items()))


def file_sha256(path: Path) -> str:
    """SHA-256 of a text file with its line endings (CRLF) normalised to LF, hex."""
    data = path.read_bytes().replace(b"\r\n", b"\n")
    return hashlib.sha256(data).hexdigest()
