"""Unicycle physics and the DFL controller in closed loop, with the firmware's quantisation
between them: the reference reached within 1 cm at T, straight, turning and in reverse."""

import math
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.dfl import Dfl, Gains, Reference, wheel_speeds
from base.epuck import MAX_WHEEL, RADIUS, STEP_LENGTH, footprint
from base.floor import CELL, centre
from sim.firmware import VirtualEpuck
from sim.physics import Body, Floor, arc


def off_segment(x, y, a, b):
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / length2))
    return math.hypot(x - ax - t * dx, y - ay - t * dy)


def drive(start, heading, goal, *, noise=0.0, seed=0, T=6.0, Tc=0.2, truth=None, delay=0):
    """One step in closed loop; (end error, largest distance from the reference segment).
    `delay`: how many fortieths of Tc old each pose is (the camera's and the bus's lag)."""
    rnd = random.Random(seed)
    truth = np.zeros((10, 10), dtype=np.int8) if truth is None else truth
    floor = Floor(truth, {"r": Body(*centre(start), heading)})
    robot, firmware = floor.bodies["r"], VirtualEpuck()

    history = [(robot.x, robot.y, robot.theta)] * (delay + 1)

    def measure():
        x, y, theta = history[-1 - delay]
        jitter = noise / RADIUS  # the heading from LEDs one body radius apart
        return (
            x + rnd.uniform(-noise, noise),
            y + rnd.uniform(-noise, noise),
            theta + rnd.uniform(-jitter, jitter),
        )

    x0, y0, _ = measure()
    reference, control = Reference((x0, y0), centre(goal), T, Tc), Dfl()
    worst = 0.0
    for _ in range(round(T / Tc)):
        v, omega = control.update(measure(), reference.p, reference.v, Tc)
        firmware.feed(b"D,%d,%d\r" % wheel_speeds(v, omega))
        for _ in range(40):
            floor.roll("r", *firmware.advance(Tc / 40))
            history.append((robot.x, robot.y, robot.theta))
            worst = max(worst, off_segment(robot.x, robot.y, (x0, y0), centre(goal)))
        reference.advance()
    g = centre(goal)
    return math.hypot(robot.x - g[0], robot.y - g[1]), worst


MOVES = {
    "straight ahead": ((5, 5), 0.0, (6, 5)),
    "90° left": ((5, 5), 0.0, (5, 6)),
    "90° right": ((5, 5), 0.0, (5, 4)),
    "reverse": ((5, 5), 0.0, (4, 5)),
    "from an odd heading": ((5, 5), 2.3, (6, 5)),
    "stay": ((5, 5), 1.0, (5, 5)),
}


@pytest.mark.parametrize("move", MOVES)
def test_the_next_cells_centre_is_reached_within_1_cm_at_T_with_pose_noise(move):
    start, heading, goal = MOVES[move]
    for seed in range(5):
        end, worst = drive(start, heading, goal, noise=0.002, seed=seed)
        assert end < 0.01, (move, seed, end)
        assert worst < 0.02, (move, seed, worst)  # never near the neighbouring cells


def test_without_noise_the_end_error_is_under_a_millimetre():
    for start, heading, goal in MOVES.values():
        assert drive(start, heading, goal)[0] < 0.001


def test_the_reference_is_straight_and_ends_at_the_goal_at_T():
    ref = Reference((0.0, 0.0), (0.1, 0.0), 6.0, 0.2)
    points = [ref.p]
    for _ in range(30):
        ref.advance()
        points.append(ref.p)
    assert points[-1] == (0.1, 0.0) and ref.v == (0.0, 0.0)
    assert all(y == 0.0 for _, y in points)
    assert points[15][0] == pytest.approx(0.05)


def test_a_step_that_starts_off_its_cells_centre_goes_back_to_it_along_the_axes():
    """Halted 3 cm short of its cell's centre (a camera that died mid-step), a robot's next
    step once ran a diagonal to the next centre and took its body over an obstacle's corner
    (the camera-kill test): through its own cell's centre first, every leg is axis-aligned."""
    start, here, goal = (0.52, 0.451), (0.55, 0.45), (0.55, 0.55)
    ref = Reference(start, goal, 6.0, 0.2, via=here)
    points = [ref.p]
    for _ in range(30):
        ref.advance()
        points.append(ref.p)
    assert points[-1] == goal and ref.v == (0.0, 0.0)
    turn = points.index(here)  # it passes the centre exactly
    first, second = points[: turn + 1], points[turn:]
    assert all(abs(y - 0.45) <= 0.001 + 1e-12 for _, y in first)  # along x (the 1 mm is start's)
    assert all(x == pytest.approx(0.55) for x, _ in second)  # then along y
    assert 1 <= turn < 30


