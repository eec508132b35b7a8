"""What every process that runs the mission loop over the bus needs — the coordinator, and
each robot's peer in auction mode: the reports by step and who is alive (`Reports`), the cells
lost robots' bodies touch (`Wrecks`), and the rules that turn a step's reports into its
`Outcome` and announce the step (`Referee`).

A robot whose liveliness token vanishes (its process died) is lost at once, and so is one whose
report says its link is down (`adrift`: it may drive on, blind) until a report says it is back;
one that reports "not reached" `STUCK_AFTER` steps in a row is stuck, and lost too; one that misses
`MISSES_ALLOWED` reports in a row is lost. Lost robots' cells become obstacles; so does every
cell a lost robot's measured pose touches afterwards: a real e-puck whose agent died keeps its
last wheel speeds and drives on until it hits something.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections import Counter
from collections.abc import Callable, Iterable

import numpy as np

from base.bus import Bus
from base.epuck import RADIUS, footprint
from base.grid import UNKNOWN, Cell, explored_percent, redundancy_percent
from base.launchfile import LaunchConfig
from base.logs import logger
from base.mapstream import MapStream
from base.messages import Mission, Plan, Pose, Report
from coordinator.mission import Outcome, Run
from coordinator.step import StepPlan, Team

STUCK_AFTER = 5
MISSES_ALLOWED = 3
REJOIN_AFTER = 0.2  # seconds: a report must come this long after a robot was lost, to rejoin
REJOIN_WINDOW = 10.0  # seconds after a loss in which the mission does not call itself stalled
GONE_AFTER = 0.3  # seconds a vanished token must stay away before its process counts as gone
CAMERA_WAIT = 30.0  # seconds the mission holds for a dead camera process to be back
KEPT_STEPS = 2  # a step's wait keeps the reports of this many steps before it (latency: one)
REPORTS_AHEAD = 2  # steps past the latest waited for that a robot's report may name

log = logger("coordinator")


class Reports:
    """The agents' reports by step, and who is alive; waits end on a change or a deadline."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.by_step: dict[int, dict[str, Report]] = {}
        self.arrived: dict[tuple[int, str], float] = {}  # first arrival, perf_counter seconds
        self.alive: set[str] = set()
        self.shape = shape
        self.refused = 0
        self.gone: set[str] = set()  # seen alive, then gone (and not back since)
        self.losses: Counter[str] = Counter()  # how often each was seen to go
        self.vanished: dict[str, float] = {}  # tokens gone less than GONE_AFTER ago: when
        # told each time a robot comes to count as gone (a peer's waits on its bids end then)
        self.on_gone: Callable[[str], None] | None = None
        self.latest: dict[str, Report] = {}  # each robot's newest report
        self.waited = -1  # the latest step waited for: a report far past it is no robot's
        self.heard: dict[str, float] = {}  # when each robot's last report came, repeats too
        self.changed = threading.Condition()

    def on_report(self, _key: str, report: Report) -> None:
        if not self.fits(report):
            self.refused += 1
            if self.refused == 1:
                log.warning("refused a report off the map or with a bad state: %s", report)
            return
        now = time.perf_counter()
        with self.changed:
            self.by_step.setdefault(report.step, {})[report.robot] = report
            self.arrived.setdefault((report.step, report.robot), now)
            self.heard[report.robot] = now
            held = self.latest.get(report.robot)
            if (
                held is None
                or not self._plausible(held.step)
                or (report.step >= held.step and self._plausible(report.step))
            ):
                self.latest[report.robot] = report
            self.changed.notify_all()

    def _plausible(self, step: int) -> bool:
        """Could a live robot have reported `step`? Not far past the steps waited for (a
        stray report of a step far ahead must not stand for the robot's newest)."""
        return self.waited < 0 or step <= self.waited + REPORTS_AHEAD

    def fits(self, report: Report) -> bool:
        """Well-typed is not enough: every cell on the map, every state −1, 0 or 1."""
        rows, cols = self.shape
        cells = [report.cell, *((r, c) for r, c, _ in report.sensed)]
        return (
            report.step >= 0
            and all(0 <= r < rows and 0 <= c < cols for r, c in cells)
            and all(s in (-1, 0, 1) for _, _, s in report.sensed)
        )

    def on_alive(self, name: str, alive: bool) -> None:
        """A token seen or vanished. A vanished one counts as gone only once it has stayed
        away `GONE_AFTER`: a router's clients that fail over to another router declare
        their tokens again within milliseconds, and they were never gone."""
        with self.changed:
            if alive:
                self.alive.add(name)
                self.vanished.pop(name, None)
                self.gone.discard(name)  # back (a link that came back): it may rejoin
            elif name in self.alive:
                self.alive.discard(name)
                self.vanished[name] = stamp = time.perf_counter()
                timer = threading.Timer(GONE_AFTER, self._confirm, (name, stamp))
                timer.daemon = True
                timer.start()
            self.changed.notify_all()

    def _confirm(self, name: str, stamp: float) -> None:
        with self.changed:
            confirmed = self.vanished.get(name) == stamp  # not back since it vanished
            if confirmed:
                del self.vanished[name]
                self.gone.add(name)
                self.losses[name] += 1
                self.changed.notify_all()
        if confirmed and self.on_gone is not None:
            self.on_gone(name)

    def wait(self, step: int, robots: list[str], timeout: float) -> dict[str, Report]:
        """Reports of `step` from `robots`, once all are in or gone, or at the deadline."""

        def ready() -> bool:
            got = self.by_step.get(step, {})
            return all(r in got or r in self.gone for r in robots)

        with self.changed:
            self.waited = max(self.waited, step)
            self.changed.wait_for(ready, timeout)
            self._forget(step - KEPT_STEPS)
            return dict(self.by_step.get(step, {}))

    def _forget(self, before: int) -> None:
        """Drop the reports of steps before `before`: steps are waited for in order. A whole
        mission's reports, kept, made every full garbage collection slower: 20 robots on 10⁵
        cells had eight of 20–650 ms over a mission, some inside a step; once dropped, three,
        all at the start and the end."""
        for old in [s for s in self.by_step if s < before]:
            del self.by_step[old]
        for key in [k for k in self.arrived if k[0] < before]:
            del self.arrived[key]


