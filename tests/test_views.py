"""Recordings decoded the way the Foxglove app decodes them, never with our own reader.

Protobuf channels go through the official decoders (`mcap-protobuf-support` builds each
message class from the schema in the file; `foxglove-schemas-protobuf` holds Foxglove's own
compiled classes, which must read the same bytes). JSON channels go through `foxglove_app`, a
restatement of the app's JSON Schema reader and its base64 rules, and through `jsonschema`,
which holds every message to its schema's `required` and `additionalProperties`.
"""

from __future__ import annotations

import importlib
import json
import re
from collections import Counter, defaultdict

import jsonschema
import numpy as np
import pytest
from conftest import MapRows, frontier_by_hand
from foxglove_app import json_reader, normalize_byte_array
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from test_processes import LAUNCH, cli

from base.floor import CELL
from base.launchfile import load
from base.mapfile import parse_map
from base.mapstream import MapStream
from base.messages import Plan, encode, kind_of
from seeingeye.recorder import Recorder

ROBOTS = ("obs1", "obs2", "obs3", "actor")
JPEG = b"\xff\xd8\xff"


@pytest.fixture(scope="module")
def camera(camera_mission):
    """A camera mission: rendered frames, true poses beside measured ones."""
    return camera_mission[1]


def official(schema_name: str):
    """Foxglove's own compiled class for a schema name (foxglove.Grid → Grid_pb2.Grid)."""
    short = schema_name.removeprefix("foxglove.")
    return getattr(importlib.import_module(f"foxglove_schemas_protobuf.{short}_pb2"), short)


