"""The Foxglove-app checker of tests/foxglove_app.py, on hand-made schemas."""

from __future__ import annotations

import base64
import io
import json

import pytest
from foxglove_app import (
    AppMessageError,
    AppRefused,
    json_reader,
    mcap_channel_reader,
    normalize_byte_array,
)
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer


def reader(schema: object, name: str = "thing"):
    return json_reader(name, "jsonschema", json.dumps(schema).encode())


def obj(**properties: object) -> dict:
    return {"type": "object", "properties": properties}


def msg(value: object) -> bytes:
    return json.dumps(value).encode()


BYTES = {"type": "string", "contentEncoding": "base64"}
INTS = {"type": "array", "items": {"type": "integer"}}


# --- refused schemas --------------------------------------------------------------------------


def test_an_array_of_arrays_is_refused():
    schema = obj(step={"type": "integer"}, paths={"type": "array", "items": INTS})
    with pytest.raises(AppRefused) as refused:
        reader(schema)
    assert str(refused.value) == 'Unsupported type "array" for array item paths'
    reader(obj(step={"type": "integer"}, paths=INTS))  # one level of array is fine


def test_the_refusal_names_the_path_inside_nested_objects():
    with pytest.raises(AppRefused, match=r'^Unsupported type "array" for array item plan\.cells$'):
        reader(obj(plan=obj(cells={"type": "array", "items": INTS})))


@pytest.mark.parametrize(
    ("schema", "message"),
    [
        (
            {"type": "array", "items": INTS},
            'Expected "type": "object" for schema thing, got "array"',
        ),
        ({"properties": {}}, 'Expected "type": "object" for schema thing, got undefined'),
        (
            {"type": ["object", "null"]},
            'Expected "type": "object" for schema thing, got ["object","null"]',
        ),
        (obj(x={"type": ["number", "null"]}), 'Unsupported type ["number","null"] for x'),
        (obj(x={"type": "null"}), 'Unsupported type "null" for x'),
        (obj(x={"$ref": "#/defs/x"}), "Unsupported type undefined for x"),
        (obj(x={"anyOf": [{"type": "string"}]}), "Unsupported type undefined for x"),
        (
            obj(x={"type": "string", "contentEncoding": "base16"}),
            'Unsupported contentEncoding "base16" in x',
        ),
        (
            obj(x={"type": "array", "items": BYTES}),
            'Unsupported contentEncoding "base64" for array item x',
        ),
        (
            obj(x={"type": "array", "items": {"type": ["integer", "null"]}}),
            'Unsupported type ["integer","null"] for array item x',
        ),
        (
            obj(x={"oneOf": [{"const": 1, "title": "A"}, {"const": "b", "title": "B"}]}),
            "Unsupported type for x: oneOf alternatives must have number values",
        ),
    ],
)
def test_refused_schemas_in_the_apps_words(schema: object, message: str):
    with pytest.raises(AppRefused) as refused:
        reader(schema)
    assert str(refused.value) == message


def test_what_the_app_accepts():
    reader({"type": "object"})  # no properties: any object
    reader(obj(kind={"oneOf": [{"const": 0, "title": "A"}, {"const": 1, "title": "B"}]}))
    reader(obj(names={"type": "array", "items": {"type": "string", "contentEncoding": None}}))
    read = reader(obj(x={"type": "number", "description": "ignored", "minimum": 0}))
    assert read(msg({"x": 1.5, "extra": [[1]]})) == {"x": 1.5, "extra": [[1]]}


def test_a_schema_that_is_not_an_object():
    with pytest.raises(AppRefused, match=r"^Invalid schema, expected JSON object, got string$"):
        json_reader("thing", "jsonschema", b'"object"')
    with pytest.raises(AppRefused, match="SyntaxError"):
        json_reader("thing", "jsonschema", b"{not json")


# --- base64 fields ----------------------------------------------------------------------------


