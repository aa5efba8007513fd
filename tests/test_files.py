"""Atomic writes: the target appears whole or not at all."""

from __future__ import annotations

from pathlib import Path

import pytest

from navlab.files import atomic_target, write_atomic


def test_write_atomic_text_and_bytes(tmp_path: Path) -> None:
    """Text and bytes land at the path (folders created), with no temporary left over."""
    assert write_atomic(tmp_path / "a" / "x.txt", "héllo").read_text(encoding="utf-8") == "héllo"
    assert write_atomic(tmp_path / "y.bin", b"\x00\x01").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "x.txt", "y.bin"]


def test_failed_write_leaves_nothing(tmp_path: Path) -> None:
    """An error while writing leaves neither the target nor the temporary file."""
    target = tmp_path / "out.png"

    def write_then_fail() -> None:
        with atomic_target(target) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        write_then_fail()
    assert list(tmp_path.iterdir()) == []
