"""Auction mode (`coordination = "auction"`): no coordinator; every robot's agent runs the loop.

Each agent runs `coordinator.mission.run_mission`, the coordinator's own loop, on its own fused
known map, built from every robot's reports (repeated until the next step, so a lost one is a
delay). The rules that turn reports into a step's outcome are the coordinator's
(`coordinator.referee`); only the planning is spread over the robots, each deciding for itself
in `coordinator.peer_step` (sealed bids, first claims settled by one rule, the actor last).
This module is the talk: each robot's `Bids` state on `robot/<id>/bids`.

A report that has not come a little after its step is asked for from its robot's agent
(`robot/<id>/history/<step>`), so a peer that subscribed after a robot's last repeat of it,
or lost it, still gets it. Every auction message of a step is one cumulative `Bids` state per
robot, re-sent every `RESEND` until each live peer has acknowledged it (`heard`), so a lost
copy costs a repeat and a duplicate changes nothing. Waits end when the awaited robot is gone
(liveliness) or after a bound.
The first live robot in the launch file's order speaks for the team: it publishes the map, the
plan and the mission state the coordinator would (the launcher, the recorder and the views read
them), and the final state.

A peer restarted mid-mission (its process died; the launcher started it again with `--rejoin`)
asks a live peer for its state (`robot/<id>/checkpoint`, the state before that peer's current
step), names a return step s at least `REJOIN_LEAD` ahead, and makes its first report one of
step s − 1. Every live peer takes a lost robot's report of the very step it judges as its cue
(`Referee.on_cue`): they all count it in again from step s, at that report's cell. The returning
peer then takes a live peer's state before step s — which counts it in — and carries on from it
as a restarted coordinator carries on from its checkpoint.
"""

from __future__ import annotations

import json
import math
import queue
import random
import threading
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import zenoh

from base.bus import Bus
from base.grid import Cell, cells_of, moves_of
from base.launchfile import LaunchConfig
from base.logs import logger
from base.messages import Bids, Checkpoint, Command, Mission, Report, encode
from base.policy import Policy
from coordinator.mission import Outcome, Progress, Run, run_mission
from coordinator.peer_step import Claim, Offer, peer_plan_step
from coordinator.referee import Referee, Reports, first_reports
from coordinator.step import StepPlan, Team

START_TIMEOUT = 30.0
RESEND = 0.05  # wall seconds between repeats of a state some live peer has not acknowledged
RESEND_MOST = 0.4  # ... at first: the gap doubles with each repeat of one state, up to this
ASK_AFTER = 0.1  # wall seconds a report may be late, past its step, before it is asked for
ASK_FOR = 0.2  # wall seconds an answer to that is waited for, at most
REJOIN_LEAD = 0.2  # wall seconds (3 steps at least) ahead a restarted peer names its return step

log = logger("peer")


class CannotRejoin(RuntimeError):
    """A restarted peer found no live peer's state to come back into the mission with."""


class CutOff(RuntimeError):
    """The peer was out of sight of the team while the rest carried the mission on: it
    leaves, and its agent's exit status (`CUT_OFF`) has the launcher start it again to rejoin."""


CUT_OFF = 4  # the agent's exit status when its peer left the mission, cut off
CUT_WAIT = 30.0  # wall seconds a peer out of sight of the team holds before judging anyway


#: A live peer is at most a step ahead of us (each step waits for every live peer's bid): a
#: state further ahead than this is refused, once we have a step of our own.
AHEAD = 2