def test_a_bytes_field_without_content_encoding_stays_a_string_and_the_panel_sees_nothing():
    read = reader(obj(data={"type": "string"}))
    grid = read(msg({"data": base64.b64encode(b"\x00\x01\xff").decode()}))
    assert grid == {"data": "AAH/"}
    assert normalize_byte_array(grid["data"]) == b""


def test_a_bytes_field_with_content_encoding_becomes_the_bytes():
    read = reader(obj(data=BYTES, column_count={"type": "integer"}))
    grid = read(msg({"data": "AAH/", "column_count": 3}))
    assert grid == {"data": b"\x00\x01\xff", "column_count": 3}
    assert normalize_byte_array(grid["data"]) == b"\x00\x01\xff"


def test_an_undeclared_schema_leaves_base64_to_nobody():
    read = reader({"type": "object"}, name="foxglove.Grid")
    grid = read(msg({"column_count": 1, "data": "AAH/"}))
    assert grid["data"] == "AAH/"
    assert normalize_byte_array(grid["data"]) == b""


def test_objects_in_arrays_in_objects_are_decoded_at_every_level():
    entity = obj(
        id={"type": "string"},
        models={"type": "array", "items": obj(data=BYTES, pose=obj(blob=BYTES))},
    )
    read = reader(obj(blob=BYTES, entities={"type": "array", "items": entity}, inner=obj(b=BYTES)))
    value = read(
        msg(
            {
                "blob": "AQI=",
                "inner": {"b": "Aw"},  # padding may be left out
                "entities": [
                    {"id": "e", "models": [{"data": "BA==", "pose": {"blob": "BQ=="}}, {}]},
                    {"id": "f"},  # a missing field is left missing
                    {"id": "g", "models": [{"data": None, "pose": None}]},  # null stays null
                ],
            }
        )
    )
    assert value == {
        "blob": b"\x01\x02",
        "inner": {"b": b"\x03"},
        "entities": [
            {"id": "e", "models": [{"data": b"\x04", "pose": {"blob": b"\x05"}}, {}]},
            {"id": "f"},
            {"id": "g", "models": [{"data": None, "pose": None}]},
        ],
    }


def test_a_null_item_in_an_array_of_objects_fails_the_message():
    read = reader(obj(models={"type": "array", "items": obj(data=BYTES)}))
    with pytest.raises(AppMessageError, match=r"Cannot read properties of null \(reading 'data'\)"):
        read(msg({"models": [None]}))
    # with nothing to convert in the items, the app never looks inside them
    assert reader(obj(models={"type": "array", "items": obj(n=INTS)}))(msg({"models": [None]}))


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("A", "invalid encoding"),  # a lone character in the last quantum
        ("AA AA", "invalid encoding"),  # no whitespace
        ("AAH\n/", "invalid encoding"),
        ("-_8=", "invalid encoding"),  # no URL-safe alphabet
        ("AAAA=", "invalid encoding"),  # "=" where no padding can be
        ("AA=A", "Failed to decode base64 data for grid.data"),  # text after the padding
        ("AA==AAAA", "Failed to decode base64 data for grid.data"),
    ],
)
def test_bad_base64_fails_the_message(text: str, error: str):
    read = reader(obj(grid=obj(data=BYTES)))
    with pytest.raises(AppMessageError) as failed:
        read(msg({"grid": {"data": text}}))
    assert str(failed.value) == error


@given(st.binary(max_size=64), st.booleans())
def test_base64_round_trip(raw: bytes, padded: bool):
    text = base64.b64encode(raw).decode()
    read = reader(obj(data=BYTES))
    assert read(msg({"data": text if padded else text.rstrip("=")})) == {"data": raw}


# --- channels ---------------------------------------------------------------------------------


def test_a_schemaless_json_channel_is_plain_json():
    for read in (
        json_reader("", None, b""),  # no schema at all (schema id 0)
        json_reader("thing", "jsonschema", b""),  # a jsonschema schema with an empty body
        json_reader("thing", "jsonschema", b"null"),
    ):
        assert read(msg({"data": "AAH/", "paths": [[[1, 2]]]})) == {
            "data": "AAH/",
            "paths": [[[1, 2]]],
        }
        assert read(b"\xef\xbb\xbf[1, 2.5]") == [1, 2.5]  # a byte-order mark is dropped
        with pytest.raises(AppMessageError, match="SyntaxError"):
            read(b'{"x": NaN}')  # JSON.parse has no NaN


