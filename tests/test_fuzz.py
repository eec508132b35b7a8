"""Fuzzing at every edge that reads the outside world (issue 35, item 5), each with a fixed
example budget and a deadline per example: bus messages of every kind (and what the recorder
and the ROS 2 view make of those that decode), serial replies, the firmware's input, launch
files, map files and map_server pairs, camera frames of odd sizes and types, MCAP files given to
`record`. Each gives a clear one-line error or a counted drop — never another exception, never
a hang."""

from __future__ import annotations

import contextlib
import json
import random
from pathlib import Path

import cv2
import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from base.errors import InputError, MapError
from base.messages import MESSAGES, VERSION, MessageError, decode, encode
from base.messages import _fields as fields_of

FAST = settings(
    max_examples=60,
    deadline=2000,
    derandomize=True,  # the same examples every run: a fixed budget, no surprises in CI
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

# --- bus messages -----------------------------------------------------------------------------

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.binary(max_size=8),
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=12,
)


@st.composite
def bodies(draw, kind: type) -> bytes:
    """A msgpack map shaped like `kind`'s: its kind and version (mostly right), each field
    present or not, each value of a random type."""
    body: dict[str, object] = {
        "kind": draw(st.sampled_from([kind.KIND, kind.KIND, "pose", 3])),  # type: ignore[attr-defined]
        "v": draw(st.sampled_from([VERSION, VERSION, VERSION + 1, "2"])),
    }
    for name in fields_of(kind):
        if draw(st.integers(0, 9)):
            body[name] = draw(values)
    if draw(st.integers(0, 9)) == 0:
        body["extra"] = 1
    return msgpack.packb(body, use_bin_type=True)


@pytest.mark.parametrize("kind", list(MESSAGES.values()), ids=list(MESSAGES))
@FAST
@given(data=st.data())
def test_every_kind_decodes_or_says_why(kind, data):
    payload = data.draw(st.one_of(bodies(kind), st.binary(max_size=64)))
    with contextlib.suppress(MessageError):
        message = decode(payload, kind)
        assert isinstance(message, kind)
        assert decode(encode(message), kind) == message  # what decodes, encodes again


def well_typed(kind: type, rnd: random.Random) -> object:
    """A message of `kind` with odd but well-typed values: big and negative numbers, empty
    and long lists, any strings."""

    def value(annotation: object) -> object:
        text = str(annotation)
        if text in ("int", "<class 'int'>"):
            return rnd.choice([0, -1, 1, 7, 2**31, -(2**40), rnd.randint(-99, 99)])
        if text in ("float", "<class 'float'>"):
            return rnd.choice([0.0, -1.5, 1e12, -1e-9, float("inf"), rnd.uniform(-5, 5)])
        if text in ("str", "<class 'str'>"):
            return rnd.choice(["", "obs1", "x" * 40, "#?."])
        if text in ("bool", "<class 'bool'>"):
            return rnd.random() < 0.5
        if text in ("bytes", "<class 'bytes'>"):
            return rnd.choice([b"", b"\xff\xd8junk", bytes(range(40))])
        return None

    import dataclasses
    import typing

    hints = typing.get_type_hints(kind)
    out = {}
    for f in dataclasses.fields(kind):
        hint = hints[f.name]
        origin = typing.get_origin(hint)
        args = typing.get_args(hint)
        if origin in (list,):
            inner = args[0]
            n = rnd.choice([0, 1, 3, 50])
            if typing.get_origin(inner) is tuple:
                out[f.name] = [tuple(value(a) for a in typing.get_args(inner)) for _ in range(n)]
            else:
                out[f.name] = [value(inner) for _ in range(n)]
        elif origin is tuple:
            out[f.name] = tuple(value(a) for a in args)
        elif type(None) in args:  # optional
            inner = next(a for a in args if a is not type(None))
            if rnd.random() < 0.3:
                out[f.name] = None
            elif typing.get_origin(inner) is tuple:
                out[f.name] = tuple(value(a) for a in typing.get_args(inner))
            else:
                out[f.name] = value(inner)
        else:
            out[f.name] = value(hint)
    try:
        message = kind(**out)
        return decode(encode(message), kind)  # only what the wire could carry
    except (MessageError, TypeError, ValueError, OverflowError):
        return None


@FAST
@given(seed=st.integers(0, 2**32))
def test_the_recorder_and_the_ros2_view_take_any_message_that_decodes(seed, tmp_path_factory):
    from seeingeye.recorder import Recorder
    from seeingeye.ros2.topics import Ros2View

    rnd = random.Random(seed)
    path = tmp_path_factory.mktemp("rec") / "f.mcap"
    recorder = Recorder(path, "ns", {"obs1": "observer"})
    view = Ros2View()
    keys = {"pose": "robot/obs1/pose", "drive": "robot/obs1/drive", "report": "robot/obs1/report"}
    for _ in range(8):
        kind = rnd.choice(list(MESSAGES.values()))
        message = well_typed(kind, rnd)
        if message is None:
            continue
        key = keys.get(
            kind.KIND, {"known_map": "map", "frame": "camera/frame"}.get(kind.KIND, kind.KIND)
        )
        recorder.on_sample(f"ns/{key}", encode(message), 1_800_000_000_000_000_000)
        view.take(key, message, 1.8e9)
    recorder.finish()