class Ledger:
    """Every peer's latest `Bids` state for each step, and waits on them."""

    def __init__(self, me: str, faults: float = 0.0, seed: int = 0) -> None:
        self.me = me
        self.step = -1  # ours (`at`); −1 before our first step, as while we rejoin
        self.states: dict[tuple[str, int], Bids] = {}
        self.newest: dict[str, int] = {}  # each peer's latest step heard of
        self.refused = 0  # states of a step too far ahead of ours
        self.changed = threading.Condition()
        # a fault for tests: this share of arriving states is thrown away, and as many are
        # delivered again 20–80 ms later, out of order with what came since
        self.faults = faults
        self.random = random.Random(seed)
        self.dropped = self.repeated = 0

    def on_bids(self, key: str, bids: Bids, *, late: bool = False) -> bool:
        """Keep a peer's state; False when it was ours or dropped."""
        if bids.robot == self.me:
            return False
        if self.faults and not late:
            if self.random.random() < self.faults:
                self.dropped += 1
                return False
            if self.random.random() < self.faults:
                self.repeated += 1
                again = threading.Timer(
                    self.random.uniform(0.02, 0.08), self.on_bids, (key, bids), {"late": True}
                )
                again.daemon = True
                again.start()
        return self._keep(bids)

    def _keep(self, bids: Bids) -> bool:
        key = (bids.robot, bids.step)
        with self.changed:
            if self.step >= 0 and bids.step > self.step + AHEAD:
                self.refused += 1  # no live peer's: it would have us forget this step's
                if self.refused == 1:
                    log.warning(
                        "refused %s's state of step %d at ours, %d (counting further ones)",
                        bids.robot,
                        bids.step,
                        self.step,
                    )
                return False
            old = self.states.get(key)
            if old is None or _progress(bids) >= _progress(old):
                self.states[key] = bids
            self.newest[bids.robot] = max(self.newest.get(bids.robot, -1), bids.step)
            self._prune((self.step if self.step >= 0 else bids.step) - 2)
            self.changed.notify_all()
        return True

    def at(self, step: int) -> None:
        """We are at `step`: what was heard of steps too far ahead of it (before we had a
        step: rejoining) is forgotten, and states of steps long past."""
        with self.changed:
            self.step = step
            for robot, newest in list(self.newest.items()):
                if newest > step + AHEAD:
                    self.newest[robot] = max(
                        (s for r, s in self.states if r == robot and s <= step + AHEAD),
                        default=-1,
                    )
            for robot, held in list(self.states):
                if held > step + AHEAD:
                    del self.states[(robot, held)]
            self._prune(step - 2)

    def _prune(self, before: int) -> None:
        for robot, step in list(self.states):
            if step < before:
                del self.states[(robot, step)]

    def state(self, robot: str, step: int) -> Bids | None:
        with self.changed:
            return self.states.get((robot, step))

    def wait(self, ready: Callable[[], bool], timeout: float) -> bool:
        with self.changed:
            return self.changed.wait_for(ready, timeout)

    def poke(self) -> None:
        with self.changed:
            self.changed.notify_all()


def owing(me: str, state: Bids, sent: Bids | None, peers: list[str], ledger: Ledger) -> str | None:
    """What our state still owes the live `peers` still at its step (one at a later step needs
    nothing more of it): "repeat" while one of them has not acknowledged it or it is not done,
    "ack" once it is done and acknowledged but our own acknowledgement (in `heard`, sent with
    it) has not gone out yet, None when nothing is owed."""
    waiting = [r for r in peers if ledger.newest.get(r, -1) <= state.step]
    if not waiting:
        return None
    acked = all((s := ledger.state(r, state.step)) is not None and me in s.heard for r in waiting)
    if not (state.done and acked):
        return "repeat"
    return "ack" if sent is not state else None


def _progress(bids: Bids) -> tuple[bool, bool, bool, bool, int]:
    """States of one step only grow: the bid, the first claim, the path planned again, done,
    then more heard."""
    return bids.offered, bids.claimed, bids.settled, bids.done, len(bids.heard)


