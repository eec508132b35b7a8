"""`seeingeye soak --missions N [--seed S]`: many missions, each with random faults, and a table.

Each mission is a shipped launch file (`navlab`, `navlab-1`, `navlab-6`, `navlab-auction`,
`navlab-secure`: TLS and a router, `navlab-camera`: the rendered camera in the loop) run through
`seeingeye launch` with recording (grid motion at speed 150, but the camera mission at its own
physics and pace), plus one to three faults drawn from the seed: an observer SIGKILLed, an
observer trapped, the coordinator SIGKILLed (the launcher restarts it from its checkpoint), the
recorder SIGKILLed (restarted into a new part), lossy links (the mission in physics at speed 15,
every e-puck's link a loaded piconet's, `sim.radio`, and one observer's cut off for 2–20 s of
world time), the camera SIGKILLed (camera missions: restarted, it takes up its tracks), the
router SIGKILLed (router missions: restarted on its endpoint),
garbage on every key for the whole mission, and — where network namespaces can be made (root
and iproute2, `sim.netns`) — a cut link: the mission runs on three hosts (the world,
coordinator, recorder and a router whose clients they all are on lab1, half the observers on
lab2, the others and the actor on lab3, speed 30) and lab2's or lab3's link goes down for 2–5 s
at step 10, 20 or 30 (with lab3 cut, the coordinator waits for the actor; in auction mode a peer
out of sight of the team holds, and one the others went on without leaves and comes back in).
A SIGKILLed auction peer is restarted by the launcher and comes back in at a step the live
peers agree on. The table: missions completed (the actor
at the goal), steps, robots lost, messages dropped by the processes, for each killed service
how long it took from the kill to the mission moving again (for an auction peer: to its return),
and for cut links how long the loss took to be seen and the robots to rejoin.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

from base.files import write_json
from seeingeye.paths import ROOT
from sim.netns import Lab, available

MISSIONS = (
    "navlab-paper.toml",
    "navlab-1.toml",
    "navlab-6.toml",
    "navlab-auction.toml",
    "navlab-secure.toml",
    "navlab-camera.toml",
)
FAULTS = (
    "kill observer",
    "trap observer",
    "kill coordinator",
    "kill recorder",
    "garbage",
    "lossy links",
)
LOSSY = "lossy links"  # physics (speed 15), every link a loaded piconet's, one cut off a while
#: the services a mission of its kind may lose, besides FAULTS
SERVICE_FAULTS = {"navlab-camera.toml": "kill camera", "navlab-secure.toml": "kill router"}
CUT = "cut link"
#: what shows a killed service's mission moving again: its own line, after the kill
RESUMED = {
    "coordinator": r"resuming from the checkpoint",
    "camera": r"camera: taken up from the last poses",
    "router": r"coordinator: step \d+: \S+ is back",
    "peer": r"\S+ is back: it rejoins",  # an auction peer, restarted: the first peer to take it
}


@dataclass
class Result:
    mission: str
    faults: list[str]
    status: str = "none"
    steps: int = 0
    lost: list[str] = field(default_factory=list)
    dropped: int = 0  # keys on which some process dropped a message (logged once a key)
    recovery: dict[str, list[float]] = field(default_factory=dict)  # service → kill → moving, s
    seconds: float = 0.0
    cut_seen: float | None = None  # seconds from the cut to the first of its robots lost
    cut_back: float | None = None  # seconds from the link's return to the last one back


def _faults(
    rnd: random.Random, mission: str, observers: list[str], cuts: bool
) -> tuple[list[str], str, tuple[int, float, int] | None]:
    """The faults of one mission, as names, as [[fault]] tables, and a cut link's (step,
    seconds, lab host) when one is drawn."""
    # a router's or the camera's mission keeps its own topology (not moved to the lab): no cut
    drawn = [
        *FAULTS,
        *([CUT] if cuts and mission not in SERVICE_FAULTS else []),
        # thrice: a mission of that kind draws its own service's kill about as often as not
        *([SERVICE_FAULTS[mission]] * 3 if mission in SERVICE_FAULTS else []),
    ]
    chosen = list(dict.fromkeys(rnd.sample(drawn, rnd.randint(1, 3))))
    cut = None
    if CUT in chosen:
        chosen.remove(CUT)
        if len(observers) > 1:  # an observer on either side
            cut = (rnd.choice((10, 20, 30)), round(rnd.uniform(2.0, 5.0), 1), rnd.choice((2, 3)))
            chosen = [f for f in chosen if f != "garbage"]  # its session is outside the lab
    if "auction" in mission:  # no coordinator to kill
        chosen = [f for f in chosen if f != "kill coordinator"] or ["kill observer"]
    if len(observers) == 1:  # the lone observer is the mission: keep it
        chosen = [f for f in chosen if "observer" not in f] or ["garbage"]
    victims = rnd.sample(observers, min(2, len(observers)))
    tables, names = [], []
    for fault in chosen:
        step = rnd.randint(5, 40)
        if fault == "kill observer":
            tables.append(f'[[fault]]\nat_step = {step}\nkill = "{victims[0]}"\n')
            names.append(f"kill {victims[0]} at {step}")
        elif fault == "trap observer":
            tables.append(f'[[fault]]\nat_step = {step}\ntrap = "{victims[-1]}"\n')
            names.append(f"trap {victims[-1]} at {step}")
        elif fault.startswith("kill ") and fault != "kill observer":
            who = fault.split()[1]
            tables.append(f'[[fault]]\nat_step = {step}\nkill = "{who}"\n')
            names.append(f"kill {who} at {step}")
        elif fault == LOSSY:
            seconds = round(rnd.uniform(2.0, 20.0), 1)
            tables.append(
                f'[link]\n\n[[fault]]\nat_step = {step}\ncut = "{victims[0]}"\n'
                f"seconds = {seconds}\n"
            )
            names.append(f"lossy links, {victims[0]}'s cut at {step} for {seconds:g} s")
        else:
            names.append("garbage")
    if cut is not None:
        names.append(f"cut lab{cut[2]} at {cut[0]} for {cut[1]:g} s")
    return names, "\n".join(tables), cut


def _garbage(namespace: str, endpoint: str, stop: threading.Event) -> None:
    from base.bus import Bus

    keys = ["mission", "map", "robot/obs1/report", "robot/obs2/cmd", "robot/obs1/bids"]
    with Bus(namespace, connect=[endpoint]) as bus:
        n = 0
        while not stop.wait(0.01):
            for key in keys:
                bus.session.put(bus.key(key), os.urandom(n % 40))
                n += 1


class Watch:
    """What a mission's output says, line by line, into its Result: the faults' times and the
    recoveries, cut links' losses and returns, drops, and the result."""

    def __init__(self, result: Result, cut_off: frozenset[str]) -> None:
        self.result = result
        self.cut_off = cut_off
        self.auction = "auction" in result.mission
        self.down = self.up = 0.0  # when a cut link went down and came back
        self.killed: dict[str, float] = {}  # service → when, while it has not resumed

    def line(self, line: str) -> None:
        result, now = self.result, time.monotonic()
        # the coordinator's lines, or in auction mode any peer's
        robot = re.search(r"\w+: step \d+: (\S+) (is gone|missed|is back)", line)
        if robot and robot.group(1) in self.cut_off and self.down:
            if robot.group(2) != "is back" and result.cut_seen is None:
                result.cut_seen = now - self.down
            elif robot.group(2) == "is back" and self.up:
                result.cut_back = now - self.up
        killed = re.match(r"fault: step \d+: SIGKILL (\S+)", line)
        if killed and (service := _service(killed.group(1), self.auction)) in RESUMED:
            self.killed[service] = now
        for service, when in list(self.killed.items()):
            if re.search(RESUMED[service], line):
                result.recovery.setdefault(service, []).append(now - when)
                del self.killed[service]
        if "dropped a message on" in line:
            result.dropped += 1
        if m := re.match(r"mission (\S+): (\d+) steps, .*robots lost: (.*)$", line):
            result.status, result.steps = m.group(1), int(m.group(2))
            result.lost = [] if m.group(3) == "none" else m.group(3).split(", ")


