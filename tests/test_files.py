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


def test_unknown_field_suggests_the_closest_name() -> None:
    """A close name is suggested (case aside); with none, the known names are listed."""
    from navlab.errors import unknown_field

    assert unknown_field("drones.0.adress", ["address", "start_m"]) == (
        "unknown field 'drones.0.adress'; did you mean 'address'?"
    )
    assert unknown_field("Image_Width", ["image_width"]).endswith("did you mean 'image_width'?")
    assert unknown_field("zzz", ["b", "a"]) == "unknown field 'zzz' (known: a, b)"


def test_read_yaml_errors_name_the_file(tmp_path: Path) -> None:
    """Missing, binary and malformed files: one line naming the file (and line, column)."""
    from navlab.errors import InputError
    from navlab.files import read_yaml

    with pytest.raises(InputError, match=r"cannot read thing file .*nope\.yaml: No such file"):
        read_yaml(tmp_path / "nope.yaml", "thing file")
    binary = tmp_path / "photo.yaml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n")
    with pytest.raises(InputError, match=r"photo\.yaml: not a text file"):
        read_yaml(binary, "thing file")
    control = tmp_path / "bell.yaml"
    control.write_text("a: \x07\n")
    with pytest.raises(InputError, match=r"bell\.yaml: not valid YAML: .*position 3"):
        read_yaml(control, "thing file")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\nb: 3\n")
    with pytest.raises(InputError) as info:
        read_yaml(bad, "thing file")
    assert str(info.value).startswith(f"{bad}:2:2: not valid YAML: ")
    assert "\n" not in str(info.value)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert read_yaml(empty, "thing file") is None


def test_validate_file_names_other_kinds_and_fields() -> None:
    """Another kind of file is named; otherwise the first unknown key, at its own level."""
    from pydantic import BaseModel, ConfigDict

    from navlab.errors import InputError
    from navlab.files import fields_at, validate_file

    class Inner(BaseModel):
        model_config = ConfigDict(extra="forbid")
        speed_m_s: float = 1.0

    class Outer(BaseModel):
        model_config = ConfigDict(extra="forbid")
        items: tuple[Inner, ...] = ()
        inner: Inner | None = None

    assert fields_at(Outer, ("items", 3)) == ["speed_m_s"]
    assert fields_at(Outer, ("inner",)) == ["speed_m_s"]
    assert fields_at(Outer, ("nothing",)) is None
    with pytest.raises(InputError, match=r"^f\.yaml: not a thing: looks like an arena file"):
        validate_file(Outer, {"drones": []}, "f.yaml", what="a thing", hint="pass one")
    with pytest.raises(InputError, match="top level must be a mapping of fields, got a list"):
        validate_file(Outer, [1], "f.yaml", what="a thing", hint="pass one")
    with pytest.raises(InputError) as info:
        validate_file(Outer, {"items": [{}, {"sped_m_s": 2}]}, "f.yaml", what="a", hint="b")
    assert str(info.value) == "f.yaml: unknown field 'items.1.sped_m_s'; did you mean 'speed_m_s'?"
    with pytest.raises(InputError) as info:
        validate_file(Outer, {"inner": {"speed_m_s": "fast"}}, "f.yaml", what="a", hint="b")
    assert str(info.value) == (
        "f.yaml: field 'inner.speed_m_s': Input should be a valid number, "
        "unable to parse string as a number, got 'fast'"
    )
