"""How the Foxglove app decodes a JSON channel of an MCAP file, restated in Python for the tests.

The Foxglove app's code is closed now; its open-source successor Lichtblick (a fork of Foxglove
Studio 1.87, which still holds Foxglove's JSON decoder as written) is the reference. The rules
below were read in lichtblick-suite/lichtblick at commit 66adecb99ca4 (August 2026), in

- packages/mcap-support/src/parseChannel.ts (last changed in faa210118): which message and
  schema encodings a channel may have, what is done with a JSON schema;
- packages/mcap-support/src/parseJsonSchema.ts (last changed in faa210118, the rules
  themselves unchanged since Foxglove's #7100 of November 2023): which JSON Schemas are refused,
  and the base64 post-processing of a parsed message;
- packages/suite-base/src/panels/ThreeDeeRender/normalizeMessages.ts, `normalizeByteArray`
  (used for the `data` of a foxglove.Grid, of raw and compressed images, of point clouds);
- packages/suite-base/src/players/IterablePlayer/Mcap/McapIndexedIterableSource.ts: a channel
  whose parsing throws is left out, with the alert "Error in topic T (channel N): <message>";
  DeserializingIterableSource.ts: a message whose decoding throws is dropped, with "Failed to
  deserialize message on topic T. <error>";
- the base64 decoder is the npm package @protobufjs/base64 1.1.2 (protobufjs/protobuf.js,
  lib/base64/index.js as of 66d149e9).

Nothing here is their code; these are the rules, in our words:

1. Channel. Message encoding "json" takes a schema of encoding "jsonschema" or no schema at all
   (schema id 0); any other schema encoding, even "", is refused. No schema, an empty schema
   body, or a body that is the JSON `null` means plain JSON.parse, no post-processing. A body
   that is not JSON, or a JSON number, string or boolean, is refused. "flatbuffer", "protobuf",
   "ros1" and "cdr" want their own schema encodings; any other message encoding, msgpack among
   them, is refused ("Unsupported encoding msgpack").
2. Schema. The root, and every nested object, must say `"type": "object"` (a list of types such
   as ["object", "null"] is refused); a missing `properties` is an object without fields. Each
   property needs one `type`, a string: "boolean", "string", "number", "integer", "object" or
   "array"; "null", a list of types (a union), or no type at all ($ref, anyOf, allOf, enum
   without type ...) is refused. The one exception: `oneOf` whose alternatives all have a
   numeric `const` (an enum), refused if any alternative lacks one. A string may have
   `"contentEncoding": "base64"`; any other contentEncoding is refused. An array's `items` must
   be one schema whose type is "boolean", "string" (without contentEncoding), "number",
   "integer" or "object"; an array of arrays, of base64 strings, of nulls, of unions is refused.
3. Message. Bytes are decoded as UTF-8 (bad bytes become U+FFFD, a leading BOM is dropped) and
   JSON.parse'd (no NaN or Infinity; integers past 2**53 lose precision, as doubles). Then,
   walking the schema: a base64 property whose value is a string becomes bytes (the panels'
   Uint8Array), anything else there is left alone; an object property's value, if it is an
   object, is walked the same way; an array-of-objects property's value, if it is a list, has
   each item walked, at any depth. A bad base64 string fails the message. A property the
   schema does not name is left as parsed: a base64 string the schema does not declare stays
   a string.
4. base64 (@protobufjs/base64 1.1.2): only A-Z a-z 0-9 + / (no URL-safe alphabet, no
   whitespace); "=" ends the data once two characters of a quantum are read, anywhere else it
   is invalid; padding may be left out; one lone character in the last quantum is invalid; if
   fewer bytes come out than the string's length promises (text after the padding), the
   message fails with "Failed to decode base64 data for <path>".
5. normalizeByteArray: bytes (a Uint8Array) pass through; a list becomes bytes element by
   element, each converted like JavaScript's Uint8Array does (number truncated modulo 256,
   null 0, true 1, "7" 7, NaN and anything else 0); a missing value, a string, a number or an
   object becomes empty bytes. So a base64 `data` string the schema does not declare gives an
   empty grid or image.

Where the app throws a JavaScript TypeError rather than its own message (reading a property of
null), the message here is V8's.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from typing import Any


class AppRefused(Exception):
    """The app would refuse the channel: no topic, an error alert. Message in the app's words."""


