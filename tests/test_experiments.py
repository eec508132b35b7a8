import pytest

from sim.experiments import (
    PAPER_ACTOR,
    PAPER_EXPLORATION,
    Row,
    Trial,
    actor_rows,
    actor_starts,
    exploration_rows,
    exploration_starts,
    summarise_actor,
    summarise_exploration,
)


def test_exploration_starts_follow_the_papers_formula():
    trials = exploration_starts(4)
    assert len(trials) == 20 == len(set(trials))
    # observer i at ⟨1 + 2i + j1, j2⟩: j1 = 1, j2 = 2 puts observer 1 on ⟨4, 2⟩
    assert trials[0] == ((3, 1), (5, 1), (7, 1), (9, 1))
    assert trials[1] == ((3, 25), (5, 25), (7, 25), (9, 25))
    assert trials[-1] == ((12, 25), (14, 25), (16, 25), (18, 25))


def test_actor_starts_put_the_actor_beside_the_observers_column():
    trials = actor_starts(2)
    assert len(trials) == 20
    assert trials[0] == (((3, 2), (5, 2)), (1, 1))  # j2 = 3: actor on ⟨2, 2⟩
    assert trials[1] == (((3, 24), (5, 24)), (1, 25))  # j2 = 25: actor on ⟨2, 26⟩


def test_the_papers_tables_are_all_there():
    assert len(PAPER_EXPLORATION) == 32 and len(PAPER_ACTOR) == 8
    assert PAPER_EXPLORATION[(3, "C", 30.0)] == (110, 11, 73)
    assert PAPER_EXPLORATION[(2, "EB", None)] == (349, 85, 39)
    ours = [r for r in exploration_rows() + actor_rows() if r.algorithm == "CP"]
    assert all(
        row.paper() is not None for row in exploration_rows() + actor_rows() if row not in ours
    )
    assert ours and all(row.paper() is None for row in ours)  # beyond the paper


def trial(status, steps, eta50=50.0, moves=0):
    return Trial(status, steps, eta50, moves, (0.0,), (0.0,))


def test_unfinished_trials_are_counted_not_averaged():
    row = Row(1, "C", 30.0)
    s = summarise_exploration(
        row, [trial("explored", 100), trial("explored", 120), trial("stalled", 999, eta50=10.0)]
    )
    assert s["mean_N"] == 110 and s["std_N"] == pytest.approx(14.142, abs=1e-3)
    assert s["unfinished"] == 1 and s["mean_eta50"] == pytest.approx(110 / 3)
    a = summarise_actor(
        Row(1, "C", actor="MA"),
        [trial("reached", 80, moves=40), trial("goal-unreachable", 200, moves=3)],
    )
    assert (a["mean_NA"], a["mean_PA"], a["unfinished"]) == (80, 40, 1)
    none = summarise_exploration(row, [trial("stalled", 9)])
    assert none["mean_N"] is None and none["std_N"] is None  # JSON null, never NaN