class Wrecks:
    """The cells lost robots' bodies have touched, from their poses, since they were lost."""

    def __init__(self, bus: Bus, shape: tuple[int, int], noise: float = 0.0) -> None:
        self.bus = bus
        self.shape = shape
        # a noisy pose must not make a still robot touch its neighbours: the body is taken
        # smaller by the camera's error bound
        self.radius = max(RADIUS - noise, 0.005)
        self.cells: set[Cell] = set()
        self.fresh: set[Cell] = set()  # not yet handed to the mission loop
        self.by_robot: dict[str, set[Cell]] = {}
        self.released: set[str] = set()  # lost robots that came back: no wrecks now
        self.subscribed: set[str] = set()
        self.lock = threading.Lock()

    def watch(self, robot: str) -> None:
        with self.lock:
            self.released.discard(robot)
        if robot not in self.subscribed:
            self.subscribed.add(robot)
            self.bus.subscribe(f"robot/{robot}/pose", Pose, self.on_pose)

    def on_pose(self, _key: str, pose: Pose) -> None:
        rows, cols = self.shape
        touched = {
            c
            for c in footprint(pose.x, pose.y, self.radius)
            if 0 <= c[0] < rows and 0 <= c[1] < cols
        }
        with self.lock:
            if pose.robot in self.released:
                return  # a robot that rejoined: a robot again, no wreck
            mine = self.by_robot.setdefault(pose.robot, set())
            mine |= touched
            touched -= self.cells
            self.cells |= touched
            self.fresh |= touched

    def by(self) -> list[tuple[str, set[Cell]]]:
        """Each lost robot's touched cells, copied under the lock (poses keep coming)."""
        with self.lock:
            return [(robot, set(cells)) for robot, cells in self.by_robot.items()]

    def release(self, robot: str) -> set[Cell]:
        """A lost robot is back: the cells only its body touched are no wreck's."""
        with self.lock:
            self.released.add(robot)
            mine = self.by_robot.pop(robot, set())
            others = set().union(*self.by_robot.values()) if self.by_robot else set()
            freed = mine - others
            self.cells -= freed
            self.fresh -= freed
            return freed

    def take(self, keep_clear: set[Cell]) -> list[Cell]:
        """The cells touched since the last call, except those live robots stand in."""
        with self.lock:
            new = sorted(self.fresh - keep_clear)
            self.fresh &= keep_clear  # a cell a live robot leaves later still counts
        return new


