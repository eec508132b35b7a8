"""`record export --ros2`: a recording as a rosbag2 bag, read by tools we did not write —
rosbags' Reader and its Jazzy typestore, mcap-ros2-support's decoder, and under node the
Foxglove app's own ROS 2 decoders (@foxglove/rosmsg, @foxglove/rosmsg2-serialization). The
values are checked against the recording's raw msgpack, unpacked here with msgpack alone."""

from __future__ import annotations

import base64
import contextlib
import json
import math
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

import msgpack
import pytest
import yaml
from conftest import ROOT
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)
CELL = 0.1


def export(recording: Path, bag: Path) -> subprocess.CompletedProcess:
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "export", str(recording), "--ros2", str(bag)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done


def raw(recording: Path) -> dict[str, list[dict]]:
    """Every raw channel's messages, unpacked with msgpack alone, by key."""
    out: dict[str, list[dict]] = defaultdict(list)
    with recording.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.topic.startswith("raw/"):
                with contextlib.suppress(ValueError):
                    out[channel.topic[4:]].append(msgpack.unpackb(message.data))
    return out


def messages(bag: Path) -> list[tuple[str, str, bytes, object]]:
    """(topic, type, CDR, message) of every message in the bag, by rosbags."""
    with Reader(bag) as reader:
        return [
            (c.topic, c.msgtype, bytes(data), JAZZY.deserialize_cdr(data, c.msgtype))
            for c, _t, data in reader.messages()
        ]


def heading(q) -> float:
    return 2 * math.atan2(q.z, q.w)


@pytest.fixture(scope="module")
def navlab_bag(navlab_recording, tmp_path_factory):
    bag = tmp_path_factory.mktemp("ros2") / "navlab"
    done = export(navlab_recording, bag)
    return bag, done