def test_reverse_drives_backwards_not_round():
    control = Dfl()
    v, _ = control.update((0.05, 0.05, 0.0), (0.04, 0.05), (-0.02, 0.0), 0.2)
    assert v < 0  # the goal is behind: ξ goes negative


def test_at_rest_beside_the_goal_the_robot_turns_on_the_spot():
    control = Dfl(Gains())
    v, omega = control.update((0.05, 0.05, 0.0), (0.05, 0.06), (0.0, 0.0166), 0.2)
    assert abs(v) < 1e-9 and omega == Gains().omega_max


def test_from_rest_with_the_goal_square_to_the_axle_noise_does_not_rock_the_robot():
    """ξ near zero flips sign with every noisy pose; the turn must not."""
    control = Dfl()
    turns = []
    for k in range(10):
        wobble = 0.002 * (-1) ** k  # the camera's ±2 mm, alternating
        _, omega = control.update(
            (0.35 + wobble, 0.45, math.pi / 2), (0.35, 0.45), (-0.0167, 0.0), 0.2
        )
        turns.append(omega > 0)
        control.xi = 1e-4 * (-1) ** k  # as if the robot crept one way, then the other
    assert all(turns) or not any(turns)


@given(st.floats(-0.5, 0.5), st.floats(-20, 20))
@settings(max_examples=200, deadline=None)
def test_wheel_speeds_stay_within_the_firmwares_clamp_and_keep_the_turn(v, omega):
    left, right = wheel_speeds(v, omega)
    assert abs(left) <= MAX_WHEEL and abs(right) <= MAX_WHEEL
    wanted = ((v - omega * 0.053 / 2) / STEP_LENGTH, (v + omega * 0.053 / 2) / STEP_LENGTH)
    k = min(1.0, MAX_WHEEL / max(abs(wanted[0]), abs(wanted[1]), 1e-12))
    # scaled together past the clamp: the wheels' ratio, the turn's radius, is kept
    assert abs(left - k * wanted[0]) <= 0.5 + 1e-6 and abs(right - k * wanted[1]) <= 0.5 + 1e-6


def test_an_arc_of_opposite_wheels_turns_in_place():
    x, y, theta = arc(0.5, 0.5, 0.0, -0.01, 0.01)
    assert (x, y) == pytest.approx((0.5, 0.5)) and theta == pytest.approx(0.02 / 0.053)


def test_a_robot_driven_at_a_wall_stops_at_it_and_the_collision_is_counted():
    truth = np.zeros((5, 5), dtype=np.int8)
    truth[3, :] = 1  # a wall along row 3
    floor = Floor(truth, {"r": Body(*centre((1, 2)), 0.0)})
    for _ in range(100):
        floor.roll("r", 100, 100)
    body = floor.bodies["r"]
    assert 3 * CELL - RADIUS - 0.001 < body.x <= 3 * CELL - RADIUS  # touching, not inside
    assert floor.collisions["r"] == 1
    assert floor.roll("r", -100, -100) and body.x < 3 * CELL - RADIUS  # it can back off


def test_a_robot_nosed_against_a_wall_turns_away_and_drives_off():
    """Forward with a hard turn, the DFL's way out: the body pivots as its wheels skid, so it
    can leave (a robot refused every move at contact stayed pinned there for whole steps)."""
    truth = np.zeros((5, 5), dtype=np.int8)
    truth[3, :] = 1
    floor = Floor(truth, {"r": Body(3 * CELL - RADIUS, 0.25, 0.0)})  # touching, facing it
    body = floor.bodies["r"]
    assert not floor.roll("r", 20, 60)  # into the wall: stopped, but turned
    assert body.x == 3 * CELL - RADIUS and body.theta > 0
    for _ in range(40):
        floor.roll("r", 20, 60)
    assert body.y > 0.25 + 0.01 and body.x <= 3 * CELL - RADIUS  # away along it, never inside
    assert floor.collisions["r"] == 1


