"""The live bridge to ROS 2, read by ROS 2-over-Zenoh clients that share no code with it:
zenoh-ros2-sdk (PyPI; an independent rmw_zenoh implementation) lists the topics and their
publishers from the liveliness tokens, and a reader written here from rmw_zenoh's design
(a data key per topic, the attachment every sample carries, CDR with its encapsulation
header) decodes `/map` and `/tf` with rosbags. rmw_zenoh's router is stood in for by a Zenoh
router with rmw_zenohd's settings (ROS 2 itself cannot be installed here)."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import textwrap
import threading
import time

import pytest
import zenoh
from conftest import LAUNCH, ROOT
from rosbags.typesys import Stores, get_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)

ROUTER = textwrap.dedent(
    """
    import json, signal, sys, time, zenoh
    c = zenoh.Config()
    c.insert_json5("mode", '"router"')
    c.insert_json5("listen/endpoints", json.dumps([sys.argv[1]]))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "true")
    c.insert_json5("timestamping/enabled", '{"router": true, "peer": true, "client": false}')
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    with zenoh.open(c):
        print("up", flush=True)
        while True:
            time.sleep(1)
    """
)

SDK = textwrap.dedent(
    """
    import json, sys
    from zenoh_ros2_sdk.discovery import get_topic_info, get_topic_names_and_types
    port = int(sys.argv[1])
    for _ in range(10):  # a new session learns the tokens from the router: until it has them
        topics = get_topic_names_and_types(router_ip="127.0.0.1", router_port=port, timeout=2.0)
        if "/map" in dict(topics):
            break
    info = get_topic_info("/map", router_ip="127.0.0.1", router_port=port, timeout=2.0,
                          verbose=True)
    pubs = [(p.node_name, p.node_namespace, p.topic_type, p.type_hash, p.qos)
            for p in (info.publishers if info else [])]
    print(json.dumps({"topics": topics, "map": pubs}), flush=True)
    import os
    os._exit(0)  # the SDK keeps a session open: leave without waiting on it
    """
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sdk_view(port: int) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", SDK, str(port)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


class Reader:
    """A ROS 2 subscriber in the manner of rmw_zenoh: a peer at the router, the publishers
    found from their liveliness tokens, samples taken on each one's data key."""

    def __init__(self, port: int) -> None:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
        self.session = zenoh.open(conf)
        self.samples: dict[str, list[tuple[bytes, bytes | None]]] = {}
        self.lock = threading.Lock()
        self.subscribers = []

    def tokens(self) -> list[str]:
        replies = self.session.liveliness().get("@ros2_lv/0/**", timeout=2.0)
        return [str(r.ok.key_expr) for r in replies if r.ok is not None]

    def follow(self, topic: str, key: str) -> None:
        def take(sample: zenoh.Sample) -> None:
            attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
            with self.lock:
                self.samples.setdefault(topic, []).append((sample.payload.to_bytes(), attachment))

        self.subscribers.append(self.session.declare_subscriber(key, take))

    def close(self) -> None:
        for s in self.subscribers:
            s.undeclare()
        self.session.close()


def publishers(tokens: list[str]) -> dict[str, dict]:
    """The MP tokens by topic, split as rmw_zenoh's liveliness_utils does: admin space,
    domain, zid, nid, id, kind, enclave, namespace, node, topic, type, hash, qos."""
    out = {}
    for token in tokens:
        parts = token.split("/")
        if len(parts) == 13 and parts[5] == "MP":
            topic = parts[9].replace("%", "/")
            out[topic] = {"node": parts[8], "type": parts[10], "hash": parts[11], "qos": parts[12]}
    return out


def ros_type(dds: str) -> str:
    """`nav_msgs::msg::dds_::OccupancyGrid_` → `nav_msgs/msg/OccupancyGrid`."""
    package, kind, _dds, name = dds.split("::")
    return f"{package}/{kind}/{name.rstrip('_')}"


