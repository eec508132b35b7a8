"""The auction's planning, spread over peers that talk only through their `Exchange`, makes
the coordinator's plan: every robot's next cell as `plan_step` gives it, on random maps."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import coordinator.planning as planning
from base.grid import FREE, OBSTACLE, UNKNOWN, Cell, sense
from base.policy import Policy
from coordinator.cp import Commitment
from coordinator.exploration import squared_distances
from coordinator.incremental import PlanState
from coordinator.peer_step import Claim, Offer, c_targets, frontier_key, peer_plan_step
from coordinator.step import StepPlan, Team, frontier_of, plan_step

WAIT = 30.0  # seconds a peer waits for another: only a deadlock would reach it


class Table:
    """What the peers have said, shared among them: offers, first claims and paths planned
    again, by robot."""

    def __init__(self) -> None:
        self.changed = threading.Condition()
        self.offers: dict[int, Offer] = {}
        self.claims: dict[int, Claim | None] = {}
        self.again: dict[int, list[Cell]] = {}


class Said:
    """One peer's Exchange over the shared table."""

    def __init__(self, table: Table, me: int) -> None:
        self.table, self.me = table, me
        self.conflicts = 0
        self.settles = 0

    def _put(self, where: dict, value: object) -> None:
        with self.table.changed:
            where[self.me] = value
            self.table.changed.notify_all()

    def _get(self, where: dict, robot: int):
        with self.table.changed:
            assert self.table.changed.wait_for(lambda: robot in where, WAIT)
            return where[robot]

    def offer(self, offer: Offer) -> None:
        self._put(self.table.offers, offer)

    def offers(self, others: list[int]) -> dict[int, Offer]:
        return {o: self._get(self.table.offers, o) for o in others}

    def claim(self, claim: Claim) -> None:
        self._put(self.table.claims, claim)

    def claim_of(self, robot: int) -> Claim | None:
        return self._get(self.table.claims, robot)

    def settle(self, path: list[Cell]) -> None:
        self.settles += 1
        self._put(self.table.again, path)

    def settled(self, robot: int) -> list[Cell] | None:
        return self._get(self.table.again, robot)

    def done(self) -> None:
        pass

    def conflict(self, round_: int) -> None:
        self.conflicts += 1


def spread(team: Team, policy: Policy) -> tuple[list[Cell], Cell | None, list[StepPlan]]:
    """Every observer and the actor plan in their own thread; their own next cells."""
    table = Table()
    n = len(team.observers)
    plans: dict[int | None, StepPlan] = {}
    peers: list[int | None] = [*range(n), *([None] if team.actor is not None else [])]

    def one(me: int | None) -> None:
        plans[me] = peer_plan_step(Said(table, -1 if me is None else me), team, policy, me)[0]

    threads = [threading.Thread(target=one, args=(me,), daemon=True) for me in peers]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(2 * WAIT)
    assert len(plans) == len(peers), "a peer never finished its plan"
    moves = [plans[j].observers_next[j] for j in range(n)]
    actor_next = plans[None].actor_next if team.actor is not None else None
    return moves, actor_next, list(plans.values())


@st.composite
def teams(draw):
    rows, cols = draw(st.integers(3, 10)), draw(st.integers(3, 10))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    known = (rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.2, 0.35]))).astype(np.int8)
    known[rng.random((rows, cols)) < draw(st.sampled_from([0.3, 0.6]))] = UNKNOWN
    free = [(int(r), int(c)) for r, c in np.argwhere(known == 0)]
    count = min(draw(st.integers(1, 5)), len(free) - 2)
    if count < 1:
        known[:, :] = 0
        free = [(r, c) for r in range(rows) for c in range(cols)]
        count = 1
    picks = rng.permutation(len(free))
    observers = [free[i] for i in picks[:count]]
    actor, goal = (
        (free[picks[count]], free[picks[count + 1]]) if draw(st.booleans()) else (None, None)
    )
    policy = Policy(
        algorithm=draw(st.sampled_from(["C", "NC", "EB", "CP"])),
        alpha=draw(st.sampled_from([1.0, 30.0])),
        actor=draw(st.sampled_from(["MA", "NMA", "OA"])),
        give_way=draw(st.booleans()),
    )
    team = Team(known, observers, actor, goal)
    if policy.algorithm == "CP" and draw(st.booleans()):  # last step's targets stand
        unknown = int(np.count_nonzero(known == UNKNOWN))
        team = team._replace(commitment=Commitment(tuple(plan_step(team, policy).targets), unknown))
    return team, policy


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(teams())
def test_peers_that_only_talk_make_the_coordinators_plan(case):
    team, policy = case
    whole = plan_step(team, policy)
    moves, actor_next, plans = spread(team, policy)
    assert moves == list(whole.observers_next)
    assert actor_next == whole.actor_next
    assert all(p.observers_next == whole.observers_next for p in plans)  # one view for all
    if policy.algorithm == "CP":  # every peer solves the same assignment from the same rows
        assert all(p.targets == whole.targets for p in plans)
        assert all(p.frontier == whole.frontier for p in plans)


def test_a_peer_missing_an_earlier_claim_stays_and_the_actor_waits():
    known = np.zeros((5, 5), dtype=np.int8)
    known[:, 3:] = UNKNOWN
    team = Team(known, [(0, 0), (4, 0)], (2, 0), (2, 2))
    table = Table()

    class Silent(Said):
        def offers(self, others):
            return {}  # nobody else bids: observer 1 wins the first round alone

        def claim_of(self, robot):
            return None  # observer 0 is silent: no claim comes

    plan, targets = peer_plan_step(Silent(table, 1), team, Policy(algorithm="C"), 1)
    assert plan.observers_next[1] == (4, 0) and targets[1] is None  # stays, and gives up its target
    actor_plan, _ = peer_plan_step(Silent(table, -1), team, Policy(algorithm="C"), None)
    assert actor_plan.actor_next == (2, 0)  # the actor waits