def test_robots_do_not_drive_through_each_other_or_off_the_floor():
    floor = Floor(
        np.zeros((3, 6), dtype=np.int8),
        {"a": Body(*centre((1, 1)), 0.0), "b": Body(*centre((1, 3)), math.pi)},
    )
    floor.bodies["a"].theta = math.pi / 2  # a faces b along y
    for _ in range(200):
        floor.roll("a", 50, 50)
    a, b = floor.bodies["a"], floor.bodies["b"]
    assert math.hypot(a.x - b.x, a.y - b.y) >= 2 * RADIUS - 1e-9
    for _ in range(400):
        floor.roll("b", -50, -50)  # b backs towards the floor's edge
    assert b.y <= 6 * CELL - RADIUS + 1e-9
    assert floor.collisions == {"a": 1, "b": 1}


def test_a_trapped_robot_turns_its_wheels_and_stays():
    floor = Floor(np.zeros((3, 3), dtype=np.int8), {"r": Body(0.15, 0.15, 0.0, trapped=True)})
    floor.roll("r", 500, 500)
    assert (floor.bodies["r"].x, floor.bodies["r"].y) == (0.15, 0.15)


def test_slip_shortens_the_move():
    free = Floor(np.zeros((3, 9), dtype=np.int8), {"r": Body(0.15, 0.15, math.pi / 2)})
    slippy = Floor(np.zeros((3, 9), dtype=np.int8), {"r": Body(0.15, 0.15, math.pi / 2)}, slip=0.2)
    free.roll("r", 1000, 1000)
    slippy.roll("r", 1000, 1000)
    moved = free.bodies["r"].y - 0.15
    assert moved == pytest.approx(1000 * STEP_LENGTH)
    assert slippy.bodies["r"].y - 0.15 == pytest.approx(0.8 * moved)


def test_the_footprint_is_every_cell_the_body_overlaps():
    assert footprint(*centre((2, 2))) == [(2, 2)]  # 70 mm in a 100 mm cell
    assert sorted(footprint(0.2, 0.25)) == [(1, 2), (2, 2)]  # on the line between two rows
    assert len(footprint(0.2, 0.2)) == 4  # on a corner


def test_full_slip_turns_the_wheels_and_moves_nothing():
    floor = Floor(np.zeros((3, 3), dtype=np.int8), {"r": Body(0.15, 0.15, 0.0)}, slip=1.0)
    assert floor.roll("r", 500, 500)
    assert (floor.bodies["r"].x, floor.bodies["r"].y) == (0.15, 0.15)


def test_a_long_move_cannot_tunnel_through_a_wall_beyond_the_search_radius():
    truth = np.zeros((8, 3), dtype=np.int8)
    truth[5, :] = 1  # an obstacle row 11.5 cm ahead of the body's edge
    floor = Floor(truth, {"r": Body(0.15, 0.15, 0.0)})
    assert floor.clearance("r", 0.15, 0.15) <= CELL
    floor.roll("r", int(0.25 / STEP_LENGTH), int(0.25 / STEP_LENGTH))  # a 25 cm roll
    assert floor.bodies["r"].x <= 0.5 - RADIUS + 1e-9  # stopped at the wall, not inside


def test_a_still_wreck_under_a_noisy_camera_touches_only_its_own_cell():
    import random

    from base.messages import Pose
    from coordinator.referee import Wrecks

    wrecks = Wrecks(None, (10, 10), noise=0.02)  # the launch file's largest pose noise
    rnd = random.Random(1)
    for _ in range(200):
        x, y = 0.45 + rnd.uniform(-0.02, 0.02), 0.45 + rnd.uniform(-0.02, 0.02)
        wrecks.on_pose("k", Pose("obs2", x, y, 0.0, 0.0))
    assert wrecks.take(set()) == [(4, 4)]


def test_a_lost_robot_that_comes_back_frees_the_cells_only_it_touched():
    from base.messages import Pose
    from coordinator.referee import Wrecks

    wrecks = Wrecks(None, (10, 10))
    wrecks.on_pose("k", Pose("obs2", 0.45, 0.45, 0.0, 0.0))  # cell (4, 4)
    wrecks.on_pose("k", Pose("obs3", 0.75, 0.45, 0.0, 0.0))  # cell (7, 4)
    assert wrecks.take(set()) == [(4, 4), (7, 4)]
    assert wrecks.release("obs2") == {(4, 4)}  # obs2 rejoined: a robot, not a wreck
    wrecks.on_pose("k", Pose("obs2", 0.15, 0.15, 0.0, 0.0))  # its poses make no wreck now
    assert wrecks.take(set()) == [] and wrecks.cells == {(7, 4)}