# --- serial replies and the firmware ---------------------------------------------------------


class Replies:
    """A serial port that answers each command with the next of `replies`."""

    def __init__(self, replies: list[bytes]) -> None:
        self.replies = list(replies)
        self.buffer = b""

    def reset_input_buffer(self) -> None:
        self.buffer = b""

    def write(self, _data: bytes) -> int:
        self.buffer += self.replies.pop(0) if self.replies else b""
        return len(_data)

    def read_until(self, end: bytes) -> bytes:
        line, sep, rest = self.buffer.partition(end)
        self.buffer = rest
        return line + sep

    def close(self) -> None:
        pass


@FAST
@given(st.lists(st.binary(max_size=24), min_size=1, max_size=6))
def test_serial_replies_give_values_or_a_link_error(replies):
    from agents.link import EpuckLink, LinkError

    link = EpuckLink("/dev/null-fuzz", timeout=0.01, retries=2)
    link._serial = Replies(replies)  # type: ignore[assignment]
    for call in (link.speeds, link.counters, link.version, lambda: link.speed(5, 5)):
        with contextlib.suppress(LinkError):
            call()


@FAST
@given(st.binary(max_size=200))
def test_the_firmware_answers_any_bytes(data):
    from sim.firmware import VirtualEpuck

    robot = VirtualEpuck()
    answer = robot.feed(data)
    assert isinstance(answer, bytes)
    assert -1000 <= robot.left <= 1000 and -1000 <= robot.right <= 1000


# --- launch files, maps ---------------------------------------------------------------------

KEYS = ["map", "goal", "algorithm", "alpha", "actor", "speed", "step_time", "world", "camera",
        "history", "cell", "max_steps", "control_period", "coordination", "pose_noise"]  # fmt: skip
TABLES = ["robot", "fault", "host", "link", "ros2", "router", "security", "camera_gps", "agent"]


def toml_value(rnd: random.Random) -> str:
    return rnd.choice([
        str(rnd.randint(-5, 50)), repr(rnd.uniform(-2, 100)), "true", "false", '"x"', '"CP"',
        '"../maps/navlab.txt"', "[9, 15]", "[1, 2, 3]", '["a"]', "inf", "nan", "{ a = 1 }", '""',
    ])  # fmt: skip


def launch_text(rnd: random.Random) -> str:
    lines = [f"{k} = {toml_value(rnd)}" for k in rnd.sample(KEYS, rnd.randint(0, len(KEYS)))]
    for _ in range(rnd.randint(0, 6)):
        table = rnd.choice(TABLES)
        many = table in ("robot", "fault", "host")
        lines.append(f"[[{table}]]" if many else f"[{table}]")
        for key in rnd.sample(["id", "role", "start", "kill", "at_step", "cut", "seconds",
                               "trap", "latency", "domain", "connect", "tls", "restart"],
                              rnd.randint(0, 4)):  # fmt: skip
            lines.append(f"{key} = {toml_value(rnd)}")
    text = "\n".join(lines) + "\n"
    if rnd.random() < 0.1:  # not TOML at all
        cut = rnd.randint(0, len(text))
        text = text[:cut] + rnd.choice(["[[", "= =", "\x00", "é", '"']) + text[cut:]
    return text


@FAST
@given(seed=st.integers(0, 2**32))
def test_a_launch_file_loads_or_says_why(seed, tmp_path_factory):
    from base.launchfile import load

    folder = tmp_path_factory.mktemp("launch")
    (folder / "../maps").mkdir(exist_ok=True)
    path = folder / "f.toml"
    path.write_text(launch_text(random.Random(seed)), encoding="utf-8")
    with contextlib.suppress(InputError):
        load(path)


@FAST
@given(st.text(alphabet=".#?\n\r\t x", max_size=120))
def test_a_map_file_parses_or_says_which_line(text):
    from base.mapfile import parse_map

    with contextlib.suppress(MapError):
        grid = parse_map(text)
        assert grid.dtype == np.int8 and grid.ndim == 2


