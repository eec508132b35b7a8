import contextlib
import math

import msgpack
import pytest
from hypothesis import given
from hypothesis import strategies as st

from base.messages import (
    VERSION,
    Command,
    MessageError,
    Mission,
    Plan,
    Pose,
    Report,
    decode,
    encode,
)

EXAMPLES = [
    Pose("obs1", 0.15, 0.25, -1.5, 12.5),
    Pose("actor", 1.0, 2.0, 0.0, 0.0, stale=True),
    Command("obs2", 7, (3, 4), (9, 9)),
    Command("obs2", 7, (3, 4)),
    Report("obs3", 7, (3, 4), True, [(2, 3, 0), (2, 4, 1), (2, 5, -1)]),
    Report("actor", 1, (0, 0), False, []),
    Mission(12, "running", 48.5, ["obs1", "actor"], ["obs2"]),
    Plan(5, ["obs1"], [(2, 2)], [[(1, 1), (1, 2), (2, 2)]], (9, 15), 12.5, 0.0),
]


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: type(m).KIND)
def test_every_message_round_trips(message):
    assert decode(encode(message), type(message)) == message


def test_a_plan_of_an_older_recording_still_reads():
    """Plans recorded before 2026-12-23 listed the frontier's cells; the views now take F
    from the map, and the coordinator sends the field empty."""
    old = {"kind": "plan", "v": VERSION, "step": 5, "robots": ["obs1"], "targets": [[2, 2]]}
    old |= {"paths": [[]], "frontier": [[0, 3], [1, 3]], "goal": None, "eta": 1.0, "gamma": 0}
    plan = decode(msgpack.packb(old), Plan)
    assert plan.frontier == [(0, 3), (1, 3)] and plan.goal is None
    assert msgpack.unpackb(encode(EXAMPLES[-1]))["frontier"] == []


def body(**fields):
    base = {"kind": "command", "v": VERSION, "robot": "obs1", "step": 3, "cell": [1, 2]}
    base.update(fields)
    return msgpack.packb({k: v for k, v in base.items() if v is not ...})


@pytest.mark.parametrize(
    ("payload", "reason"),
    [
        (b"", "not msgpack"),
        (b"\xc1", "not msgpack"),
        (encode(EXAMPLES[2])[:-2], "not msgpack"),
        (msgpack.packb([1, 2, 3]), "expected a map"),
        (body(kind="report"), "expected kind 'command'"),
        (body(v=VERSION + 1), f"schema version {VERSION + 1}"),
        (body(v=...), "schema version None"),
        (body(step=...), "missing field 'step'"),
        (body(extra=1), "unknown fields ['extra']"),
        (body(step=True), "command.step: expected an integer"),
        (body(step=3.5), "command.step: expected an integer"),
        (body(cell=[1]), "command.cell: expected 2 items"),
        (body(cell=[1, "2"]), "command.cell: expected an integer"),
        (body(robot=5), "command.robot: expected a string"),
        (body(target="x"), "command.target: expected 2 items"),
        (msgpack.packb({1: 2}), "not msgpack"),
    ],
)
def test_bad_payloads_are_refused_with_a_reason(payload, reason):
    with pytest.raises(MessageError, match=reason.replace("[", r"\[").replace("(", r"\(")):
        decode(payload, Command)


def test_numbers_must_be_finite():
    bad = msgpack.packb(
        {
            "kind": "pose",
            "v": VERSION,
            "robot": "a",
            "x": math.nan,
            "y": 0.0,
            "theta": 0.0,
            "stamp": 0.0,
        }
    )
    with pytest.raises(MessageError, match="finite"):
        decode(bad, Pose)
    ints = msgpack.packb(
        {"kind": "pose", "v": VERSION, "robot": "a", "x": 1, "y": 2, "theta": 0, "stamp": 0}
    )
    assert decode(ints, Pose).x == 1.0  # an integer is a number


@given(st.binary(max_size=64))
def test_random_bytes_never_raise_anything_but_message_error(payload):
    for kind in (Pose, Command, Report, Mission):
        with contextlib.suppress(MessageError):
            decode(payload, kind)


def test_only_bus_messages_encode():
    with pytest.raises(TypeError):
        encode({"kind": "command"})


def test_no_message_has_a_field_named_like_the_envelope():
    import dataclasses

    from base.messages import MESSAGES

    for kind in MESSAGES.values():  # `kind` and `v` on the wire are the kind and the version
        assert not {f.name for f in dataclasses.fields(kind)} & {"kind", "v"}, kind


def test_a_key_outside_the_topic_table_or_of_another_type_is_refused():
    from base.messages import Command, Pose, WorldMap, check_key

    check_key("robot/obs1/pose", Pose, "put")
    check_key("robot/*/pose", Pose, "put")
    check_key("world/map", WorldMap, "query")
    check_key("robot/obs1/history/12", None, "query")
    with pytest.raises(ValueError, match="holds nothing"):
        check_key("robot/obs1/posture", Pose, "put")
    with pytest.raises(ValueError, match="holds put of Pose, not put of Command"):
        check_key("robot/obs1/pose", Command, "put")
    with pytest.raises(ValueError, match="holds query of WorldMap, not put"):
        check_key("world/map", WorldMap, "put")


def test_every_key_the_code_names_is_in_the_topic_table():
    """Each `publish`, `subscribe`, `serve` and `fetch` of the packages, read from the source
    (an f-string's fields as `*`): the table is the one place keys are defined."""
    import ast

    from conftest import ROOT

    from base.messages import topic_of

    verbs = {"publish": "put", "subscribe": "put", "serve": "query", "fetch": "query"}
    named, wrong = 0, []
    for package in ("base", "coordinator", "sim", "agents", "camera_gps", "seeingeye"):
        for path in sorted((ROOT / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if not (
                    isinstance(node, ast.Call)
                    and isinstance(node.func, ast.Attribute)
                    and node.func.attr in verbs
                    and node.args
                ):
                    continue
                first = node.args[0]
                if isinstance(first, ast.Constant) and isinstance(first.value, str):
                    key = first.value
                elif isinstance(first, ast.JoinedStr):
                    key = "".join(
                        v.value if isinstance(v, ast.Constant) else "*" for v in first.values
                    )
                else:
                    continue  # a key made elsewhere: checked when it is used (Bus)
                named += 1
                topic = topic_of(key)
                if topic is None or topic.traffic != verbs[node.func.attr]:
                    wrong.append(f"{path.relative_to(ROOT)}:{node.lineno} {key}")
    assert named >= 30 and wrong == []
