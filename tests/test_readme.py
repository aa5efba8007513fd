"""The README's quick-tour shell blocks run as written, against the simulator.

Every ```bash block of the "A tour of the command line" section runs in an empty folder
with ``bash -euo pipefail``; each must exit 0 within its time budget. The set-up commands
of "Two commands" are what CI itself runs, so they are not repeated here.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def tour_blocks() -> list[str]:
    """The bash blocks between "## A tour of the command line" and the next section."""
    text = README.read_text(encoding="utf-8")
    start = text.index("## A tour of the command line")
    end = text.index("\n## ", start + 1)
    return re.findall(r"```bash\n(.*?)```", text[start:end], flags=re.S)


def test_the_tour_has_blocks() -> None:
    """The section still holds the blocks this test runs (a rename would skip them)."""
    assert len(tour_blocks()) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(tour_blocks())))
def test_readme_tour_block_runs(index: int, tmp_path: Path) -> None:
    """Block ``index`` exits 0 (stdout and stderr are shown on failure)."""
    block = tour_blocks()[index]
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    ran = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", block],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert ran.returncode == 0, f"block {index} failed:\n{block}\n{ran.stdout}\n{ran.stderr}"