@FAST
@given(seed=st.integers(0, 2**32))
def test_a_map_server_pair_imports_or_says_why(seed, tmp_path_factory):
    from base.mapserver import import_map_server

    rnd = random.Random(seed)
    folder = tmp_path_factory.mktemp("mapserver")
    dtype = rnd.choice([np.uint8, np.uint16])
    shape = rnd.choice([(rnd.randint(1, 30), rnd.randint(1, 30)), (5, 7, 3), (4, 4, 4), (6, 5, 1)])
    pixels = np.random.default_rng(seed).integers(0, 256 if dtype is np.uint8 else 65536, shape)
    suffix = rnd.choice([".pgm", ".png"])
    with contextlib.suppress(cv2.error):
        cv2.imwrite(str(folder / f"m{suffix}"), pixels.astype(dtype))
    if rnd.random() < 0.2:
        (folder / f"m{suffix}").write_bytes(bytes(rnd.randrange(256) for _ in range(40)))
    meta = {
        "image": rnd.choice([f"m{suffix}", "gone.pgm", 5]),
        "resolution": rnd.choice([0.05, 0.1, -1, 0, "x", 1e9]),
        "origin": rnd.choice([[0, 0, 0], [1.5, -2.0, 0.3], "here", [1]]),
        "negate": rnd.choice([0, 1, "yes"]),
        "occupied_thresh": rnd.choice([0.65, 0.1, 2.0]),
        "free_thresh": rnd.choice([0.196, 0.5, -1]),
        "mode": rnd.choice(["trinary", "scale", "raw", "other"]),
    }
    for key in list(meta):
        if rnd.random() < 0.15:
            del meta[key]
    text = json.dumps(meta) if rnd.random() < 0.9 else "image: [unclosed"
    (folder / "m.yaml").write_text(text, encoding="utf-8")
    with contextlib.suppress(MapError):
        imported = import_map_server(folder / "m.yaml", rnd.choice([0.1, 0.05, 0.3]))
        assert set(np.unique(imported.grid)) <= {0, 1}


# --- camera frames ---------------------------------------------------------------------------

frames = st.builds(
    lambda shape, dtype, seed: np.random.default_rng(seed).integers(0, 255, shape).astype(dtype),
    st.sampled_from(
        [
            (0, 0),
            (1, 1),
            (3, 5),
            (48, 64),
            (48, 64, 1),
            (48, 64, 3),
            (48, 64, 4),
            (2, 2, 2),
            (7,),
            (48, 64, 3, 1),
        ]
    ),
    st.sampled_from([np.uint8, np.uint16, np.int32, np.float32, np.float64, np.bool_]),
    st.integers(0, 2**32),
)


@FAST
@given(frames)
def test_a_camera_frame_of_any_size_and_type_is_taken_or_dropped(frame):
    """A frame source may deliver anything: it is made one 8-bit channel, or refused (None,
    a missing frame); one of another size than the empty floor's is skipped and counted."""
    from base.camera import Camera
    from camera_gps.frames import grayscale
    from camera_gps.process import Seeing

    gray = grayscale(frame)
    assert gray is None or (gray.ndim == 2 and gray.dtype == np.uint8)
    empty = np.zeros((48, 64), np.uint8)
    seeing = Seeing(Camera(floor=(2.0, 2.7), width_px=64, height_px=48), empty)
    checked = seeing.checked(gray)
    assert checked is None or checked.shape == empty.shape
    seeing.poses(checked)


# --- MCAP files given to `record` --------------------------------------------------------------


@pytest.fixture(scope="module")
def a_recording(navlab_recording) -> Path:
    return navlab_recording


@settings(
    max_examples=16, deadline=20_000, derandomize=True, suppress_health_check=list(HealthCheck)
)
@given(seed=st.integers(0, 2**32), data=st.data())
def test_record_reads_any_file_or_says_why(seed, data, a_recording, tmp_path_factory, capsys):
    """Random bytes, a real recording cut anywhere, or with bytes flipped: `record info`,
    `recover`, `plot` and `export --ros2` each end with 0 or a one-line error (status 2)."""
    from seeingeye.cli import main

    rnd = random.Random(seed)
    folder = tmp_path_factory.mktemp("mcap")
    how = data.draw(st.sampled_from(["random", "cut", "flipped", "magic"]))
    blob = bytearray(a_recording.read_bytes())
    if how == "random":
        blob = bytearray(rnd.randbytes(rnd.randint(0, 400)))
    elif how == "cut":
        blob = blob[: rnd.randint(0, len(blob))]
    elif how == "flipped":
        for _ in range(20):
            blob[rnd.randrange(len(blob))] ^= 1 << rnd.randrange(8)
    else:
        blob = bytearray(b"\x89MCAP0\r\n" + rnd.randbytes(100))
    path = folder / "f.mcap"
    path.write_bytes(bytes(blob))
    verb = data.draw(st.sampled_from(["info", "recover", "plot", "export"]))
    extra = {"export": ["--ros2", str(folder / "bag")], "plot": ["--out", str(folder / "p.png")]}
    code = main(["record", verb, str(path), *extra.get(verb, [])])
    err = capsys.readouterr().err
    assert code in (0, 2), (verb, how, err)
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("seeingeye: error:"), err