def test_the_bag_is_rosbag2_and_every_message_reads_with_the_jazzy_typestore(navlab_bag):
    bag, done = navlab_bag
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "navlab.mcap"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["version"] == 9
    got = messages(bag)
    assert len(got) == meta["message_count"] > 1000
    topics = {
        t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]
    }
    for name in ("/map", "/tf", "/goal", "/markers", "/obs1/pose", "/obs1/plan", "/obs1/target"):
        assert name in topics, sorted(topics)
    for meta_topic in topics.values():
        # the hash rosbags computes for the type, and CDR only
        assert meta_topic["type_description_hash"] == JAZZY.hash_rihs01(meta_topic["type"])
        assert meta_topic["serialization_format"] == "cdr"
    assert "transient_local" in str(topics["/map"]["offered_qos_profiles"]).lower()
    assert "volatile" in str(topics["/tf"]["offered_qos_profiles"]).lower()
    with (bag / "navlab.mcap").open("rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
        records = [m.name for m in reader.iter_metadata()]
    assert header.profile == "ros2"
    assert summary.statistics is not None and summary.statistics.message_count == len(got)
    assert records == ["rosbag2"]
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    grid = next(s for s in summary.schemas.values() if s.name == "nav_msgs/msg/OccupancyGrid")
    # the dependencies concatenated after the type's own definition, as rosbag2 writes them
    assert "=" * 80 + "\nMSG: std_msgs/Header\n" in grid.data.decode()
    assert "/map" in done.stdout and "ros2 bag play" in done.stdout


def test_the_last_map_is_the_runs_final_known_map_cell_by_cell(navlab_bag, navlab_recording):
    bag, _ = navlab_bag
    maps = [m for topic, _t, _d, m in messages(bag) if topic == "/map"]
    last = maps[-1]
    final = json.loads(navlab_recording.with_name("run.json").read_text())["known"]
    rows, cols = len(final), len(final[0])
    assert (last.info.width, last.info.height) == (rows, cols)
    assert math.isclose(last.info.resolution, CELL, rel_tol=1e-6)
    assert last.header.frame_id == "map"
    chars = {-1: "?", 0: ".", 100: "#"}
    # cell (i along x, j along y) at data[i + j · width]: row k of ours is x, column j is y
    got = ["".join(chars[int(last.data[r + c * rows])] for c in range(cols)) for r in range(rows)]
    assert got == final


def test_poses_and_transforms_are_the_recordings(navlab_bag, navlab_recording):
    bag, _ = navlab_bag
    recorded = raw(navlab_recording)
    got = messages(bag)
    robots = sorted(
        k.split("/")[1] for k in recorded if k.startswith("robot/") and k.endswith("/pose")
    )
    assert robots == ["actor", "obs1", "obs2", "obs3"]
    transforms = Counter()
    for topic, _t, _d, m in got:
        if topic == "/tf":
            for t in m.transforms:
                assert t.header.frame_id == "map"
                transforms[t.child_frame_id] += 1
    for robot in robots:
        poses = [m for topic, _t, _d, m in got if topic == f"/{robot}/pose"]
        theirs = [p for p in recorded[f"robot/{robot}/pose"] if p["robot"] == robot]
        assert len(poses) == len(theirs) == transforms[f"{robot}/base_link"]
        last, mine = poses[-1], theirs[-1]
        assert (
            math.dist((last.pose.position.x, last.pose.position.y), (mine["x"], mine["y"])) < 0.01
        )
        assert abs(math.remainder(heading(last.pose.orientation) - mine["theta"], math.tau)) < 1e-6
        # the sender's stamp, to the nanosecond's rounding
        assert abs(last.header.stamp.sec + last.header.stamp.nanosec * 1e-9 - mine["stamp"]) < 1e-6
    plan = recorded["plan"][-1]
    for robot, target in zip(plan["robots"], plan["targets"], strict=True):
        if tuple(target) == (-1, -1):
            continue
        last = [m for topic, _t, _d, m in got if topic == f"/{robot}/target"][-1]
        assert (last.pose.position.x, last.pose.position.y) == pytest.approx(
            ((target[0] + 0.5) * CELL, (target[1] + 0.5) * CELL)
        )
    goal = [m for topic, _t, _d, m in got if topic == "/goal"][-1]
    g = recorded["plan"][0]["goal"]
    assert (goal.pose.position.x, goal.pose.position.y) == pytest.approx(
        ((g[0] + 0.5) * CELL, (g[1] + 0.5) * CELL)
    )
    markers = [m for topic, _t, _d, m in got if topic == "/markers"][-1].markers
    assert markers[0].action == 3  # DELETEALL, then this step's
    assert {m.ns for m in markers[1:]} >= {"robots", "labels", "targets", "goal"}
    assert sorted(m.text for m in markers if m.ns == "labels") == robots


def test_mcap_ros2_support_decodes_every_message(navlab_bag):
    from mcap_ros2.decoder import DecoderFactory

    bag, _ = navlab_bag
    n = 0
    with (bag / "navlab.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            n += 1
            if channel.topic == "/obs1/pose":
                assert decoded.header.frame_id == "map"
    assert n == len(messages(bag))


def foxglove_read(items: list[tuple[str, str, bytes]]) -> list[dict]:
    """Decoded by the Foxglove app's own ROS 2 decoders under node (tests/ws_app/ros2.mjs)."""
    from app_ws import APP, ensure_client, unavailable_reason

    if ensure_client() is None:
        pytest.skip(unavailable_reason)
    lines, seen = [], set()
    for name, text, data in items:
        item = {"schema": name, "data": base64.b64encode(data).decode()}
        if name not in seen:
            item["text"] = text
            seen.add(name)
        lines.append(json.dumps(item))
    done = subprocess.run(
        ["node", str(APP / "ros2.mjs")],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines()]


def schema_texts(path: Path) -> dict[str, str]:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    return {s.name: s.data.decode() for s in summary.schemas.values()}


def test_the_foxglove_apps_ros2_decoders_read_every_message_alike(navlab_bag):
    bag, _ = navlab_bag
    got = messages(bag)
    texts = schema_texts(bag / "navlab.mcap")
    read = foxglove_read([(msgtype, texts[msgtype], data) for _t, msgtype, data, _m in got])
    assert len(read) == len(got)
    errors = [r for r in read if "error" in r]
    assert errors == []
    for (topic, _msgtype, _d, ours), theirs in zip(got, read, strict=True):
        if topic == "/map":
            assert theirs["data"] == [int(v) for v in ours.data]
            assert theirs["info"]["width"] == ours.info.width
        elif topic.endswith("/pose"):
            assert theirs["pose"]["position"]["x"] == pytest.approx(ours.pose.position.x)
            assert theirs["header"]["frame_id"] == "map"
        elif topic == "/tf":
            assert theirs["transforms"][0]["child_frame_id"] == ours.transforms[0].child_frame_id
        elif topic == "/markers":
            assert len(theirs["markers"]) == len(ours.markers)


def test_a_camera_missions_bag_carries_its_frames(camera_mission, tmp_path):
    _done, recording = camera_mission
    bag = tmp_path / "camera"
    export(recording, bag)
    got = messages(bag)
    frames = [m for topic, _t, _d, m in got if topic == "/camera/image/compressed"]
    assert frames and all(m.format == "jpeg" and bytes(m.data[:2]) == b"\xff\xd8" for m in frames)
    assert frames[0].header.frame_id == "camera"
    static = [m for topic, _t, _d, m in got if topic == "/tf_static"]
    assert len(static) == 1 and static[0].transforms[0].child_frame_id == "camera"
    truth = [m for topic, _t, _d, m in got if topic == "/obs1/true_pose"]
    assert truth, "the rendered camera's world publishes the true poses"
    texts = schema_texts(bag / "camera.mcap")
    sample = [(msgtype, texts[msgtype], data) for topic, msgtype, data, _m in got
              if topic in ("/camera/image/compressed", "/tf_static", "/rosout")]  # fmt: skip
    read = foxglove_read(sample)
    assert [r for r in read if "error" in r] == []
    image = next(r for r in read if "format" in r)
    assert image["format"] == "jpeg"


def test_a_restarted_recordings_parts_export_as_one_bag(navlab_recording, navlab_bag, tmp_path):
    """The recording cut in two at its middle message, as a restarted recorder leaves it
    (run.mcap, run.part2.mcap): the bag of both holds what the whole one's does."""
    with navlab_recording.open("rb") as f:
        items = list(make_reader(f).iter_messages(log_time_order=True))
    middle = len(items) // 2
    for name, chunk in (("run.mcap", items[:middle]), ("run.part2.mcap", items[middle:])):
        with (tmp_path / name).open("wb") as out:
            writer = McapWriter(out)
            writer.start()
            ids: dict[int, int] = {}
            for schema, channel, message in chunk:
                if channel.id not in ids:
                    sid = (
                        writer.register_schema(schema.name, schema.encoding, schema.data)
                        if schema
                        else 0
                    )
                    ids[channel.id] = writer.register_channel(
                        channel.topic, channel.message_encoding, sid, channel.metadata
                    )
                writer.add_message(
                    ids[channel.id], message.log_time, message.data, message.publish_time
                )
            writer.finish()
    bag = tmp_path / "both"
    done = export(tmp_path / "run.mcap", bag)
    assert "from 2 parts" in done.stdout
    whole = Counter(topic for topic, *_ in messages(navlab_bag[0]))
    assert Counter(topic for topic, *_ in messages(bag)) == whole


def test_record_info_reads_the_exported_file_and_export_refuses_in_one_line(navlab_bag, tmp_path):
    bag, _ = navlab_bag
    info = subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", "info", str(bag / "navlab.mcap")],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert info.returncode == 0, info.stderr
    assert "nav_msgs/msg/OccupancyGrid" in info.stdout and "cdr" in info.stdout
    for args, message in (
        (["record", "export", str(bag / "navlab.mcap")], "--ros2 DIR"),
        (
            ["record", "export", str(tmp_path / "none.mcap"), "--ros2", str(tmp_path / "b")],
            "no such file",
        ),
        (["record", "export", str(bag / "navlab.mcap"), "--ros2", str(bag)], "already exists"),
    ):
        done = subprocess.run(
            [sys.executable, "-m", "seeingeye", *args],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=60,
        )
        assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr, (
            done.stderr
        )
        assert len(done.stderr.strip().splitlines()) == 1