class Referee:
    """A step's reports → its Outcome, by the loss rules; and the step's announcements (the
    known map, the plan, the mission state) for the launcher, the recorder and the views."""

    def __init__(
        self,
        bus: Bus,
        config: LaunchConfig,
        reports: Reports,
        cells: dict[str, Cell],
        *,
        rejoin: bool = False,
        on_cue: bool = False,
    ):
        self.bus = bus
        self.rejoin = rejoin  # a lost robot whose process is back takes part again
        # ... at the step after the one its report names (auction peers: each judges alike),
        # rather than as soon as it reports (the coordinator)
        self.on_cue = on_cue
        self.held: dict[str, set[Cell]] = {}  # cells made obstacles for a robot when lost
        self.lost_at: dict[str, float] = {}  # perf_counter seconds
        self.reports = reports
        self.robots = [r.id for r in config.robots]
        self.cells = cells
        self.lost: set[str] = set()
        self.stuck: set[str] = set()
        self.not_reached: dict[str, int] = dict.fromkeys(self.robots, 0)
        self.misses: dict[str, int] = dict.fromkeys(self.robots, 0)
        self.wrecks = Wrecks(bus, reports.shape, config.pose_noise)
        self.explored = 0
        self.camera = config.camera != "perfect"  # poses come from the camera process
        self.camera_losses = 0  # the camera's losses when the step's commands went out
        # the map's stream: this process's own, so a successor's starts with a keyframe
        self.maps = MapStream(uuid.uuid4().hex[:12])

    def to_json(self) -> dict:
        """What a restarted coordinator needs to judge the next steps as this one would."""
        return {
            "lost": sorted(self.lost),
            "stuck": sorted(self.stuck),
            "not_reached": dict(self.not_reached),  # copies: a peer serves this state later
            "misses": dict(self.misses),
            "explored": self.explored,
            "wrecks": sorted([list(c) for c in self.wrecks.cells]),
            "wrecks_by": {r: sorted([list(c) for c in cells]) for r, cells in self.wrecks.by()},
            "held": {r: sorted([list(c) for c in cells]) for r, cells in self.held.items()},
        }

    def restore(self, data: dict) -> None:
        self.lost = set(data["lost"])
        self.stuck = set(data["stuck"])
        self.not_reached.update(data["not_reached"])
        self.misses.update(data["misses"])
        self.explored = int(data["explored"])
        self.wrecks.cells = {(int(r), int(c)) for r, c in data["wrecks"]}
        by = data.get("wrecks_by", {})  # whose body touched which: a return frees its own
        self.wrecks.by_robot = {r: {(int(a), int(b)) for a, b in cells} for r, cells in by.items()}
        self.held = {r: {(int(a), int(b)) for a, b in cells} for r, cells in data["held"].items()}
        now = time.perf_counter()  # a robot back by now shows it with a report from now on
        self.lost_at = dict.fromkeys(self.lost, now)
        for robot in self.lost:
            self.wrecks.watch(robot)

    def judge(self, step: int, commands: dict[str, Cell], got: dict[str, Report]) -> Outcome:
        """The step's outcome from the reports `got` for the `commands` sent. A robot that
        did not get there while the camera was down (its poses stale) is not counted stuck."""
        outcome = Outcome({}, [])
        blind = self.camera and (
            "camera" in self.reports.gone or self.reports.losses["camera"] != self.camera_losses
        )
        for robot, cell in commands.items():
            report = got.get(robot)
            if robot in self.reports.gone:
                outcome.lost.append(robot)
                log.warning("step %d: %s is gone (liveliness)", step, robot)
                if report is not None:  # it reported before it went: where it is, what it saw
                    outcome.cells[robot] = report.cell
                    outcome.sensed.extend(report.sensed)
                continue
            if report is None:
                self.misses[robot] += 1
                if self.misses[robot] >= MISSES_ALLOWED:
                    outcome.lost.append(robot)
                    outcome.blocked.append(cell)  # it may have got there before it went quiet
                    self.held.setdefault(robot, set()).add(cell)
                    log.warning(
                        "step %d: %s missed %d reports: lost", step, robot, self.misses[robot]
                    )
                continue
            self.misses[robot] = 0
            outcome.cells[robot] = report.cell
            outcome.sensed.extend(report.sensed)
            if report.adrift:  # its link is down: it may drive on, blind, wherever it goes
                outcome.lost.append(robot)
                outcome.blocked.append(cell)  # it may still be on its way there
                self.held.setdefault(robot, set()).add(cell)
                log.warning(
                    "step %d: %s's link is down: lost until it is back, its cells obstacles",
                    step,
                    robot,
                )
                continue
            moving = cell != self.cells[robot]
            # a robot held up by another that stayed in its way is not itself stuck
            blocked = any(r != robot and got[r].cell == cell for r in commands if r in got)
            if not moving or report.reached:
                self.not_reached[robot] = 0
            elif not blocked and not blind:
                self.not_reached[robot] += 1
            if self.not_reached[robot] >= STUCK_AFTER:
                outcome.lost.append(robot)
                self.stuck.add(robot)
                log.warning("step %d: %s failed to move %d times: stuck", step, robot, STUCK_AFTER)
        if self.rejoin:
            self._rejoin(step, commands, outcome)
        self.cells.update(outcome.cells)
        self.lost.update(outcome.lost)
        for robot in outcome.lost:
            self.wrecks.watch(robot)
            self.lost_at[robot] = time.perf_counter()
        alive_cells = {c for r, c in self.cells.items() if r not in self.lost}
        touched = self.wrecks.take(alive_cells)
        if touched:
            log.info("step %d: lost robots touched %s: obstacles", step, touched)
        outcome.blocked.extend(touched)
        return outcome

    def await_camera(self, step: int) -> None:
        """Before step `step`'s commands: while the camera process is down (its token gone),
        hold every robot — command nobody, count no step — until it is back, for up to
        `CAMERA_WAIT` (the launcher starts a dead one again)."""
        if self.camera and "camera" in self.reports.gone:
            log.warning("before step %d: the camera is down: every robot holds", step)
            started = time.perf_counter()
            with self.reports.changed:
                back = self.reports.changed.wait_for(
                    lambda: "camera" not in self.reports.gone, CAMERA_WAIT
                )
            waited = time.perf_counter() - started
            if back:
                log.warning("the camera is back after %.1f s: step %d goes on", waited, step)
            else:
                log.error("the camera stayed down %.0f s: step %d goes on without it", waited, step)
        self.camera_losses = self.reports.losses["camera"]

    def may_return(self, robots: Iterable[str] | None = None) -> bool:
        """Was a robot (of `robots`) lost to liveliness or silence lately (a cut link)?"""
        now = time.perf_counter()
        which = self.lost - self.stuck if robots is None else (self.lost - self.stuck) & set(robots)
        return self.rejoin and any(now - self.lost_at.get(r, 0.0) < REJOIN_WINDOW for r in which)

    def await_return(self, step: int, needed: list[str]) -> Outcome:
        """The mission cannot go on without one of `needed` (the actor, or any observer), but
        one was lost to liveliness or silence lately and may come back (a cut link): wait for
        a lost robot to rejoin while that holds. No robot is commanded meanwhile."""
        outcome = Outcome({}, [])
        if self.may_return(needed):
            waiting = ", ".join(sorted((self.lost - self.stuck) & set(needed)))
            log.warning("after step %d: waiting for %s to come back", step, waiting)
        while not outcome.rejoined and self.may_return(needed):
            with self.reports.changed:
                self.reports.changed.wait(REJOIN_AFTER)
            self._rejoin(step, {}, outcome)
        self.cells.update(outcome.cells)
        return outcome

    def _rejoin(self, step: int, commands: dict[str, Cell], outcome: Outcome) -> None:
        """Robots lost to liveliness or silence whose process is back, with a report (`on_cue`:
        a report of this very step): they take part again from the next step, at the cell they
        last reported; the cells made obstacles for them are freed. Stuck robots stay lost:
        their process never left."""
        for robot in sorted(self.lost - self.stuck):
            report = self.reports.latest.get(robot)
            if self.on_cue:  # a restarted peer's first report names the step before its return
                report = self.reports.by_step.get(step, {}).get(robot)
                fresh = report is not None
            else:
                heard = self.reports.heard.get(robot, 0.0)
                fresh = heard > self.lost_at.get(robot, 0.0) + REJOIN_AFTER
            if robot in commands or report is None or not fresh or report.adrift:
                continue  # no sign of life since it was lost, or still adrift
            if robot not in self.reports.alive and self.bus.is_alive(robot):
                self.reports.on_alive(robot, True)  # reports, and a token: the DELETE was stale
            if robot not in self.reports.alive or robot in self.reports.gone:
                continue
            self.lost.discard(robot)
            self.misses[robot] = self.not_reached[robot] = 0
            outcome.rejoined.append(robot)
            outcome.cells[robot] = report.cell
            outcome.freed.extend(sorted(self.wrecks.release(robot) | self.held.pop(robot, set())))
            log.warning("step %d: %s is back: it rejoins at %s", step, robot, report.cell)

    def announce(self, step: int, team: Team, plan: StepPlan) -> None:
        """The map, plan and mission of a step."""
        distance = -1
        if team.actor is not None and team.goal is not None:
            distance = abs(team.actor[0] - team.goal[0]) + abs(team.actor[1] - team.goal[1])
        self.bus.publish("map", self.maps.message(step, team.known))
        who = {cell: rid for rid, cell in self.cells.items()}
        count = int(np.count_nonzero(team.known != UNKNOWN))
        gamma = redundancy_percent(step, count - self.explored, len(team.observers))
        self.explored = count
        self.bus.publish(
            "plan",
            Plan(
                step,
                [who.get(c, "?") for c in team.observers],
                [t if t is not None else (-1, -1) for t in plan.targets],
                [p.cells if p is not None else [] for p in plan.paths],
                team.goal,
                explored_percent(team.known),
                gamma,
            ),
        )
        robots = set(self.robots)
        self.bus.publish(
            "mission",
            Mission(
                step,
                "running",
                explored_percent(team.known),
                sorted(self.reports.alive & robots - self.lost),
                sorted((self.reports.gone & robots) | self.lost),
                actor_distance=distance,
                stuck=sorted(self.stuck),
            ),
        )

    def final(self, run: Run, repeat: int = 5) -> Mission:
        """The mission's end, said more than once: the launcher and the agents stop on it."""
        final = Mission(
            run.steps,
            run.status,
            run.eta[-1],
            [],
            run.lost,
            actor_moves=run.actor_moves,
            stuck=sorted(self.stuck),
        )
        for _ in range(repeat):
            self.bus.publish("mission", final)
            time.sleep(0.05)
        return final


def first_reports(
    reports: Reports,
    config: LaunchConfig,
    timeout: float,
    gather: Callable[[int, list[str], float], dict[str, Report]] | None = None,
) -> tuple[dict[str, Cell], Outcome]:
    """Every robot's first report (step 0), or its start cell and lost: the mission's start.
    `gather` waits for reports (default: `reports.wait`; the auction's peers re-request)."""
    robots = [r.id for r in config.robots]
    if config.recorded:  # the record starts with the mission: nothing of step 1 goes missing
        with reports.changed:
            if not reports.changed.wait_for(lambda: "recorder" in reports.alive, timeout):
                log.warning("the recorder is not there after %.0f s: starting without it", timeout)
    first = (gather or reports.wait)(0, robots, timeout)
    missing = [r for r in robots if r not in first]
    if missing:
        log.warning("no first report from %s: lost", ", ".join(missing))
    cells = {r.id: r.start for r in config.robots}
    cells.update({rid: rep.cell for rid, rep in first.items()})
    sensed = [s for rep in first.values() for s in rep.sensed]
    return cells, Outcome(dict(cells), sensed, missing)