def _service(name: str, auction: bool) -> str:
    """What a killed process counts as in the table: an auction mission's robot is a "peer"."""
    return "peer" if auction and name not in RESUMED and name != "recorder" else name


def run_one(
    path: Path,
    mission: str,
    faults: list[str],
    folder: Path,
    lab: Lab | None = None,
    cut: tuple[int, float, int] | None = None,
    cut_off: frozenset[str] = frozenset(),
) -> Result:
    """One mission through the launcher; with `cut`, on `lab`, `cut_off` naming the robots
    the cut takes off."""
    result = Result(mission, faults)
    watch = Watch(result, cut_off)
    started = time.monotonic()
    prefix = lab.run(1) if lab is not None and cut is not None else []
    pace = [] if "camera" in mission else ["--world", "grid", "--speed", "30" if prefix else "150"]
    if any(f.startswith(LOSSY) for f in faults) and "camera" not in mission:
        pace = ["--world", "physics", "--speed", "15"]  # links matter where wheels turn
    cutter: threading.Thread | None = None

    def pull_the_cable(seconds: float, host: int) -> None:
        assert lab is not None
        watch.down = time.monotonic()
        lab.cut(host)
        time.sleep(seconds)
        lab.mend(host)
        watch.up = time.monotonic()

    argv = [*prefix, sys.executable, "-m", "seeingeye", "launch", str(path), *pace]
    proc = subprocess.Popen(
        [*argv, "--record", str(folder / "soak.mcap")],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    stop = threading.Event()
    spewer = None
    assert proc.stdout is not None
    try:
        for line in proc.stdout:
            if cut is not None and cutter is None and line.startswith(f"step {cut[0]}:"):
                cutter = threading.Thread(target=pull_the_cable, args=(cut[1], cut[2]))
                cutter.start()
            m = re.match(r"namespace (\S+) endpoint (\S+)", line)
            if m and "garbage" in faults and spewer is None:
                spewer = threading.Thread(target=_garbage, args=(*m.groups(), stop))
                spewer.start()
            watch.line(line)
        proc.wait(timeout=900)
    finally:
        stop.set()
        proc.kill()
        if spewer is not None:
            spewer.join(timeout=5)
        if cutter is not None:
            cutter.join(timeout=10)
    result.seconds = time.monotonic() - started
    return result


def soak(args: argparse.Namespace) -> int:
    from base.launchfile import load, relocated

    rnd = random.Random(args.seed)
    results: list[Result] = []
    cuts = available()
    if not cuts:
        print("soak: no network namespaces here (root and iproute2): no cut links drawn")
    with (
        tempfile.TemporaryDirectory(prefix="soak-") as tmp,
        Lab() if cuts else nullcontext() as lab,
    ):
        folder = Path(tmp)
        print(f"{'#':>3} {'mission':22} {'status':10} {'steps':>5} {'lost':14} faults")
        for n in range(1, args.missions + 1):
            mission = rnd.choice(MISSIONS)
            shipped = ROOT / "launch" / mission
            observers = [r.id for r in load(shipped).observers]
            names, tables, cut = _faults(rnd, mission, observers, cuts)
            text = relocated(shipped)
            cut_off: frozenset[str] = frozenset()
            if cut is not None and lab is not None:
                lab2 = set(observers[: (len(observers) + 1) // 2])  # lab3: the rest, the actor
                robots = [r.id for r in load(shipped).robots]
                # every process a client of a router on lab1: a peer mesh is not cut-proof
                text = lab.placed(text, {r: 2 if r in lab2 else 3 for r in robots}) + "\n[router]\n"
                cut_off = frozenset(r for r in robots if (r in lab2) == (cut[2] == 2))
            path = folder / f"soak-{n}.toml"
            path.write_text(text + "\n" + tables)
            result = run_one(path, mission, names, folder, lab, cut, cut_off)
            results.append(result)
            print(
                f"{n:>3} {mission:22} {result.status:10} {result.steps:>5} "
                f"{', '.join(result.lost) or '-':14} {'; '.join(names)}",
                flush=True,
            )
    done = [r for r in results if r.status == "reached"]
    recovery: dict[str, list[float]] = {}
    for r in results:
        for service, times in r.recovery.items():
            recovery.setdefault(service, []).extend(times)
    seen = [r.cut_seen for r in results if r.cut_seen is not None]
    back = [r.cut_back for r in results if r.cut_back is not None]
    cut_links = sum(any(f.startswith("cut") for f in r.faults) for r in results)
    kills = {
        service: sum(
            f.startswith("kill ") and _service(f.split()[1], "auction" in r.mission) == service
            for r in results
            for f in r.faults
        )
        for service in RESUMED
    }
    print(
        f"\n{len(done)} of {len(results)} missions completed (the actor at the goal); "
        f"steps median {statistics.median(r.steps for r in results):.0f}; "
        f"robots lost {sum(len(r.lost) for r in results)}; "
        f"keys with dropped messages {sum(r.dropped for r in results)}"
        + (
            f"; {cut_links} cut links: loss seen after median {statistics.median(seen):.1f} s "
            f"(worst {max(seen):.1f}), rejoined after median {statistics.median(back):.1f} s "
            f"(worst {max(back):.1f}; {len(back)} of {cut_links} rejoined before the end)"
            if seen and back
            else f"; {cut_links} cut links"
        )
    )
    print(f"\n{'killed':12} {'kills':>5} {'moving again':>13} {'median s':>9} {'worst s':>8}")
    for service, count in kills.items():
        times = recovery.get(service, [])
        median = f"{statistics.median(times):.2f}" if times else "-"
        worst = f"{max(times):.2f}" if times else "-"
        print(f"{service:12} {count:>5} {len(times):>13} {median:>9} {worst:>8}")
    if args.json:
        write_json(args.json, {"missions": [r.__dict__ for r in results]})
    return 0 if len(done) == len(results) else 1