def decoded(path, steps: int | None = None):
    """(topic, encoding, schema name, log time, publish time, value) of every message, each
    decoded as the app would; a channel the app would refuse fails the test. With `steps`,
    only the messages up to the mission state of that step."""
    factory = DecoderFactory()
    readers: dict[int, object] = {}
    with path.open("rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "msgpack":
                continue  # the lossless copy for replay; the app does not decode msgpack
            if channel.id not in readers:
                if channel.message_encoding == "protobuf":
                    readers[channel.id] = factory.decoder_for("protobuf", schema)
                else:
                    readers[channel.id] = json_reader(schema.name, schema.encoding, schema.data)
            value = readers[channel.id](message.data)
            if channel.message_encoding == "protobuf":
                again = official(schema.name).FromString(message.data)
                assert again.SerializeToString() == value.SerializeToString(), channel.topic
            yield channel, schema, message, value
            if steps is not None and channel.topic == "/mission" and value["step"] >= steps:
                return


def fits(schemas: dict[str, jsonschema.protocols.Validator], schema, data: bytes) -> None:
    """A JSON message against its channel's schema (a closed object, its fields required);
    one validator a schema, the schema itself checked once: validating is then fast."""
    if schema.name not in schemas:
        body = json.loads(schema.data)
        assert body["additionalProperties"] is False and body["required"]
        kind = jsonschema.validators.validator_for(body)
        kind.check_schema(body)
        schemas[schema.name] = kind(body)
    schemas[schema.name].validate(json.loads(data))


@pytest.mark.parametrize("recording", ["navlab_recording", "tours_recording"])
def test_every_message_of_a_mission_decodes_in_the_app_and_fits_its_schema(recording, request):
    """The navlab mission, and a mission of CP's tours (no actor; targets and paths may lie
    on unknown cells)."""
    navlab_recording = request.getfixturevalue(recording)
    counts: Counter[str] = Counter()
    schemas: dict[str, jsonschema.protocols.Validator] = {}
    known_maps: dict[int, list[str]] = {}
    hand = MapRows()
    grids: list[object] = []
    with navlab_recording.open("rb") as f:
        raw = Counter(c.topic for _, c, _ in make_reader(f).iter_messages())
    for channel, schema, message, value in decoded(navlab_recording):
        counts[channel.topic] += 1
        if channel.message_encoding == "json":
            fits(schemas, schema, message.data)
            assert schema.name == kind_of(channel.topic[1:]).KIND, channel.topic
            if channel.topic == "/map":
                rows = hand.take(value)  # the stream's JSON copy, read as a user's tool would
                if rows is not None:
                    known_maps[message.log_time] = rows
        elif channel.topic == "/views/map":
            grids.append((message.log_time, value))
    for topic, n in raw.items():  # every valid message is kept twice, readable and raw
        if topic.startswith("raw/"):
            assert counts[topic[3:]] == n, topic
    for topic in ("/views/map", "/views/robots", "/views/plan", "/tf", "/views/log"):
        assert counts[topic] > 0, topic
    # the Grid is the known map: whole rows of bytes, each cell's colour and occupancy; on a
    # map this small the recorder draws every step's (its byte rate bounds the large maps')
    assert len(grids) == len(known_maps) > 50
    for ns, grid in grids:
        known = parse_map("\n".join(known_maps[ns]), "map")
        data = normalize_byte_array(grid.data)
        assert grid.row_stride == grid.column_count * grid.cell_stride
        assert len(data) == grid.row_stride * known.shape[1]
        assert grid.column_count == known.shape[0]
        names = {f.name: f.offset for f in grid.fields}
        assert {"red", "green", "blue", "alpha", "occupancy"} <= names.keys()
        for (k, j), state in [((0, 0), known[0, 0]), ((9, 15), known[9, 15])]:
            at = j * grid.row_stride + k * grid.cell_stride
            occupancy = int.from_bytes(data[at + names["occupancy"] :][:1], signed=True)
            assert occupancy == {-1: -1, 0: 0, 1: 100}[int(state)]
    last = known_maps[max(known_maps)]
    colours = {data[i : i + 3] for i in range(0, len(data), grid.cell_stride)}
    states = set("".join(last))  # unknown, free and obstacle each have their colour (a
    assert len(colours) == len(states) >= 2, last  # finished exploration has no unknown)


def test_the_plan_view_tiles_the_frontier_of_the_map_before_it(navlab_recording):
    """The coordinator no longer sends F (it grew with the map, every step): the recorder
    draws it from the map it follows. Each plan's faint tiles are the frontier of the map
    message recorded before it, rebuilt by hand from the JSON stream."""
    hand = MapRows()
    rows: list[str] | None = None
    checked = 0
    for channel, _, _, value in decoded(navlab_recording):
        if channel.topic == "/map":
            rows = hand.take(value) or rows
        elif channel.topic == "/views/plan" and rows is not None:
            (entity,) = value.entities
            tiles = {
                (int(cube.pose.position.x // CELL), int(cube.pose.position.y // CELL))
                for cube in entity.cubes
                if cube.size.z < 0.005  # the frontier's flat tiles; targets and goal stand up
            }
            assert tiles == frontier_by_hand(rows)
            checked += bool(tiles)
    assert checked > 20  # steps with a frontier


def test_a_plan_whose_map_never_came_shows_no_frontier(tmp_path):
    """A map message lost (a cut link, a recorder that joined late): the plan of that step
    must not be tiled with an older map's frontier, nor any plan until a keyframe brings the
    map back; every other plan shows its own step's frontier."""
    stream, lost = MapStream("coordinator", every=4), 2
    path = tmp_path / "lost-map.mcap"
    recorder = Recorder(path, "ns", {})
    rows_of: dict[int, list[str]] = {}
    for step in range(8):  # column after column seen, one a step
        rows = ["." * (step + 1) + "?" * (8 - step)] * 5
        rows_of[step] = rows
        known = np.array([[0 if ch == "." else -1 for ch in row] for row in rows], np.int8)
        if step != lost:
            recorder.on_sample("ns/map", encode(stream.message(step, known)), 2 * step + 1)
        else:
            stream.message(step, known)  # sent, never heard
        plan = Plan(step, [], [], [], None, 0.0, 0.0)
        recorder.on_sample("ns/plan", encode(plan), 2 * step + 2)
    recorder.finish()
    shown = {}
    for channel, _, _, value in decoded(path):
        if channel.topic == "/views/plan":
            (entity,) = value.entities
            shown[len(shown)] = {
                (int(cube.pose.position.x // CELL), int(cube.pose.position.y // CELL))
                for cube in entity.cubes
                if cube.size.z < 0.005
            }
    assert len(shown) == 8
    for step, tiles in shown.items():
        if lost <= step < 4:  # the lost delta, and the deltas after it until the keyframe
            assert tiles == set(), step
        else:
            assert tiles == frontier_by_hand(rows_of[step]) != set(), step


def posed(scene) -> bool:
    """Every entity in the floor's frame, and every shape in it placed by a pose."""
    for entity in scene.entities:
        assert entity.frame_id == "floor", entity.id
        shapes = (*entity.cylinders, *entity.arrows, *entity.texts, *entity.cubes, *entity.lines)
        assert all(shape.HasField("pose") for shape in shapes), entity.id
    return True


def test_every_robot_has_a_pose_a_heading_a_label_and_a_frame(navlab_recording):
    scenes, frames = [], set()
    for channel, _, _, value in decoded(navlab_recording):
        if channel.topic in ("/views/robots", "/views/plan"):
            assert posed(value)
        if channel.topic == "/views/robots":
            scenes.append(value)
        elif channel.topic == "/tf":
            frames |= {(t.parent_frame_id, t.child_frame_id) for t in value.transforms}
        elif channel.topic == "/views/plan":
            for entity in value.entities:
                assert all(len(line.points) > 1 for line in entity.lines)
    assert frames == {("floor", f"robot/{r}") for r in ROBOTS}
    last = {e.id: e for e in scenes[-1].entities}
    assert set(last) == {f"robot/{r}" for r in ROBOTS}
    for entity in last.values():
        (_body,), (arrow,), (text,) = entity.cylinders, entity.arrows, entity.texts
        assert text.text.split()[0] == entity.id.removeprefix("robot/")
        assert abs(arrow.pose.orientation.w**2 + arrow.pose.orientation.z**2 - 1) < 1e-9
    observer, actor = last["robot/obs1"].cylinders[0].color, last["robot/actor"].cylinders[0].color
    assert (observer.b, observer.r) > (0.9, 0.1) and actor.r > 0.9 > actor.b  # blue, orange


def test_the_file_describes_its_run_and_stamps_messages_when_sent(navlab_recording):
    config = load(LAUNCH / "navlab-paper.toml")
    with navlab_recording.open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        (meta,) = [m for m in reader.iter_metadata() if m.name == "seeingeye"]
        attached = {a.name: a.data for a in reader.iter_attachments()}
        late = []
        for _, _, message in reader.iter_messages(topics=["/robot/obs1/pose"]):
            sent = json.loads(message.data)["stamp"]
            assert message.publish_time == int(sent * 1e9)
            late.append(message.log_time - message.publish_time)
    assert header.profile == "seeingeye" and header.library.startswith("seeingeye ")
    assert meta.metadata["launch_file"] == str((LAUNCH / "navlab-paper.toml").resolve())
    assert meta.metadata["algorithm"] == "C" and meta.metadata["map"] == config.map
    assert meta.metadata["robots"] == "obs1:observer,obs2:observer,obs3:observer,actor:actor"
    assert len(meta.metadata["git_commit"]) >= 7
    assert attached["navlab-paper.toml"] == (LAUNCH / "navlab-paper.toml").read_bytes()
    assert parse_map(attached["navlab.txt"].decode(), "map").shape == config.truth().shape
    assert json.loads(attached["run.json"])["name"] == config.name
    assert min(late) >= 0 and max(late) < 5e9  # received after it was sent, not long after
    shown = cli("record", "info", str(navlab_recording))
    assert shown.returncode == 0, shown.stderr
    assert re.search(r"\n  duration \d+\.\d s, from 20\d\d-\d\d-\d\dT", shown.stdout)
    assert re.search(r"\n  size [\d.]+ KiB; \d+ chunks, zstd, ", shown.stdout)
    assert "run: navlab-paper (" in shown.stdout and "map navlab.txt, C + MA" in shown.stdout
    assert "attached: navlab-paper.toml, navlab.txt, run.json" in shown.stdout


def test_a_camera_mission_shows_frames_marks_and_true_poses(camera):
    counts: Counter[str] = Counter()
    truth_seen = defaultdict(int)
    schemas: dict[str, jsonschema.protocols.Validator] = {}
    for channel, schema, message, value in decoded(camera, steps=6):  # a whole mission: slow
        counts[channel.topic] += 1
        if channel.message_encoding == "json":
            fits(schemas, schema, message.data)
        if channel.topic == "/views/camera":
            data = normalize_byte_array(value.data)
            assert data[:3] == JPEG and value.format == "jpeg"
        elif channel.topic == "/views/camera_marks":
            assert {t.text for t in value.texts} <= set(ROBOTS)
        elif channel.topic == "/camera/frame":
            assert normalize_byte_array(value["data"])[:3] == JPEG
        elif channel.topic == "/views/robots":
            assert posed(value)
            for entity in value.entities:
                if entity.id.startswith("truth/"):
                    truth_seen[entity.id] += 1
    assert counts["/views/camera"] == counts["/camera/frame"] >= 6  # one a step
    assert counts["/views/camera_marks"] == counts["/views/camera"]
    assert set(truth_seen) == {f"truth/{r}" for r in ROBOTS}
    assert {"frame", "drive", "leds"} <= set(schemas)  # the camera mission's own kinds


def test_every_panel_of_the_shipped_layout_names_a_topic_recorded_with_the_schema_it_reads(
    navlab_recording, camera
):
    layout = json.loads((LAUNCH / "foxglove-layout.json").read_text())
    panels: list[dict] = []

    def walk(node: object) -> None:
        if isinstance(node, dict):
            if node.get("type") == "panel":
                panels.append(node)
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(layout)
    schemas: dict[str, tuple[str, bytes]] = {}
    for path in (navlab_recording, camera):
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id] if channel.schema_id else None
            if schema is not None:
                schemas[channel.topic] = (schema.name, schema.data)
    wanted: list[tuple[str, str]] = []
    for panel in panels:
        config = panel["config"]
        if panel["panelType"] == "ThreeDee":
            for topic in config["topics"]:
                wanted.append((topic, "foxglove.Grid" if topic == "/views/map" else "SceneUpdate"))
        elif panel["panelType"] == "Image":
            wanted.append((config["imageMode"]["imageTopic"], "foxglove.CompressedImage"))
            for topic in config["imageMode"]["annotations"]:
                wanted.append((topic, "foxglove.ImageAnnotations"))
        elif panel["panelType"] == "Log":
            wanted.append((config["topicToRender"], "foxglove.Log"))
        elif panel["panelType"] == "Plot":
            for series in config["paths"]:
                topic, field = series["value"].split(".", 1)
                _, text = schemas[topic]
                assert json.loads(text)["properties"][field]["type"] == "number", series
    assert len(wanted) >= 6, panels
    for topic, schema_name in wanted:
        assert topic in schemas, topic
        assert schemas[topic][0].endswith(schema_name), (topic, schemas[topic][0])