def test_a_claimed_path_that_is_no_path_is_refused_and_its_robot_stays():
    known = np.zeros((5, 5), dtype=np.int8)
    known[:, 3:] = UNKNOWN
    team = Team(known, [(0, 0), (4, 0)])
    for bad in ([(0, 0), (0, 2)], [(1, 0), (1, 1)], [(0, 0), (-1, 0)], [(0, 0), (0, 99)]):
        table = Table()
        table.offers[0] = Offer([], np.zeros(10), 0)  # a row over another frontier: not a bid
        table.claims[0] = Claim((0, 2), 0, bad)

        class Liar(Said):
            def offer(self, offer):  # observer 0 never bids: its claim is all it says
                pass

        plan, _ = peer_plan_step(Liar(table, 1), team, Policy(algorithm="C"), 1)
        assert plan.observers_next[0] == (0, 0), bad  # in our view it stays
        assert plan.paths[0] is None


def test_a_c_row_that_is_no_squared_distances_is_no_bid():
    """C's row is the bidder's squared distance to each frontier cell: a negative, fractional
    or huge value is refused like a row over another frontier, by every peer alike."""
    known = np.zeros((5, 5), dtype=np.int8)
    known[:, 3:] = UNKNOWN
    team, policy = Team(known, [(0, 0), (4, 0)]), Policy(algorithm="C")
    frontier = frontier_of(team, policy)
    honest = squared_distances([(0, 0)], frontier.cells)[0].astype(float)

    def rounds(row: np.ndarray | None) -> tuple[list, list]:
        table = Table()
        if row is not None:
            table.offers[0] = Offer([], row, frontier_key(frontier.cells))

        class Heard(Said):
            def offers(self, others):
                return {o: self.table.offers[o] for o in others if o in self.table.offers}

        return c_targets(Heard(table, 1), team, frontier, policy, 1)

    assert rounds(honest)[0][0] is not None  # a real bid wins observer 0 a round
    alone = rounds(None)
    assert alone[0][0] is None
    for bad in (honest - honest.max() - 1, honest + 0.5, np.full(len(honest), 1e300)):
        assert rounds(bad) == alone


def test_peers_plan_again_only_where_a_first_path_crosses_an_earlier_move():
    """Two observers in a corridor, the second behind the first: the first's move is the
    cell the second's first path enters, so the second plans again; apart, nobody does."""
    known = np.zeros((3, 8), dtype=np.int8)
    known[0, :] = known[2, :] = 1  # walls: a corridor along row 1
    known[1, 6:] = UNKNOWN
    behind = Team(known, [(1, 3), (1, 2)])
    table = Table()
    saids = [Said(table, 0), Said(table, 1)]
    threads = [
        threading.Thread(target=peer_plan_step, args=(saids[i], behind, Policy(algorithm="NC"), i))
        for i in range(2)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(WAIT)
    assert [s.settles for s in saids] == [0, 1]
    assert table.again[1] == []  # the only way is through the first's next cell: no path
    assert plan_step(behind, Policy(algorithm="NC")).observers_next == [(1, 4), (1, 2)]


@pytest.mark.parametrize("algorithm", ["C", "CP"])
def test_with_guides_kept_from_step_to_step_the_peers_still_make_the_coordinators_plan(
    monkeypatch, algorithm
):
    """Guided searches on (a map taken as large): the coordinator keeps one state for the
    team, each peer its own, made only from its own searches and the step's targets. A whole
    mission, moves and sensing included, stays the same plan in both. (With C it is one
    where observers share targets late on: peers that made their fields without the step's
    targets parted from the coordinator at step 53.)"""
    monkeypatch.setattr(planning, "GUIDED_CELLS", 0)
    monkeypatch.setattr(planning, "GUIDE_US", 0.0)  # a guide for every search
    rng = np.random.default_rng(1)
    truth = np.where(rng.random((20, 30)) < 0.1, OBSTACLE, FREE).astype(np.int8)
    observers = [(int(r), 0) for r in np.linspace(0, 19, 6).astype(int)]
    truth[tuple(np.transpose(observers))] = FREE
    known = np.full(truth.shape, UNKNOWN, dtype=np.int8)
    for cell in observers:
        sense(known, truth, cell)
    policy = Policy(algorithm=algorithm, alpha=30.0)
    ours, theirs = PlanState(), [PlanState() for _ in observers]
    for step in range(300):
        whole = plan_step(Team(known, observers, state=ours), policy)
        if whole.frontier == 0:
            break
        table = Table()
        plans: dict[int, StepPlan] = {}

        def one(me: int, team: Team, table: Table, plans: dict[int, StepPlan]) -> None:
            plans[me] = peer_plan_step(Said(table, me), team, policy, me)[0]

        threads = [
            threading.Thread(
                target=one, args=(me, Team(known.copy(), observers, state=theirs[me]), table, plans)
            )
            for me in range(len(observers))
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(2 * WAIT)
        mine = [plans[me].observers_next[me] for me in range(len(observers))]
        assert mine == list(whole.observers_next), step
        observers = list(whole.observers_next)
        for cell in observers:
            sense(known, truth, cell)
    assert step > 40 and whole.frontier == 0  # explored