class Peer:
    """One robot's share of the mission in auction mode, run beside its agent."""

    def __init__(
        self,
        bus: Bus,
        config: LaunchConfig,
        me: str,
        commands: queue.Queue[Command],
        *,
        json_out: str | None = None,
        rejoin: bool = False,
    ) -> None:
        self.bus = bus
        self.config = config
        self.me = me
        self.commands = commands
        self.json_out = json_out
        self.order = [r.id for r in config.robots]
        self.reports = Reports(config.truth().shape)
        self.reports.on_gone = lambda _robot: self.ledger.poke()  # a wait on it ends now
        self.ledger = Ledger(me, config.auction_faults, seed=sum(map(ord, me)))
        self.mine = Bids(me, -1)
        self.sent: Bids | None = None  # the state we last published
        self.lock = threading.Lock()
        self.wait_bound = config.report_timeout
        self.referee: Referee | None = None
        self.over = threading.Event()  # our loop is done (and the team's end announced)
        self.final = threading.Event()  # the speaker announced the end
        self.stopping = threading.Event()  # the agent is leaving: the bus is about to close
        self.conflicts = 0
        self.targets: dict[str, Cell | None] = {}  # this step's, by observer
        self.rejoin = rejoin  # restarted mid-mission: we come back into a running auction
        self.cue = 0  # then, the step we come back at (our first report is of the one before)
        self.cued = threading.Event()
        self.saved: tuple[int, dict] | None = None  # our state before our current step
        self.cut_off = False  # we left the mission, out of sight while the others went on

    # -- the bus ---------------------------------------------------------------------------

    def start(self) -> threading.Thread:
        self.bus.subscribe("robot/*/report", Report, self.reports.on_report)
        self.bus.subscribe("robot/*/bids", Bids, self._heard)
        self.bus.watch_alive(self._alive)
        self.bus.subscribe("mission", Mission, self._mission)
        self.bus.serve(f"robot/{self.me}/checkpoint", self._answer)
        threading.Thread(target=self._resend, name="resend", daemon=True).start()
        thread = threading.Thread(target=self._run, name="peer", daemon=True)
        thread.start()
        return thread

    def _mission(self, _key: str, mission: Mission) -> None:
        if mission.status != "running":
            self.final.set()

    def _answer(self, query: zenoh.Query) -> None:
        if (saved := self.saved) is not None:
            state = Checkpoint(self.me, saved[0], json.dumps(saved[1]))
            query.reply(query.key_expr, encode(state))

    def _alive(self, name: str, alive: bool) -> None:
        self.reports.on_alive(name, alive)
        self.ledger.poke()

    def _heard(self, key: str, bids: Bids) -> None:
        self.ledger.on_bids(key, bids)  # dropped (the fault): not heard, so not acknowledged

    def _publish(self) -> None:
        self.sent = state = self.mine
        self.bus.publish(f"robot/{self.me}/bids", state)

    def _resend(self) -> None:
        """Repeat our state while a live peer of the step has not acknowledged it: RESEND
        after it changed, then twice as long each time up to RESEND_MOST, so a slow step
        (a busy machine) is not slowed further by repeats nobody needed."""
        seen, gap, due = None, RESEND, 0.0
        while not self.over.wait(RESEND) and not self.stopping.is_set():
            state = self.mine
            if state.step < 0:
                continue
            now = time.monotonic()
            if state is not seen:  # published as it changed: the first repeat after RESEND
                seen, gap, due = state, RESEND, now + RESEND
            if now < due:
                continue
            peers = [r for r in self.members() if r != self.me]
            owed = owing(self.me, state, self.sent, peers, self.ledger)
            if owed is not None:
                self._publish()
            if owed == "repeat":
                gap = min(2 * gap, RESEND_MOST)
            due = now + gap

    def members(self) -> list[str]:
        """The live robots the mission still counts on, in the launch file's order."""
        lost = self.referee.lost if self.referee is not None else set()
        return [r for r in self.order if r in self.reports.alive and r not in lost]

    def in_sight(self) -> bool:
        """Whether we see enough of the team to judge a step for it: more than half of the
        robots the mission still counts on (us too), or half with the actor in it (the first
        of them without an actor). Of the two sides of a cut link at most one does, so only
        one side ever takes the other's robots for lost; out of sight, a peer holds (`hold`)."""
        lost = self.referee.lost if self.referee is not None else set()
        counted = [r for r in self.order if r not in lost]
        if not counted:
            return True
        seen = [r for r in counted if r == self.me or r not in self.reports.gone]
        actor = self.config.actor_robot
        key = actor.id if actor is not None else counted[0]
        return 2 * len(seen) > len(counted) or (2 * len(seen) == len(counted) and key in seen)

    def hold(
        self, step: int, robots: list[str], bound: float, got: dict[str, Report]
    ) -> dict[str, Report]:
        """Out of sight of the team at step `step` (a cut link, mostly): judge nothing, wait
        for the others. Back in sight, the step's reports are gathered again — unless a live
        peer counts us lost: it carried the mission on without us, and we leave (`CutOff`)
        to come back in as a restarted peer does. Past `CUT_WAIT`, the step is judged as it
        stands."""
        gone = sorted(r for r in self.order if r in self.reports.gone)
        log.warning("step %d: %s out of sight: holding until they are back", step, ", ".join(gone))
        started = time.monotonic()
        with self.reports.changed:
            back = self.reports.changed.wait_for(self.in_sight, CUT_WAIT)
        if not back:
            log.error(
                "step %d: still out of sight after %.0f s: judging without them", step, CUT_WAIT
            )
            return got
        for robot in self.order:
            if robot == self.me or robot not in self.reports.alive:
                continue
            state = self.bus.fetch(f"robot/{robot}/checkpoint", Checkpoint, timeout=0.5)
            try:
                counted_out = (
                    state is not None and self.me in json.loads(state.state)["referee"]["lost"]
                )
            except (ValueError, KeyError, TypeError):
                continue
            if counted_out:
                raise CutOff(f"step {step}: {robot} went on without us")
        log.warning(
            "step %d: back in sight after %.1f s: the step goes on",
            step,
            time.monotonic() - started,
        )
        return self.gather(step, robots, bound)

    def gone(self, robot: str) -> bool:
        return robot in self.reports.gone or (
            self.referee is not None and robot in self.referee.lost
        )

    def _set(self, **changes: object) -> None:
        with self.lock:
            self.mine = replace(self.mine, **changes)
        self._publish()

    # -- the loop ----------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            run = self.run()
            log.info(
                "%s after %d steps (auction), lost: %s; %d auction states dropped and %d "
                "repeated late (faults), %d conflicting claims",
                run.status,
                run.steps,
                ", ".join(run.lost) or "none",
                self.ledger.dropped,
                self.ledger.repeated,
                self.conflicts,
            )
            members = self.members()
            if members and members[0] == self.me:
                assert self.referee is not None
                if self.json_out:
                    from base.files import write_json
                    from coordinator.mission import run_json

                    write_json(self.json_out, run_json(run, self.config.actor_robot is not None))
                self.referee.final(run)
        except CannotRejoin as err:
            log.error("%s", err)
        except CutOff as err:
            self.cut_off = True
            log.warning("%s: leaving, to come back in", err)
        except Exception as err:  # the agent must go on stopping its robot: log, never crash
            if self.stopping.is_set():  # the agent is leaving and its bus closing under us
                log.info("the auction peer stopped with its agent (%s)", err)
            else:
                log.exception("the auction peer failed")
        else:
            # stay until the team's speaker has said the mission is over: leaving at once
            # would look, to a peer still judging the last step, like a robot lost
            self.final.wait(3 * self.config.wall_step + 2 * self.config.report_timeout)
        finally:
            self.over.set()

    def gather(self, step: int, robots: list[str], timeout: float) -> dict[str, Report]:
        """Reports of `step` from `robots`, once all are in or gone, or at the deadline. A
        report late by more than a step is asked for (`robot/<id>/history/<step>`): a peer
        that subscribed after a robot's last repeat still gets it."""
        deadline = time.monotonic() + timeout
        patience = self.config.wall_step + ASK_AFTER
        while True:
            left = deadline - time.monotonic()
            got = self.reports.wait(step, robots, max(0.0, min(patience, left)))
            missing = [r for r in robots if r not in got and r not in self.reports.gone]
            if not missing or left <= 0:
                return got
            patience = ASK_AFTER
            for robot in missing:
                ask = min(ASK_FOR, deadline - time.monotonic())  # never past the deadline
                if ask <= 0:
                    break
                report = self.bus.fetch(f"robot/{robot}/history/{step}", Report, timeout=ask)
                if report is not None and report.robot == robot and report.step == step:
                    self.reports.on_report("", report)

    def run(self) -> Run:
        resume: Progress | None = None
        if self.rejoin:
            resume, judged = self._return()
            cells, start = dict(resume.cells), Outcome({}, [])
        else:
            cells, start = first_reports(self.reports, self.config, START_TIMEOUT, self.gather)
        referee = self.referee = Referee(
            self.bus, self.config, self.reports, cells, rejoin=True, on_cue=True
        )
        if resume is not None:
            referee.restore(judged)

        def save(progress: Progress) -> None:
            judged = referee.to_json()
            self.saved = progress.step, {"progress": progress.to_json(), "referee": judged}

        bound = 3 * self.config.wall_step + self.config.report_timeout
        pending: list[tuple[int, Team, StepPlan]] = []
        actor = self.config.actor_robot

        def hold(step: int, team: Team, plan: StepPlan) -> None:
            pending[:] = [(step, team, plan)]

        def execute(step: int, commands: dict[str, Cell], plan: StepPlan) -> Outcome:
            referee.await_camera(step)
            cell = commands.get(self.me)
            if cell is not None:
                target = self.targets.get(self.me)
                command = Command(self.me, step, cell, target)
                self.commands.put(command)  # our own agent, at once
                self.bus.publish(f"robot/{self.me}/cmd", command)  # the record, the world
            members = self.members()
            if members and members[0] == self.me:  # we speak for the team
                for held in pending:
                    referee.announce(*held)
            pending.clear()
            got = self.gather(step, list(commands), bound)
            if not self.in_sight():
                got = self.hold(step, list(commands), bound, got)
            return referee.judge(step, commands, got)

        run = run_mission(
            self.reports.shape,
            start,
            [o.id for o in self.config.observers],
            self.config.policy,
            execute,
            actor=actor.id if actor else None,
            goal=self.config.goal,
            max_steps=self.config.max_steps,
            on_step=hold,
            planner=self.plan,
            resume=resume,
            checkpoint=save,
        )
        members = self.members()
        if members and members[0] == self.me:
            for held in pending:
                referee.announce(*held)
        return run

    def _return(self) -> tuple[Progress, dict]:
        """Restarted mid-mission: our cue (see the module's note), then the state to carry on
        from — a live peer's before our return step, the loop's and its referee's."""
        deadline = time.monotonic() + START_TIMEOUT
        # one that counts us lost: taken back before that, we would be a member that never
        # reported, not a lost robot's cue. So our token waits until then: a restart quicker
        # than GONE_AFTER would otherwise look to the others as if we had never left
        now = self._state(0, deadline, lambda judged: self.me in judged["lost"])
        self.bus.token(self.me)
        lead = max(3, math.ceil(REJOIN_LEAD / max(self.config.wall_step, 1e-3)))
        self.cue = now.step + lead
        self.cued.set()
        log.warning("restarted after step %d: back in the auction at step %d", now.step, self.cue)
        later = deadline + lead * (4 * self.config.wall_step + 1)
        state = self._state(self.cue - 1, later, lambda judged: self.me not in judged["lost"])
        if state.step > self.cue - 1:
            log.warning("no state before step %d: carrying on from step %d", self.cue, state.step)
        data = json.loads(state.state)
        return Progress.from_json(data["progress"]), data["referee"]

    def _state(
        self, done: int, deadline: float, fits: Callable[[dict], bool] = lambda _: True
    ) -> Checkpoint:
        """A live peer's state after step `done` at least, whose referee's state `fits`,
        asked for until the deadline."""
        while time.monotonic() < deadline and not self.final.is_set():
            for robot in self.order:
                if robot == self.me or robot not in self.reports.alive:
                    continue
                got = self.bus.fetch(f"robot/{robot}/checkpoint", Checkpoint, timeout=0.2)
                if got is None or got.robot != robot or got.step < done:
                    continue
                try:
                    if fits(json.loads(got.state)["referee"]):
                        return got
                except (ValueError, KeyError, TypeError):
                    log.warning("%s sent a state we cannot read", robot)
            time.sleep(RESEND)
        if self.final.is_set():
            raise CannotRejoin("the mission ended before we could rejoin it")
        raise CannotRejoin(f"no live peer's state after step {done}: cannot rejoin the auction")

    # -- one step's planning -------------------------------------------------------------

    def plan(self, step: int, team: Team, ids: list[str], policy: Policy) -> StepPlan:
        """Step `step`'s plan as this robot learns and makes its part of it."""
        with self.lock:
            self.mine = Bids(self.me, step)  # sent with our bid, claim or end
        self.ledger.at(step)
        me = ids.index(self.me) if self.me in ids else None
        plan, targets = peer_plan_step(Talk(self, step, ids, team), team, policy, me)
        self.targets = dict(zip(ids, targets, strict=True))
        return plan