class AppMessageError(Exception):
    """The app would drop this one message with an error alert ("Failed to deserialize ...")."""


class _Undefined:
    """JavaScript's `undefined`: a property that is not there."""

    def __repr__(self) -> str:
        return "undefined"


UNDEFINED: Any = _Undefined()

_KNOWN_EMPTY_SCHEMA_NAMES = ("std_msgs/Empty", "std_msgs/msg/Empty")
_Post = Callable[[Any], Any]


# --- a little JavaScript ---------------------------------------------------------------------


def _stringify(value: Any) -> str:
    """JSON.stringify as it appears in the app's messages (undefined prints as `undefined`)."""
    if value is UNDEFINED:
        return "undefined"

    def plain(v: Any) -> Any:
        if isinstance(v, float) and v.is_integer():
            return int(v)
        if isinstance(v, list):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return json.dumps(plain(value), separators=(",", ":"), ensure_ascii=False)


def _typeof(value: Any) -> str:
    if value is None or isinstance(value, dict | list):
        return "object"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    return "undefined"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _get(obj: Any, key: str, error: type[Exception]) -> Any:
    """`obj[key]`: null and undefined throw; only objects (dicts) have named properties here."""
    if obj is None or obj is UNDEFINED:
        kind = "null" if obj is None else "undefined"
        raise error(f"Cannot read properties of {kind} (reading '{key}')")
    if isinstance(obj, dict):
        return obj.get(key, UNDEFINED)
    return UNDEFINED


_INDEX_KEY = re.compile(r"0|[1-9][0-9]*")


def _entries(obj: Any) -> list[tuple[str, Any]]:
    """Object.entries: integer-like keys first, ascending, then the others in insertion order."""
    if isinstance(obj, dict):
        index = {k for k in obj if _INDEX_KEY.fullmatch(k) and int(k) < 2**32 - 1}
        order = [*sorted(index, key=int), *(k for k in obj if k not in index)]
        return [(k, obj[k]) for k in order]
    if isinstance(obj, list | str):
        return [(str(i), v) for i, v in enumerate(obj)]
    return []


def _js_int(text: str) -> int | float:
    """A JSON integer as JavaScript holds it: a double (exact below 2**53)."""
    value = int(text)
    return value if abs(value) <= 2**53 else float(text)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def _json_parse(data: bytes, error: type[Exception]) -> Any:
    """TextDecoder().decode then JSON.parse."""
    text = data.decode("utf-8", errors="replace").removeprefix("\ufeff")
    try:
        return json.loads(text, parse_int=_js_int, parse_constant=_no_constant)
    except (ValueError, RecursionError) as e:
        raise error(f"SyntaxError: {e}") from e


# --- base64, as @protobufjs/base64 1.1.2 ------------------------------------------------------

_B64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/"
_B64_VALUE = {c: i for i, c in enumerate(_B64)}


def _b64_promised_length(text: str) -> int:
    """The byte count the decoder allots: 3/4 of the length, less the "=" in quantum places 3-4."""
    if not text:
        return 0
    pad = 0
    p = len(text) - 1
    while p % 4 > 1 and text[p] == "=":
        pad += 1
        p -= 1
    return math.floor(len(text) * 3 / 4 - pad)


def _b64_decode(text: str, path: str) -> bytes:
    promised = _b64_promised_length(text)
    out: list[int] = []
    state = 0  # characters of the current 4-character quantum read so far
    prev = 0
    for ch in text:
        if ch == "=" and state > 1:
            break
        value = _B64_VALUE.get(ch)
        if value is None:
            raise AppMessageError("invalid encoding")
        if state == 1:
            out.append((prev << 2 | value >> 4) & 0xFF)
        elif state == 2:
            out.append((prev << 4 | value >> 2) & 0xFF)
        elif state == 3:
            out.append((prev << 6 | value) & 0xFF)
        prev = value
        state = (state + 1) % 4
    if state == 1:
        raise AppMessageError("invalid encoding")
    if len(out) != promised:
        raise AppMessageError(f"Failed to decode base64 data for {path}")
    return bytes(out)


