"""The known map's stream (keyframes and deltas), checked against maps it never saw made:
a whole navlab exploration's known maps, generated arenas, and random streams with gaps."""

import numpy as np
from conftest import ROOT, MapRows
from hypothesis import given, settings
from hypothesis import strategies as st

from base.grid import UNKNOWN
from base.mapfile import format_map, read_map
from base.mapstream import KEYFRAME_EVERY, MapFollower, MapStream, as_chars, as_states
from base.messages import KnownMap, decode, encode
from base.policy import Policy
from base.scenario import Scenario
from sim.arenas import generate
from sim.stepsim import run


def exploration(truth, observers, steps=400) -> list[np.ndarray]:
    """Each step's known map, as the coordinator announces it (the step simulator's loop)."""
    maps: list[np.ndarray] = []
    run(
        Scenario(truth, observers, None, None),
        Policy(algorithm="C", alpha=30.0),
        max_steps=steps,
        on_step=lambda _s, team, _p: maps.append(team.known.copy()),
    )
    return maps


def on_the_wire(maps: list[np.ndarray], origin: str = "c1") -> list[KnownMap]:
    stream = MapStream(origin)
    return [decode(encode(stream.message(n + 1, m)), KnownMap) for n, m in enumerate(maps)]


def rows_of(messages: list[KnownMap]) -> dict[int, list[str]]:
    """The map at each step, rebuilt by hand (conftest.MapRows, not MapFollower): the check."""
    hand = MapRows()
    return {m.step: rows for m in messages if (rows := hand.take(m)) is not None}


def test_replayed_from_any_keyframe_the_stream_is_the_known_map_at_every_step():
    truth = read_map(ROOT / "maps" / "navlab.txt")
    maps = exploration(truth, ((3, 2), (4, 2), (5, 2)))
    assert len(maps) > 2 * KEYFRAME_EVERY
    wire = on_the_wire(maps)
    keyframes = [n for n, m in enumerate(wire) if m.keyframe]
    assert keyframes == list(range(0, len(wire), KEYFRAME_EVERY))
    for first in keyframes:
        follower = MapFollower()
        for n in range(first, len(wire)):
            known = follower.take(wire[n])
            assert known is not None and np.array_equal(known, maps[n]), n
        expected = {n + 1: format_map(maps[n]) for n in range(first, len(maps))}
        assert rows_of(wire[first:]) == expected
    assert (follower.gaps, follower.refused) == (0, 0)


def test_a_late_subscriber_has_the_whole_map_within_one_keyframe_period():
    truth = generate("rooms", 3, (40, 60))
    free = np.argwhere(truth == 0)
    maps = exploration(truth, tuple(tuple(map(int, c)) for c in free[:4]), steps=120)
    wire = on_the_wire(maps)
    for joined in range(1, len(wire)):
        follower = MapFollower()
        got = [follower.take(m) for m in wire[joined:]]
        waited = next(n for n, known in enumerate(got) if known is not None)
        assert waited < KEYFRAME_EVERY, joined
        assert all(np.array_equal(k, maps[joined + n]) for n, k in enumerate(got) if n >= waited)


def test_a_deltas_bytes_grow_with_what_was_seen_not_with_the_map():
    truth = generate("scatter", 5, (300, 300))
    free = np.argwhere(truth == 0)
    maps = exploration(truth, tuple(tuple(map(int, c)) for c in free[:: len(free) // 6][:6]), 40)
    wire = on_the_wire(maps)
    whole = len(encode(wire[0]))
    assert whole > truth.size
    for previous, known, message in zip(maps, maps[1:], wire[1:], strict=False):
        if message.keyframe:
            continue
        changed = int(np.count_nonzero(previous != known))
        assert len(message.cells) == changed
        assert len(encode(message)) < 200 + 6 * changed < whole / 20


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 8),
    st.integers(1, 8),
    st.lists(st.lists(st.tuples(st.integers(0, 63), st.integers(-1, 1)), max_size=6), max_size=45),
    st.sets(st.integers(0, 44), max_size=5),
)
def test_after_a_lost_message_the_follower_waits_for_a_keyframe_and_is_never_wrong(
    rows, cols, changes, lost
):
    known = np.full((rows, cols), UNKNOWN, np.int8)
    stream = MapStream("c1", every=7)
    follower = MapFollower()
    waiting = False
    for step, change in enumerate(changes, start=1):
        for index, state in change:
            known.ravel()[index % known.size] = state
        message = stream.message(step, known)
        if step - 1 in lost:
            waiting = True
            continue
        got = follower.take(message)
        waiting = waiting and not message.keyframe
        if waiting:
            assert got is None
        else:
            assert got is not None and np.array_equal(got, known)


def test_another_stream_a_repeat_and_malformed_messages():
    first = np.full((2, 3), UNKNOWN, np.int8)
    ours, theirs = MapStream("c1"), MapStream("c2")
    follower = MapFollower()
    assert follower.take(ours.message(1, first)) is not None
    second = first.copy()
    second[0, 0] = 1
    delta = ours.message(2, second)
    assert np.array_equal(follower.take(delta), second)
    assert np.array_equal(follower.take(delta), second)  # a repeat: nothing changes
    # a restarted coordinator's stream: its deltas wait for its keyframe, which is taken
    theirs.message(1, first)
    assert follower.take(theirs.message(3, second)).tolist() == second.tolist()  # keyframe: 3 ≠ 2
    assert follower.origin == "c2"
    # malformed: refused and counted, never applied
    bad = [
        KnownMap(4, "c2", 2, 2, 3, False, [6], "."),  # off the map
        KnownMap(4, "c2", 2, 2, 3, False, [1, 2], "."),  # lengths differ
        KnownMap(4, "c2", 2, 2, 3, False, [1], "x"),  # not a map character
        KnownMap(4, "c2", 2, 2, 3, True, [], "....."),  # a keyframe one cell short
        KnownMap(4, "c2", 2, 0, 3, True, [], ""),
    ]
    for message in bad:
        assert follower.take(message) is None
    assert follower.refused == len(bad)
    assert np.array_equal(follower.known, second)


def test_the_states_read_as_the_map_files_characters():
    states = np.array([[-1, 0, 1], [1, 0, -1]], np.int8)
    assert as_chars(states) == "?.##.?" == "".join(format_map(states))
    assert np.array_equal(as_states("?.##.?"), states.ravel())
    for bad in ("a", "?é", " "):
        try:
            as_states(bad)
        except ValueError:
            continue
        raise AssertionError(bad)
