"""Reading input files with one error style; writing files so none is left half-written.

* :func:`read_yaml`: a YAML file's data; a syntax error names the file, line and column.
* :func:`validate_file`: a file's data checked against a pydantic model; the first error
  names the file and the dotted field, an unknown key gets the closest known name as a
  suggestion, and a file of another kind (an arena file given as a camera_info file) is
  named as such.
* :func:`atomic_target` / :func:`write_atomic`: write beside, then rename.

pydantic and PyYAML are imported on first use, so the command line starts quickly.
"""

from __future__ import annotations

import contextlib
import difflib
import os
import types
import typing
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from navlab.errors import InputError, unknown_field

if TYPE_CHECKING:
    import yaml
    from pydantic import BaseModel, ValidationError

__all__ = [
    "atomic_target",
    "fields_at",
    "looks_like",
    "parse_yaml",
    "read_text",
    "read_yaml",
    "validate",
    "validate_file",
    "validation_message",
    "write_atomic",
    "yaml_error_message",
]

M = TypeVar("M", bound="BaseModel")

#: Keys that tell navlab's (and ROS's) YAML files apart, the most telling first.
_SIGNATURES: tuple[tuple[str, str], ...] = (
    ("camera_matrix", "a ROS camera_info file"),
    ("image_width", "a ROS camera_info file"),
    ("world_T_camera", "an extrinsics file"),
    ("z_correction", "a z correction file"),
    ("waypoints", "a mission file"),
    ("drones", "an arena file"),
    ("cameras", "an arena file"),
    ("marker", "an arena file"),
    ("robot", "an arena file"),
    ("sim", "an arena file"),
    ("control", "an arena file"),
    ("safety", "an arena file"),
    ("reference_markers", "a reference markers file"),
)


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``.

    The temporary name keeps the suffix, so writers that pick the format from it
    (matplotlib, OpenCV) still do. On error the temporary file is removed.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.stem}.tmp{target.suffix}")
    try:
        yield tmp
        tmp.replace(target)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomic(path: str | os.PathLike[str], data: bytes | str) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` atomically; returns the path."""
    with atomic_target(path) as tmp:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            tmp.write_bytes(data)
    return Path(path)


# -- reading -------------------------------------------------------------------------------
def read_text(path: str | os.PathLike[str], what: str) -> str:
    """The UTF-8 text of ``path``; ``what`` (e.g. ``"arena file"``) names it in errors.

    Raises
    ------
    InputError
        Missing or unreadable file, or not UTF-8 text.
    """
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise InputError(
            f"cannot read {what} {p}: not a text file ({err.reason} at byte {err.start})"
        ) from err
    except OSError as err:
        raise InputError(f"cannot read {what} {p}: {err.strerror or err}") from err


def yaml_error_message(err: yaml.YAMLError, path: str | os.PathLike[str]) -> str:
    """One line for a YAML syntax error: ``FILE:LINE:COLUMN: not valid YAML: problem``.

    Lines and columns count from 1, as editors show them.
    """
    import yaml  # noqa: PLC0415 - imported on first use, for a fast CLI start

    if isinstance(err, yaml.MarkedYAMLError) and err.problem_mark is not None:
        mark = err.problem_mark
        problem = (err.problem or err.context or "syntax error").replace(
            "'<stream end>'", "the end of the file"
        )
        message = f"{path}:{mark.line + 1}:{mark.column + 1}: not valid YAML: {problem}"
        context = err.context_mark
        if (
            err.problem
            and err.context
            and context is not None
            and (context.line, context.column) != (mark.line, mark.column)
        ):
            message += f" ({err.context} at {context.line + 1}:{context.column + 1})"
            if "could not find expected ':'" in problem:
                return message + f"; is the ':' after the key on line {context.line + 1} missing?"
        return message + _yaml_hint(problem)
    if isinstance(err, yaml.reader.ReaderError):
        return (
            f"{path}: not valid YAML: {err.reason} "
            f"(character #x{err.character:04x} at position {err.position})"
        )
    return f"{path}: not valid YAML: {err}"


def _yaml_hint(problem: str) -> str:
    """A hint for the YAML mistakes people make most (tabs, indentation, unquoted colons)."""
    if "'\\t'" in problem:
        return "; indent with spaces, not tabs"
    if "<block end>" in problem:
        return "; check the indentation of this line"
    if "mapping values are not allowed" in problem:
        return "; quote a value that contains ': ', or check the indentation"
    return ""


def parse_yaml(text: str, path: str | os.PathLike[str]) -> Any:
    """The data of YAML ``text`` read from ``path``.

    Raises
    ------
    InputError
        Bad YAML; the message names ``path``, the line and the column.
    """
    import yaml  # noqa: PLC0415 - imported on first use, for a fast CLI start

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise InputError(yaml_error_message(err, path)) from err


def read_yaml(path: str | os.PathLike[str], what: str) -> Any:
    """The data of the YAML file ``path`` (None when empty); ``what`` names it in errors.

    Raises
    ------
    InputError
        Missing or unreadable file, or bad YAML (the message names the line and column).
    """
    return parse_yaml(read_text(path, what), path)


# -- validating ----------------------------------------------------------------------------
def looks_like(data: object, *, besides: Iterable[str] = ()) -> str | None:
    """What kind of file parsed YAML ``data`` seems to be, from its keys.

    Parameters
    ----------
    data : object
        The parsed file.
    besides : iterable of str
        Keys that do not tell (the fields of the kind of file expected).

    Returns
    -------
    str or None
        E.g. ``"an arena file (has drones:)"``; None when no key tells.
    """
    if not isinstance(data, Mapping):
        return None
    ignored = set(besides)
    for key, kind in _SIGNATURES:
        if key in data and key not in ignored:
            return f"{kind} (has {key}:)"
    return None


def _type_name(value: object) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list | tuple):
        return "a list"
    return f"a {type(value).__name__}"


def validate_file(model: type[M], data: object, source: str, *, what: str, hint: str) -> M:
    """``data`` read from a file, validated as ``model``.

    Parameters
    ----------
    model : type of pydantic BaseModel
        The file's model.
    data : object
        The parsed file.
    source : str
        The file's name, for messages.
    what : str
        What the file should be, e.g. ``"a ROS camera_info file"``.
    hint : str
        What to pass instead when the file is of another kind.

    Raises
    ------
    InputError
        Not a mapping, a file of another kind (a key telling another kind, that
        ``model`` does not have), or a bad field (see :func:`validation_message`).
    """
    if not isinstance(data, Mapping):
        raise InputError(
            f"{source}: not {what}: the top level must be a mapping of fields, "
            f"got {_type_name(data)}"
        )
    kind = looks_like(data, besides=model.model_fields)
    if kind is not None:
        raise InputError(f"{source}: not {what}: looks like {kind}; {hint}")
    return validate(model, data, source)


def validate(model: type[M], data: object, source: str) -> M:
    """``data`` validated as ``model``; a failure is one :class:`InputError` naming the field.

    Raises
    ------
    InputError
        ``SOURCE: <validation_message>``.
    """
    from pydantic import ValidationError  # noqa: PLC0415 - as above

    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise InputError(f"{source}: {validation_message(err, model)}") from err


def validation_message(err: ValidationError, model: type[BaseModel]) -> str:
    """One line for a pydantic error: the first unknown key, else the first error.

    An unknown key is ``unknown field 'drones.0.adress'; did you mean 'address'?`` (the
    suggestion from the field names at that nesting level of ``model``); any other error
    is ``field 'drones.0.start_m': <pydantic's message>, got <the value>``. Later errors
    are left out: they are often consequences of the first (an unknown key inside a
    list item also leaves the list short).
    """
    errors = err.errors()
    first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = tuple(first["loc"])
    where = ".".join(str(part) for part in loc) or "(top level)"
    if first["type"] == "extra_forbidden":
        known = fields_at(model, loc[:-1])
        return unknown_field(where, known) if known is not None else f"unknown field '{where}'"
    value = first.get("input")
    size = _fixed_size(model, loc)
    if first["type"] == "missing" and size is not None and isinstance(value, list | tuple):
        where = ".".join(str(part) for part in loc[:-1])
        return f"field '{where}': needs {size} values, got {len(value)}"
    size = _fixed_size(model, (*loc, 0))
    if first["type"] == "too_long" and size is not None and isinstance(value, list | tuple):
        return f"field '{where}': needs {size} values, got {len(value)}"
    if first["type"] == "missing" and isinstance(value, Mapping) and loc:
        known = fields_at(model, loc[:-1]) or []
        strays = [str(key) for key in value if str(key) not in known]
        close = difflib.get_close_matches(str(loc[-1]), strays, n=1, cutoff=0.6)
        if close:
            return f"field '{where}': Field required; is '{close[0]}' a misspelling of it?"
    message = str(first["msg"]).removeprefix("Value error, ")
    for pydantic_word, yaml_word in (("a valid tuple", "a list"), ("a valid list", "a list")):
        message = message.replace(pydantic_word, yaml_word)
    message = message.replace("a valid dictionary", "a mapping")
    shown = first["type"] not in ("missing", "value_error")  # navlab's own say what they need
    if shown and isinstance(value, str | int | float | bool):
        message += f", got {value!r}"
    return f"field '{where}': {message}"


def _fixed_size(model: type[BaseModel], loc: tuple[int | str, ...]) -> int | None:
    """The length of the fixed-size tuple whose item ``loc`` is (None if it is not one)."""
    if not loc or not isinstance(loc[-1], int):
        return None
    annotation: Any = model
    for part in loc[:-1]:
        annotation = _step(annotation, part)
        if annotation is None:
            return None
    annotation = _strip_optional(annotation)
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is tuple and args and args[-1] is not Ellipsis:
        return len(args)
    return None


def _strip_optional(annotation: Any) -> Any:
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(members) == 1:
            return members[0]
    return annotation


def _is_model(annotation: Any) -> bool:
    from pydantic import BaseModel  # noqa: PLC0415 - as above

    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _step(annotation: Any, part: int | str) -> Any:
    """The annotation of item ``part`` of a value annotated ``annotation`` (None: unknown)."""
    annotation = _strip_optional(annotation)
    if _is_model(annotation):
        field = annotation.model_fields.get(part) if isinstance(part, str) else None
        return None if field is None else field.annotation
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is tuple and isinstance(part, int):
        if len(args) == 2 and args[1] is Ellipsis:
            return args[0]
        return args[part] if part < len(args) else None
    if origin in (list, Sequence) and isinstance(part, int) and args:
        return args[0]
    if origin in (dict, Mapping) and len(args) == 2:
        return args[1]
    return None


def fields_at(model: type[BaseModel], loc: tuple[int | str, ...]) -> list[str] | None:
    """The field names of the model found at ``loc`` inside ``model`` (None if not a model).

    ``fields_at(ArenaConfig, ("drones", 0))`` is the fields of ``DroneConfig``.
    """
    annotation: Any = model
    for part in loc:
        annotation = _step(annotation, part)
        if annotation is None:
            return None
    annotation = _strip_optional(annotation)
    return list(annotation.model_fields) if _is_model(annotation) else None