# --- the schema -------------------------------------------------------------------------------


def _object_post(schema: Any, type_name: str, key_path: list[str]) -> _Post | None:
    """Check one object schema; its message post-processing, or None if there is none."""
    kind = _get(schema, "type", AppRefused)
    if kind != "object":
        raise AppRefused(
            f'Expected "type": "object" for schema {type_name}, got {_stringify(kind)}'
        )
    properties = _get(schema, "properties", AppRefused)
    if properties is None or properties is UNDEFINED:
        properties = {}
    steps: list[Callable[[Any], None]] = []
    for name, field in _entries(properties):
        path = ".".join([*key_path, name])
        one_of = _get(field, "oneOf", AppRefused)
        if isinstance(one_of, list):
            if all(_is_number(_get(alt, "const", AppRefused)) for alt in one_of):
                continue  # an enum: a number, nothing to convert
            raise AppRefused(
                f"Unsupported type for {path}: oneOf alternatives must have number values"
            )
        kind = _get(field, "type", AppRefused)
        if kind in ("boolean", "number", "integer"):
            continue
        if kind == "string":
            encoding = _get(field, "contentEncoding", AppRefused)
            if encoding is UNDEFINED:
                continue
            if encoding != "base64":
                raise AppRefused(f"Unsupported contentEncoding {_stringify(encoding)} in {path}")
            steps.append(_base64_step(name, path))
        elif kind == "object":
            nested = _object_post(field, f"{type_name}.{name}", [*key_path, name])
            steps.append(_object_step(name, nested))
        elif kind == "array":
            items = _get(field, "items", AppRefused)
            item_kind = _get(items, "type", AppRefused)
            if item_kind in ("boolean", "number", "integer"):
                continue
            if item_kind == "string":
                encoding = _get(items, "contentEncoding", AppRefused)
                if encoding is not UNDEFINED and encoding is not None:
                    raise AppRefused(
                        f"Unsupported contentEncoding {_stringify(encoding)} for array item {path}"
                    )
                continue
            if item_kind == "object":
                item_post = _object_post(items, f"{type_name}.{name}", [*key_path, name])
                steps.append(_array_step(name, item_post))
                continue
            raise AppRefused(f"Unsupported type {_stringify(item_kind)} for array item {path}")
        else:
            raise AppRefused(f"Unsupported type {_stringify(kind)} for {path}")
    if not steps:
        return None

    def post(value: Any) -> Any:
        for step in reversed(steps):  # the app chains them, the last field's first
            step(value)
        return value

    return post


def _base64_step(name: str, path: str) -> Callable[[Any], None]:
    def step(value: Any) -> None:
        text = _get(value, name, AppMessageError)
        if isinstance(text, str):
            value[name] = _b64_decode(text, path)

    return step


def _object_step(name: str, nested: _Post | None) -> Callable[[Any], None]:
    def step(value: Any) -> None:
        inner = _get(value, name, AppMessageError)
        if isinstance(inner, dict | list) and nested is not None:
            value[name] = nested(inner)

    return step


def _array_step(name: str, item_post: _Post | None) -> Callable[[Any], None]:
    def step(value: Any) -> None:
        items = _get(value, name, AppMessageError)
        if isinstance(items, list) and item_post is not None:
            value[name] = [item_post(item) for item in items]

    return step


# --- the channel ------------------------------------------------------------------------------


