"""`seeingeye record plot|video`: the mission drawn from its recording, checked pixel by pixel
against what the recording itself says (read here with the MCAP reader, not the command's)."""

import subprocess
import sys

import cv2
import numpy as np
import pytest
from conftest import ROOT, MapRows, frontier_by_hand, grid
from mcap.reader import make_reader
from mcap.writer import Writer
from test_processes import LAUNCH

from base.floor import cell_at, centre
from base.grid import FREE, OBSTACLE, UNKNOWN
from base.launchfile import load
from base.mapfile import parse_map
from base.messages import KnownMap, Mission, Plan, Pose, Report, decode, encode, kind_of
from seeingeye import picture
from seeingeye.picture import Robot, Scene


def record(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", "record", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


@pytest.fixture
def recording(navlab_recording):
    return navlab_recording


def raw_messages(path) -> list[tuple[int, str, object]]:
    """Every decodable raw message of the recording: (log time, key, message)."""
    found = []
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic.startswith("raw/") and (kind := kind_of(channel.topic[4:])):
                found.append((message.log_time, channel.topic[4:], decode(message.data, kind)))
    return found


def rgb_at(image: np.ndarray, cell: tuple[int, int], where: picture.Layout) -> tuple:
    u, v = where.cell(cell)
    b, g, r = image[int(v), int(u)]
    return int(r), int(g), int(b)


def test_plot_draws_each_robot_in_its_role_colour_at_its_recorded_cell(recording, tmp_path):
    messages = raw_messages(recording)
    hand, maps = MapRows(), {}
    for ns, _, m in messages:  # each step's first map, rebuilt from the stream by hand
        if isinstance(m, KnownMap) and (rows := hand.take(m)) is not None:
            maps.setdefault(m.step, (ns, rows))
    step = sorted(maps)[len(maps) // 2]
    png = tmp_path / "middle.png"
    done = record("plot", str(recording), "--at", str(step), "--out", str(png))
    assert done.returncode == 0, done.stderr
    assert f"step {step} of" in done.stdout
    image = cv2.imread(str(png))
    map_ns, rows = maps[step]
    known = parse_map("\n".join(rows))
    where = picture.layout(known.shape)
    assert image.shape == (where.height, where.width, 3)
    # each robot's newest pose at or before the step's map, as the recording holds it
    poses: dict[str, Pose] = {}
    for ns, key, m in messages:
        if isinstance(m, Pose) and key.endswith("/pose") and ns <= map_ns:
            poses[m.robot] = m
    roles = {r.id: r.role for r in load(LAUNCH / "navlab-paper.toml").robots}
    assert set(poses) == set(roles)
    colours = {"observer": picture.OBSERVER_COLOUR, "actor": picture.ACTOR_COLOUR}
    cells = {}
    for robot, pose in poses.items():
        assert not pose.stale
        cells[robot] = cell_at(pose.x, pose.y)
        assert np.allclose(centre(cells[robot]), (pose.x, pose.y))  # the grid world's hops
        assert rgb_at(image, cells[robot], where) == colours[roles[robot]], robot
    plan = next(m for _, _, m in messages if isinstance(m, Plan) and m.step == step)

    def far(cell: tuple[int, int]) -> bool:  # from robots, their labels and the goal
        spots = [*cells.values(), *([plan.goal] if plan.goal else [])]
        return all(max(abs(cell[0] - r), abs(cell[1] - c)) >= 3 for r, c in spots)

    unknown = [tuple(c) for c in np.argwhere(known == UNKNOWN) if far(tuple(c))]
    obstacles = [tuple(c) for c in np.argwhere(known == OBSTACLE) if far(tuple(c))]
    assert unknown and obstacles
    for cell in unknown[:: max(1, len(unknown) // 20)]:
        assert rgb_at(image, cell, where) == picture.UNKNOWN_COLOUR, cell
    for cell in obstacles[:: max(1, len(obstacles) // 20)]:
        assert rgb_at(image, cell, where) == picture.OBSTACLE_COLOUR, cell
    # frontier cells off every path, target and trail are tinted; other free cells white
    visited = {m.cell for _, _, m in messages if isinstance(m, Report) and m.step <= step}
    visited |= {cell_at(m.x, m.y) for ns, _, m in messages if isinstance(m, Pose) and ns <= map_ns}
    drawn = {c for path in plan.paths for c in path} | set(plan.targets) | visited
    edge = frontier_by_hand(rows)
    frontier = [c for c in edge if c not in drawn and far(c)]
    assert frontier
    for cell in frontier:
        assert rgb_at(image, cell, where) == picture.FRONTIER_COLOUR, cell
    free = [tuple(c) for c in np.argwhere(known == FREE) if far(tuple(c))]
    free = [c for c in free if c not in drawn and c not in edge]
    for cell in free:
        assert rgb_at(image, cell, where) == picture.FREE_COLOUR, cell


def test_plot_by_default_draws_the_end_of_the_mission(recording, tmp_path):
    messages = raw_messages(recording)
    final = next(m for _, _, m in messages if isinstance(m, Mission) and m.status != "running")
    done = record("plot", str(recording), "--out", str(tmp_path / "end.png"))
    assert done.returncode == 0, done.stderr
    assert f"step {final.step} of {final.step}" in done.stdout
    assert cv2.imread(str(tmp_path / "end.png")) is not None


def test_video_has_a_frame_for_every_step_and_reads_back(recording, tmp_path):
    steps = {m.step for _, _, m in raw_messages(recording) if isinstance(m, KnownMap)}
    out = tmp_path / "run.mp4"
    done = record("video", str(recording), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("\n") == 1 and "frames" in done.stdout
    video = cv2.VideoCapture(str(out))
    frames = 0
    shape = None
    while True:
        ok, frame = video.read()
        if not ok:
            break
        frames += 1
        shape = frame.shape
    video.release()
    assert frames >= len(steps) > 10
    assert f"{frames} frames" in done.stdout
    png = tmp_path / "one.png"
    assert record("plot", str(recording), "--out", str(png)).returncode == 0
    assert shape == cv2.imread(str(png)).shape


def no_maps(path) -> None:
    """An MCAP file with a pose on its raw channel, and no map."""
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("raw/robot/obs1/pose", "msgpack", 0)
        writer.add_message(channel, 1, encode(Pose("obs1", 0.15, 0.15, 0.0, 1.0)), 1)
        writer.finish()


@pytest.mark.parametrize(
    ("case", "args", "says"),
    [
        ("missing", ("plot", "{dir}/none.mcap"), "no such file"),
        ("garbage", ("plot", "{dir}/garbage.mcap"), "not a readable MCAP file"),
        ("garbage", ("video", "{dir}/garbage.mcap"), "not a readable MCAP file"),
        ("no maps", ("plot", "{dir}/nomap.mcap"), "no known map"),
        ("no maps", ("video", "{dir}/nomap.mcap"), "no known map"),
        ("beyond", ("plot", "{run}", "--at", "100000"), "beyond the recording's last step"),
        ("half", ("plot", "{run}", "--at", "2.5"), "a whole number"),
    ],
)
def test_bad_input_is_one_line_and_status_2(recording, tmp_path, case, args, says):
    (tmp_path / "garbage.mcap").write_bytes(b"this is not an MCAP file\n" * 10)
    no_maps(tmp_path / "nomap.mcap")
    argv = [a.format(dir=tmp_path, run=recording) for a in args]
    done = record(*argv, "--out", str(tmp_path / "out.png"))
    assert done.returncode == 2, (case, done.stdout, done.stderr)
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert done.stderr.startswith("seeingeye: error: ") and says in done.stderr
    assert not (tmp_path / "out.png").exists()


def test_draw_colours_lost_stuck_and_stale_robots_and_the_heading():
    known = grid(
        """
        ......?
        ..#...?
        ......?
        ......?
        """
    )
    robots = [
        Robot("a", "observer", *centre((0, 0)), 0.0),
        Robot("b", "actor", *centre((0, 4)), np.pi / 2),
        Robot("c", "observer", *centre((3, 0)), 0.0, state="lost"),
        Robot("d", "actor", *centre((3, 4)), 0.0, state="stuck"),
        Robot("e", "observer", *centre((2, 3)), 0.0, stale=True),
    ]
    scene = Scene(known, 3, 9, "running", 50.0, robots, frontier=[(1, 5)], goal=(3, 6))
    image = picture.draw(scene)
    where = picture.layout(known.shape)
    assert rgb_at(image, (0, 0), where) == picture.OBSERVER_COLOUR
    assert rgb_at(image, (0, 4), where) == picture.ACTOR_COLOUR
    assert rgb_at(image, (3, 0), where) == picture.LOST_COLOUR
    assert rgb_at(image, (3, 4), where) == picture.STUCK_COLOUR
    faded = rgb_at(image, (2, 3), where)
    assert faded != picture.OBSERVER_COLOUR and faded[2] > faded[0]  # still bluish, lighter
    assert rgb_at(image, (1, 2), where) == picture.OBSTACLE_COLOUR
    assert rgb_at(image, (0, 6), where) == picture.UNKNOWN_COLOUR
    assert rgb_at(image, (1, 5), where) == picture.FRONTIER_COLOUR
    assert rgb_at(image, (3, 6), where) == picture.GOAL_COLOUR
    # θ = 0 points down the image (x along the rows), θ = π/2 to the right (y along columns)
    u, v = where.cell((0, 0))
    assert max(image[int(v + 0.5 * picture.PX), int(u)]) < 100  # the heading line, in ink
    u, v = where.cell((0, 4))
    assert max(image[int(v), int(u + 0.5 * picture.PX)]) < 100


def test_layout_puts_cells_where_the_floor_points_are():
    where = picture.layout((20, 27))
    for cell in [(0, 0), (5, 7), (19, 26)]:
        assert where.cell(cell) == pytest.approx(where.point(*centre(cell)))
    assert where.width % 2 == 0 and where.height % 2 == 0
