"""navlab's values as JSON and back, exactly: what a recording stores for replay.

A recording keeps each step's inputs (telemetry, detections) and outputs (states,
commands) so ``navlab replay`` can run the loop again and compare. Those values are
frozen dataclasses, named tuples, enums, numpy arrays and floats; :func:`to_json`
writes them as plain JSON with a type tag, :func:`from_json` rebuilds them. Floats
survive bit for bit (Python writes the shortest repr that reads back to the same
double); NaN and the infinities, which JSON lacks, are tagged.

Only navlab's own types are rebuilt: a tag naming a module outside ``navlab`` or a
class that is not a dataclass, named tuple or enum is refused (:class:`CodecError`), so
reading a file someone sent cannot run anything else.

Tags: ``{"$dc": "module:Class", ...fields}`` (dataclass, its ``init`` fields),
``{"$nt": ..., ...}`` (named tuple), ``{"$enum": ..., "v": value}``,
``{"$nd": [...], "dtype": "float64", "shape": [...]}``, ``{"$f": "nan"}``,
``{"$map": [[key, value], ...]}``, ``{"$b": base64}`` (bytes); tuples and lists are
JSON arrays and read back as tuples.
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
import enum
import importlib
import math
from typing import Any

import numpy as np

__all__ = ["CodecError", "from_json", "to_json"]


class CodecError(ValueError):
    """A JSON value that is not a navlab value this codec wrote."""


_SPECIAL = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def _name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _float(x: float) -> Any:
    if math.isfinite(x):
        return x
    return {"$f": "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")}


def to_json(value: Any) -> Any:
    """``value`` as JSON-ready data (dicts, lists, str, int, float, bool, None).

    Raises
    ------
    CodecError
        A value of a type the codec does not know (a lambda, a file, ...).
    """
    if isinstance(value, enum.Enum):  # first: a StrEnum is a str too
        return {"$enum": _name(type(value)), "v": to_json(value.value)}
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, bytes):
        return {"$b": base64.b64encode(value).decode("ascii")}
    if isinstance(value, np.ndarray):
        kind = value.dtype.kind
        if kind in "fc" and not np.isfinite(value).all():
            flat = [to_json(x) for x in value.ravel().tolist()]
        elif kind in "biuf":
            flat = value.ravel().tolist()  # plain numbers already: the common, fast case
        else:
            flat = [to_json(x) for x in value.ravel().tolist()]
        return {"$nd": flat, "dtype": value.dtype.str, "shape": list(value.shape)}
    if isinstance(value, np.generic):
        return to_json(value.item())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out: dict[str, Any] = {"$dc": _name(type(value))}
        for f in dataclasses.fields(value):
            if f.init:
                out[f.name] = to_json(getattr(value, f.name))
        return out
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        out = {"$nt": _name(type(value))}
        for k in value._fields:
            out[k] = to_json(getattr(value, k))
        return out
    if isinstance(value, tuple | list):
        return [to_json(v) for v in value]
    if isinstance(value, dict):
        if all(isinstance(k, str) and not k.startswith("$") for k in value):
            return {k: to_json(v) for k, v in value.items()}
        return {"$map": [[to_json(k), to_json(v)] for k, v in value.items()]}
    raise CodecError(f"cannot record a {type(value).__name__}")


def _class(tag: str) -> type:
    module, _, qual = tag.partition(":")
    if not (module == "navlab" or module.startswith("navlab.")) or not qual:
        raise CodecError(f"{tag!r} is not a navlab type")
    try:
        obj: Any = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as err:
        raise CodecError(f"{tag!r}: no such type in this navlab") from err
    if not isinstance(obj, type):
        raise CodecError(f"{tag!r} is not a type")
    return obj


def from_json(data: Any) -> Any:
    """The value :func:`to_json` wrote (arrays read back as tuples).

    Raises
    ------
    CodecError
        A tag naming anything but a navlab dataclass, named tuple or enum, or a value
        that does not fit its type.
    """
    if data is None or isinstance(data, bool | str | int | float):
        return data
    if isinstance(data, list):
        return tuple(from_json(v) for v in data)
    if not isinstance(data, dict):
        raise CodecError(f"unexpected JSON value of type {type(data).__name__}")
    try:
        return _tagged(data)
    except (TypeError, ValueError, KeyError, binascii.Error) as err:
        if isinstance(err, CodecError):
            raise
        raise CodecError(f"a recorded value does not fit its type: {err}") from err


def _tagged(data: dict[str, Any]) -> Any:
    if "$f" in data:
        return _SPECIAL[data["$f"]]
    if "$b" in data:
        return base64.b64decode(data["$b"], validate=True)
    if "$nd" in data:
        flat = [from_json(x) for x in data["$nd"]]
        return np.array(flat, dtype=np.dtype(data["dtype"])).reshape(data["shape"])
    if "$enum" in data:
        cls = _class(data["$enum"])
        if not issubclass(cls, enum.Enum):
            raise CodecError(f"{data['$enum']!r} is not an enum")
        return cls(from_json(data["v"]))
    if "$map" in data:
        return {from_json(k): from_json(v) for k, v in data["$map"]}
    for tag in ("$dc", "$nt"):
        if tag in data:
            cls = _class(data[tag])
            fields = {k: from_json(v) for k, v in data.items() if k != tag}
            if tag == "$dc" and not dataclasses.is_dataclass(cls):
                raise CodecError(f"{data[tag]!r} is not a dataclass")
            if tag == "$nt" and not (issubclass(cls, tuple) and hasattr(cls, "_fields")):
                raise CodecError(f"{data[tag]!r} is not a named tuple")
            return cls(**fields)
    return {k: from_json(v) for k, v in data.items()}