class Talk:
    """A peer's `Exchange` of one step, over the bus: our `Bids` state grows with the bid, the
    claim, the path planned again and the end; the others' are read from the ledger, waiting
    at most the peer's bound."""

    def __init__(self, peer: Peer, step: int, ids: list[str], team: Team) -> None:
        self.peer = peer
        self.step = step
        self.ids = ids
        self.team = team

    def _wait(self, robots: list[str], has: Callable[[Bids], bool], what: str) -> dict[str, Bids]:
        """The robots' states once each `has` what we wait for, or is gone, or the peer's bound
        has passed (one bound for all: they say it at once); a robot missing is gone or silent."""
        peer = self.peer

        def got(robot: str) -> Bids | None:
            state = peer.ledger.state(robot, self.step)
            return state if state is not None and has(state) else None

        peer.ledger.wait(
            lambda: all(got(r) is not None or peer.gone(r) for r in robots), peer.wait_bound
        )
        states = {}
        for robot in robots:
            if (state := got(robot)) is not None:
                states[robot] = state
            elif not peer.gone(robot):
                log.warning("step %d: no %s from %s", self.step, what, robot)
        return states

    def offer(self, offer: Offer) -> None:
        row = np.asarray(offer.values, dtype="<f8").tobytes()
        self.peer._set(offered=True, row=row, cells=offer.cells, key=offer.key)

    def offers(self, others: list[int]) -> dict[int, Offer]:
        states = self._wait([self.ids[o] for o in others], lambda s: s.offered, "bid")
        heard = {}
        for o in others:
            state = states.get(self.ids[o])
            if state is None:
                continue
            values = np.frombuffer(state.row, dtype="<f8") if len(state.row) % 8 == 0 else None
            if values is None or not np.isfinite(values).all():
                log.warning(
                    "step %d: %s bid a row that is no row of numbers", self.step, state.robot
                )
                continue
            heard[o] = Offer(list(state.cells), values, state.key)
        return heard

    def claim(self, claim: Claim) -> None:
        path = moves_of(claim.path) if claim.path else None
        self.peer._set(claimed=True, target=claim.target, won=claim.won, path=path)

    def claim_of(self, robot: int) -> Claim | None:
        name = self.ids[robot]
        state = self._wait([name], lambda s: s.claimed, "claim").get(name)
        if state is None:
            return None
        return Claim(state.target, state.won, self._cells(robot, state.path))

    def settle(self, path: list[Cell]) -> None:
        self.peer._set(settled=True, again=moves_of(path) if path else None)

    def settled(self, robot: int) -> list[Cell] | None:
        name = self.ids[robot]
        state = self._wait([name], lambda s: s.settled, "path planned again").get(name)
        return None if state is None else self._cells(robot, state.again)

    def _cells(self, robot: int, moves: str | None) -> list[Cell]:
        """A path told as moves from the robot's cell; [] for none, or for moves off the map."""
        if moves is None:
            return []
        cells = cells_of(self.team.observers[robot], moves, self.team.known.shape)
        if cells is None:
            log.warning("step %d: %s claimed a path off the map", self.step, self.ids[robot])
        return cells or []

    def done(self) -> None:
        """Every live peer's state we needed is in: our acknowledgement of them all, sent
        with our next repeat (`Peer._resend`) if a peer still waits for it then."""
        peer = self.peer
        heard = sorted(set(peer.members()) - {peer.me})
        with peer.lock:
            peer.mine = replace(peer.mine, done=True, heard=heard)

    def conflict(self, round_: int) -> None:
        self.peer.conflicts += 1
        log.warning("step %d: round %d was won before us: no target", self.step, round_)
