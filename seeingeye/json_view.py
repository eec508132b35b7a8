"""Bus messages as JSON the Foxglove app reads: a JSON Schema per message type and each
message in that shape.

The app's JSON Schema reader takes one type a field and no array whose items are arrays, and
turns a string into bytes only where the schema says `"contentEncoding": "base64"`. So:

- a cell is an object `{"k": …, "j": …}`, 1-based as people write cells (⟨k, j⟩); a sensed
  cell adds its `state` (−1 unknown, 0 free, 1 obstacle); a pixel is `{"u": …, "v": …}`;
- a list of paths is a list of `{"cells": [...]}`;
- an optional field (`X | None`) is left out when it is None, and is not `required`;
- bytes are base64 strings marked `contentEncoding`.

Every object lists its `required` fields and forbids others, so a field missing from a
message fails validation. The raw msgpack stays the lossless copy; this is the readable one.
"""

from __future__ import annotations

import base64
import dataclasses
import functools
import types
import typing
from collections.abc import Callable
from typing import Any

Schema = dict[str, Any]
Convert = Callable[[Any], Any]

_SIMPLE = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _object(properties: dict[str, Schema], required: list[str] | None = None) -> Schema:
    return {
        "type": "object",
        "properties": properties,
        "required": list(properties) if required is None else required,
        "additionalProperties": False,
    }


_INT, _NUMBER = {"type": "integer"}, {"type": "number"}
# the named shapes of fixed-length tuples: (item types) → field names
_TUPLES: dict[tuple[type, ...], tuple[str, ...]] = {
    (int, int): ("k", "j"),
    (int, int, int): ("k", "j", "state"),
    (float, float): ("u", "v"),
}


def _optional(hint: Any) -> tuple[Any, bool]:
    """(the type inside `X | None`, True) or (hint, False)."""
    if typing.get_origin(hint) in (types.UnionType, typing.Union):
        (inner,) = [a for a in typing.get_args(hint) if a is not type(None)]
        return inner, True
    return hint, False


def _field(hint: Any) -> tuple[Schema, Convert]:
    """The schema of one annotated type and the function that writes a value in it."""
    if hint is bytes:
        return {"type": "string", "contentEncoding": "base64"}, _base64
    if hint in _SIMPLE:
        return {"type": _SIMPLE[hint]}, _same
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        names = _TUPLES.get(args)
        if names is None:
            raise TypeError(f"no JSON shape for {hint!r}")
        one_based = names[:2] == ("k", "j")
        schema = _object(
            {n: _INT if a is int else _NUMBER for n, a in zip(names, args, strict=True)}
        )
        return schema, functools.partial(_named, names, one_based)
    if origin is list:
        item_schema, item = _field(args[0])
        if item_schema["type"] == "array":  # no arrays of arrays: each inner one is an object
            return (
                {"type": "array", "items": _object({"cells": item_schema})},
                lambda value: [{"cells": item(v)} for v in value],
            )
        return {"type": "array", "items": item_schema}, lambda value: [item(v) for v in value]
    raise TypeError(f"no JSON shape for {hint!r}")


def _same(value: Any) -> Any:
    return value


def _base64(value: bytes) -> str:
    return base64.b64encode(value).decode("ascii")


def _named(names: tuple[str, ...], one_based: bool, value: tuple) -> dict[str, Any]:
    out = dict(zip(names, value, strict=True))
    if one_based:
        out["k"] += 1
        out["j"] += 1
    return out


@functools.cache
def _shape(kind: type) -> tuple[Schema, dict[str, tuple[Convert, bool]]]:
    hints = typing.get_type_hints(kind)
    properties: dict[str, Schema] = {}
    required: list[str] = []
    converts: dict[str, tuple[Convert, bool]] = {}
    for f in dataclasses.fields(kind):
        inner, optional = _optional(hints[f.name])
        properties[f.name], convert = _field(inner)
        converts[f.name] = (convert, optional)
        if not optional:
            required.append(f.name)
    schema = _object(properties, required)
    schema["title"] = kind.KIND  # type: ignore[attr-defined]
    return schema, converts


def json_schema(kind: type) -> Schema:
    """The JSON Schema of a message dataclass's JSON form."""
    return _shape(kind)[0]


def as_json(message: Any) -> dict[str, Any]:
    """A message in its JSON Schema's shape."""
    _, converts = _shape(typing.cast(type, type(message)))
    out: dict[str, Any] = {}
    for name, (convert, optional) in converts.items():
        value = getattr(message, name)
        if value is None and optional:
            continue
        out[name] = convert(value)
    return out