def test_ros2_tools_see_the_mission_and_a_killed_bridge_comes_back(tmp_path):
    port = free_port()
    router = subprocess.Popen(
        [sys.executable, "-c", ROUTER, f"tcp/127.0.0.1:{port}"], stdout=subprocess.PIPE, text=True
    )
    reader = None
    proc = None
    try:
        assert router.stdout.readline().strip() == "up"
        reader = Reader(port)
        out = tmp_path / "run.json"
        proc = subprocess.Popen(
            [sys.executable, "-m", "seeingeye", "launch", str(LAUNCH / "navlab-paper.toml"),
             "--world", "grid", "--speed", "40", "--json", str(out),
             "--ros2", f"tcp/127.0.0.1:{port}"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
        )  # fmt: skip
        lines: list[str] = []
        bridge = None
        for line in proc.stdout:
            lines.append(line)
            if m := re.match(r"started bridge pid (\d+)", line):
                bridge = int(m.group(1))
            if line.startswith("step 0:"):
                break
        assert bridge is not None, "".join(lines)
        deadline = time.monotonic() + 30
        found: dict[str, dict] = {}
        while time.monotonic() < deadline and "/map" not in found:
            found = publishers(reader.tokens())
            time.sleep(0.2)
        tokens = reader.tokens()
        assert any(t.split("/")[5:6] == ["NN"] and t.endswith("/seeingeye_bridge") for t in tokens)
        for name in ("/map", "/tf", "/goal", "/markers", "/obs1/pose", "/obs1/plan", "/actor/pose"):
            assert name in found, sorted(found)
        for name, entry in found.items():
            assert entry["node"] == "seeingeye_bridge"
            assert entry["hash"] == JAZZY.hash_rihs01(ros_type(entry["type"])), name
        assert found["/map"]["qos"].split(":")[1] == "1"  # transient local
        for name in ("/map", "/tf"):
            entry = found[name]
            reader.follow(name, f"0/{name.strip('/')}/{entry['type']}/{entry['hash']}")
        seen = sdk_view(port)  # an independent implementation's `ros2 topic list`, and info
        listed = dict((t, types) for t, types in seen["topics"])
        assert listed["/map"] == ["nav_msgs/msg/OccupancyGrid"]
        assert listed["/tf"] == ["tf2_msgs/msg/TFMessage"]
        assert seen["map"] and seen["map"][0][:3] == [
            "seeingeye_bridge",
            "/",
            "nav_msgs/msg/OccupancyGrid",
        ]
        assert seen["map"][0][3] == JAZZY.hash_rihs01("nav_msgs/msg/OccupancyGrid")
        for line in proc.stdout:  # the bridge killed mid-mission
            lines.append(line)
            if line.startswith("step 10:") or re.match(r"step 1\d:", line):
                break
        with reader.lock:
            before = len(reader.samples.get("/tf", []))
        os.kill(bridge, signal.SIGKILL)
        rest = proc.communicate(timeout=180)[0]
        text = "".join(lines) + rest
    finally:
        if proc is not None:
            proc.kill()
        if reader is not None:
            reader.close()
        router.send_signal(signal.SIGTERM)
        router.wait(timeout=10)
    assert proc.returncode == 0, text[-3000:]
    assert "mission reached" in text
    assert re.search(r"restart: the bridge exited with status -9; started it again", text)
    assert before > 0
    tf = reader.samples["/tf"]
    assert len(tf) > before, "samples after the bridge came back"
    gids = set()
    for payload, attachment in tf:
        assert payload[:4] == b"\x00\x01\x00\x00"  # CDR, little endian
        # zenoh-ext's serialization: two little-endian int64, the GID's length, its bytes
        seq, stamp, size = struct.unpack("<qqB", attachment[:17])
        gid = attachment[17:]
        assert size == len(gid) == 16
        assert seq >= 1 and abs(stamp / 1e9 - time.time()) < 600 and len(gid) == 16
        gids.add(gid)
        message = JAZZY.deserialize_cdr(payload, "tf2_msgs/msg/TFMessage")
        assert message.transforms[0].header.frame_id == "map"
        assert message.transforms[0].child_frame_id.endswith("/base_link")
    assert len(gids) == 2  # the bridge and the one started again: a publisher each
    maps = [
        JAZZY.deserialize_cdr(p, "nav_msgs/msg/OccupancyGrid") for p, _a in reader.samples["/map"]
    ]
    final = json.loads(out.read_text())["known"]
    rows, cols = len(final), len(final[0])
    chars = {-1: "?", 0: ".", 100: "#"}
    last = maps[-1]
    got = ["".join(chars[int(last.data[r + c * rows])] for c in range(cols)) for r in range(rows)]
    assert got == final


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("[ros2]\nconnect = 'udp/1.2.3.4:7447'\n", "must be like tcp/127.0.0.1:7447"),
        ("[ros2]\ndomain = 300\n", "domain must be a ROS_DOMAIN_ID"),
        ("[ros2]\nzone = 1\n", "[ros2] may hold connect"),
    ],
)
def test_a_bad_ros2_table_is_one_line(table, message, tmp_path):
    from conftest import shipped

    path = tmp_path / "bad.toml"
    path.write_text(shipped("navlab.toml") + "\n" + table)
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "launch", str(path)],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