def json_reader(
    schema_name: str,
    schema_encoding: str | None,
    schema_data: bytes,
    *,
    message_encoding: str = "json",
) -> Callable[[bytes], object]:
    """The app's decoder for one channel: a function from a message's bytes to what the panels
    see, or AppRefused where the app refuses the channel. `schema_encoding=None` is a channel
    without schema (schema id 0); name and data are then ignored. A decoding failure of one
    message raises AppMessageError. Non-JSON encodings the app accepts raise NotImplementedError.
    """
    has_schema = schema_encoding is not None
    if (
        has_schema
        and schema_encoding in ("ros1msg", "ros2msg", "ros2idl")
        and len(schema_data) == 0
        and schema_name not in _KNOWN_EMPTY_SCHEMA_NAMES
    ):
        raise AppRefused(f"Schema for {schema_name} is empty")

    if message_encoding == "json":
        if has_schema and schema_encoding != "jsonschema":
            raise AppRefused(
                f"Message encoding json with schema encoding '{schema_encoding}' is not supported"
                " (expected jsonschema or no schema)"
            )
        post: _Post | None = None
        if has_schema and len(schema_data) > 0:
            schema = _json_parse(schema_data, AppRefused)
            if schema is not None:  # `null` counts as no schema
                if _typeof(schema) != "object":
                    raise AppRefused(f"Invalid schema, expected JSON object, got {_typeof(schema)}")
                post = _object_post(schema, schema_name, [])

        def read(data: bytes) -> object:
            value = _json_parse(data, AppMessageError)
            return value if post is None else post(value)

        return read

    wanted = {
        "flatbuffer": ("flatbuffer",),
        "protobuf": ("protobuf",),
        "ros1": ("ros1msg",),
        "cdr": ("ros2msg", "ros2idl", "omgidl"),
    }.get(message_encoding)
    if wanted is None:
        raise AppRefused(f"Unsupported encoding {message_encoding}")
    if schema_encoding not in wanted:
        having = "no encoding" if not has_schema else f"schema encoding '{schema_encoding}'"
        expected = '"ros2msg" or "ros2idl"' if message_encoding == "cdr" else wanted[0]
        raise AppRefused(
            f"Message encoding {message_encoding} with {having} is not supported"
            f" (expected {expected})"
        )
    raise NotImplementedError(f"the app reads {message_encoding}; this checker reads only JSON")


def mcap_channel_reader(channel: Any, schema: Any) -> Callable[[bytes], object]:
    """json_reader for an `mcap` Channel record and its Schema record (None for schema id 0)."""
    if schema is None:
        if channel.schema_id != 0:
            raise AppRefused(
                f"Missing schema info for schema id {channel.schema_id}"
                f" (channel {channel.id}, topic {channel.topic})"
            )
        return json_reader("", None, b"", message_encoding=channel.message_encoding)
    return json_reader(
        schema.name, schema.encoding, schema.data, message_encoding=channel.message_encoding
    )


# --- the 3-D panel ----------------------------------------------------------------------------

_JS_SPACE = "\t\n\v\f\r \u00a0\u1680\u2028\u2029\u202f\u205f\u3000\ufeff" + "".join(
    chr(c) for c in range(0x2000, 0x200B)
)
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_PREFIXED = re.compile(r"0([xX][0-9a-fA-F]+|[oO][0-7]+|[bB][01]+)")


def _string_to_number(text: str) -> float:
    text = text.strip(_JS_SPACE)
    if not text:
        return 0.0
    if text in ("Infinity", "+Infinity", "-Infinity"):
        return -math.inf if text[0] == "-" else math.inf
    if _PREFIXED.fullmatch(text):
        return float(int(text, 0))
    if _DECIMAL.fullmatch(text):
        return float(text)
    return math.nan


def _to_number(value: Any) -> float:
    """JavaScript's Number(value) for what JSON.parse gives."""
    if value is None:
        return 0.0
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, float):
        return value
    if isinstance(value, int):  # as the double JavaScript would hold
        try:
            return float(value)
        except OverflowError:
            return math.copysign(math.inf, value)
    if isinstance(value, str):
        return _string_to_number(value)
    if isinstance(value, list):  # through its string: "" is 0, "x" is x, "a,b" is NaN
        if not value:
            return 0.0
        if len(value) > 1 or isinstance(value[0], bool | dict):
            return math.nan
        return _to_number(value[0])
    return math.nan


def _to_uint8(value: Any) -> int:
    number = _to_number(value)
    if math.isnan(number) or math.isinf(number):
        return 0
    return math.trunc(number) % 256


def normalize_byte_array(value: object) -> bytes:
    """What the 3-D panel makes of a Grid's or an image's `data`."""
    if value is None or value is UNDEFINED:
        return b""
    if isinstance(value, bytes):  # a Uint8Array
        return value
    if isinstance(value, bytearray | memoryview):  # an ArrayBuffer
        return bytes(value)
    if isinstance(value, list):
        return bytes(_to_uint8(item) for item in value)
    return b""  # a string, a number, an object, another typed array