def test_the_grid_worlds_poses_say_when_a_move_is_over_moved_blocked_or_trapped(tmp_path):
    """The agent reports once the poses carry its step (`Pose.moved`), not after a guessed
    wait: a move the world carried out, one it refused (a robot in the way), one trapped."""
    from base.launchfile import load
    from base.messages import Goto
    from sim.world import GridWorld

    (tmp_path / "m.txt").write_text("...\n...\n")
    path = tmp_path / "l.toml"
    path.write_text(
        'map = "m.txt"\nalgorithm = "C"\nworld = "grid"\n'
        '[[robot]]\nid = "a"\nrole = "observer"\nstart = [1, 1]\n'
        '[[robot]]\nid = "b"\nrole = "observer"\nstart = [1, 2]\n'
        '[[robot]]\nid = "c"\nrole = "observer"\nstart = [2, 3]\n'
        '[[fault]]\nat_step = 2\ntrap = "c"\n'
    )
    world = GridWorld(load(path))

    def moved() -> dict:
        return {p.robot: (p.moved, (round(p.x, 3), round(p.y, 3))) for p in world.poses(0.0)}

    start = moved()
    assert {r: m for r, (m, _) in start.items()} == {"a": -1, "b": -1, "c": -1}
    world.goto(Goto("a", 1, (0, 1)), now=0.0)  # onto b: refused
    world.goto(Goto("c", 1, (1, 1)), now=0.0)  # free: carried out
    world.advance(now=0.0)  # not due yet: nothing is over
    assert moved() == start
    world.advance(now=1e3)
    after = moved()
    assert after["a"] == (1, start["a"][1]) and after["b"] == start["b"]
    assert after["c"][0] == 1 and after["c"][1] != start["c"][1]
    world.goto(Goto("c", 2, (1, 0)), now=1e3)  # trapped from step 2: over, and still there
    world.advance(now=2e3)
    assert moved()["c"] == (2, after["c"][1])


def test_the_grid_world_moves_a_steps_robots_together_whatever_order_their_gotos_come_in(
    tmp_path,
):
    """A robot may follow another into the cell it leaves that step: the follower's move,
    in and due first, waits for the leader's (it once was refused, and a restarted
    coordinator's mission ran a step behind the calm one). A swap, and a move onto a robot
    that never moves, are refused."""
    from base.launchfile import load
    from base.messages import Goto
    from sim.world import GridWorld

    (tmp_path / "m.txt").write_text("..\n..\n..\n..\n")
    path = tmp_path / "l.toml"
    path.write_text(
        'map = "m.txt"\nalgorithm = "C"\nworld = "grid"\n'
        + "".join(
            f'[[robot]]\nid = "{r}"\nrole = "observer"\nstart = [{row}, 1]\n'
            for r, row in (("a", 1), ("b", 2), ("c", 3), ("d", 4))
        )
    )
    world = GridWorld(load(path))
    cells = dict(world.cells)

    def moved() -> dict:
        return {p.robot: p.moved for p in world.poses(0.0)}

    b, c, d = (cells[r] for r in "bcd")
    world.goto(Goto("a", 1, b), now=0.0)  # a follows b, b follows c: in first, due first
    world.goto(Goto("b", 1, c), now=0.0)
    world.advance(now=world.travel)
    assert world.cells == cells and moved()["a"] == -1  # waiting on b, b on c
    world.goto(Goto("c", 1, (c[0], c[1] + 1)), now=world.travel)  # c steps aside, later
    world.goto(Goto("d", 1, d), now=world.travel)  # d stays
    world.advance(now=2 * world.travel)
    assert world.cells == {"a": b, "b": c, "c": (c[0], c[1] + 1), "d": d}
    assert set(moved().values()) == {1}
    world.goto(Goto("a", 2, c), now=1.0)  # a and b swap: refused together, at once
    world.goto(Goto("b", 2, b), now=1.0)
    world.advance(now=1.0 + world.travel)
    assert world.cells["a"] == b and world.cells["b"] == c and moved()["a"] == 2
    world.goto(Goto("c", 3, d), now=2.0)  # onto d, which never moves again: refused...
    world.advance(now=2.0 + world.travel)
    assert moved()["c"] == 1  # ...but not before d has had its time
    world.advance(now=2.0 + world.travel + world.hold)
    assert moved()["c"] == 3 and world.cells["c"] == (c[0], c[1] + 1)
    path.write_text("report_timeout = 0.4\n" + path.read_text())  # agents that wait less
    assert GridWorld(load(path)).hold == pytest.approx(0.2 + world.travel)
