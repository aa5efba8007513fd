"""navlab.plan keeps to its layer: no simulator, runtime, apps or command line.

(tests/test_architecture.py does not list ``plan`` among its domain packages yet.)
"""

from __future__ import annotations

import ast
from pathlib import Path

PLAN = Path(__file__).resolve().parents[2] / "src" / "navlab" / "plan"
FORBIDDEN = {"sim", "runtime", "apps", "cli", "bench"}


def test_plan_imports_no_upper_layer() -> None:
    """No module of navlab.plan imports navlab.sim, .runtime, .apps, .cli or .bench."""
    bad = []
    for path in sorted(PLAN.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for name in names:
                parts = name.split(".")
                if parts[0] == "navlab" and len(parts) > 1 and parts[1] in FORBIDDEN:
                    bad.append(f"{path.name}: {name}")
    assert not bad, bad
    assert len(list(PLAN.glob("*.py"))) >= 6


def test_plan_imports_without_ompl() -> None:
    """Importing navlab.plan does not import OMPL (an optional extra)."""
    import subprocess
    import sys

    code = "import sys, navlab.plan; sys.exit('ompl' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False, timeout=60).returncode == 0