def test_a_json_channel_needs_a_jsonschema_schema_or_none():
    with pytest.raises(AppRefused) as refused:
        json_reader("thing", "protobuf", b"")
    assert str(refused.value) == (
        "Message encoding json with schema encoding 'protobuf' is not supported"
        " (expected jsonschema or no schema)"
    )
    with pytest.raises(AppRefused, match="schema encoding '' is not supported"):
        json_reader("thing", "", b"")  # an empty encoding is not "no schema"


def test_a_msgpack_channel_is_refused():
    for schema_encoding in (None, "jsonschema"):
        with pytest.raises(AppRefused) as refused:
            json_reader("pose", schema_encoding, b"", message_encoding="msgpack")
        assert str(refused.value) == "Unsupported encoding msgpack"


def test_other_encodings_want_their_own_schemas():
    with pytest.raises(AppRefused) as refused:
        json_reader("", None, b"", message_encoding="protobuf")
    assert str(refused.value) == (
        "Message encoding protobuf with no encoding is not supported (expected protobuf)"
    )
    with pytest.raises(AppRefused, match=r"^Schema for pkg/Thing is empty$"):
        json_reader("pkg/Thing", "ros1msg", b"", message_encoding="ros1")
    with pytest.raises(NotImplementedError):  # the app reads it, this checker does not
        json_reader("pkg.Thing", "protobuf", b"\x0a\x00", message_encoding="protobuf")


def test_channels_of_an_mcap_file():
    out = io.BytesIO()
    writer = Writer(out)
    writer.start()
    plan = writer.register_schema(
        "plan", "jsonschema", json.dumps(obj(paths={"type": "array", "items": INTS})).encode()
    )
    grid = writer.register_schema("grid", "jsonschema", json.dumps(obj(data=BYTES)).encode())
    channels = {
        writer.register_channel("raw/plan", "msgpack", 0): None,
        writer.register_channel("/plan", "json", plan): None,
        writer.register_channel("/map", "json", grid): msg({"data": "AAH/"}),
    }
    for channel_id, data in channels.items():
        writer.add_message(channel_id, 1, data or b"{}", 1)
    writer.finish()
    out.seek(0)
    summary = make_reader(out).get_summary()
    assert summary is not None
    verdicts = {}
    for channel in summary.channels.values():
        try:
            read = mcap_channel_reader(channel, summary.schemas.get(channel.schema_id))
            verdicts[channel.topic] = read(msg({"data": "AAH/"}))
        except AppRefused as refused:
            verdicts[channel.topic] = str(refused)
    assert verdicts == {
        "raw/plan": "Unsupported encoding msgpack",
        "/plan": 'Unsupported type "array" for array item paths',
        "/map": {"data": b"\x00\x01\xff"},
    }


# --- the 3-D panel ----------------------------------------------------------------------------


def test_normalize_byte_array():
    assert normalize_byte_array(b"\x00\x01\xff") == b"\x00\x01\xff"
    assert normalize_byte_array(bytearray(b"\x07")) == b"\x07"
    assert normalize_byte_array([0, 1, 255]) == b"\x00\x01\xff"
    # each element as a JavaScript Uint8Array takes it: truncated, modulo 256
    assert normalize_byte_array([256, -1, 3.7, -3.7, 1e20]) == bytes([0, 255, 3, 253, 0])
    assert normalize_byte_array(["7", " 0x10 ", "x", None, True, [9], [1, 2], {}]) == bytes(
        [7, 16, 0, 0, 1, 9, 0, 0]
    )
    for nothing in (None, "AAH/", "", 5, {"0": 1}, True):
        assert normalize_byte_array(nothing) == b""
