"""Auction mode: no coordinator; the observers auction the frontier cells among themselves.

The same algorithm, distributed: on grid motion the auction gives the coordinator's commands
step by step, with a quarter of the auction's messages lost, and whichever observer dies."""

import json
import os
import random
import re
import signal
import time
from collections import defaultdict

import pytest
from conftest import ROOT, launch
from mcap.reader import make_reader
from test_processes import FAST, LAUNCH, start

from base.launchfile import with_settings
from base.messages import Command, Report, decode

AUCTION = LAUNCH / "navlab-auction.toml"


def recorded(path):
    """(step, robot) → (commanded cell, target), and step → every robot's reported cell."""
    commands, cells = {}, defaultdict(dict)
    with path.open("rb") as f:  # the raw copies, decoded as the processes decode them
        for _, channel, message in make_reader(f).iter_messages():
            topic = channel.topic
            if topic.startswith("raw/robot/") and topic.endswith("/cmd"):
                command = decode(message.data, Command)
                commands[(command.step, command.robot)] = (command.cell, command.target)
            elif topic.startswith("raw/robot/") and topic.endswith("/report"):
                report = decode(message.data, Report)
                cells[report.step][report.robot] = report.cell
    return commands, cells


def variant(text: str, name: str) -> str:
    path = ROOT / "out" / f"test-{name}.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text.replace('"../maps/', f'"{ROOT}/maps/'))
    return str(path)


def paper_auction(more: str = "") -> str:
    """The paper's mission (85 steps, navlab-paper.toml) in auction mode: long enough for a
    killed peer to come back in before the end."""
    text = with_settings(LAUNCH / "navlab-paper.toml", coordination="auction") + more
    return variant(text, "paper-auction" + ("-more" if more else ""))


@pytest.fixture(scope="module")
def coordinated(tmp_path_factory):
    """The coordinator's run of the navlab mission, recorded, the reference."""
    out = tmp_path_factory.mktemp("coordinator") / "run.mcap"
    done = launch(str(LAUNCH / "navlab.toml"), *FAST, "--record", str(out))
    assert done.returncode == 0, done.stdout[-2000:]
    return (*recorded(out), re.search(r"mission reached: .*", done.stdout).group(0))


@pytest.mark.parametrize(
    "drop", [0.0, 0.25], ids=["lossless", "a quarter of the states lost, a quarter repeated late"]
)
def test_the_auction_gives_the_coordinators_commands_step_by_step(coordinated, drop, tmp_path):
    path = AUCTION
    if drop:
        text = AUCTION.read_text().replace("[[robot]]", f"auction_faults = {drop}\n[[robot]]", 1)
        path = variant(text, "auction-drop")
    out = tmp_path / "run.mcap"
    done = launch(str(path), *FAST, "--record", str(out), "--json", str(tmp_path / "run.json"))
    assert done.returncode == 0, done.stdout[-2000:]
    assert "started coordinator" not in done.stdout
    commands, cells = recorded(out)
    assert commands == coordinated[0]  # every target and next cell, every step
    after = {step: where for step, where in cells.items() if step > 0}
    assert after == {s: w for s, w in coordinated[1].items() if s > 0}  # every cell, every step
    assert coordinated[2] in done.stdout  # the same steps, PA and η
    steps, moves = map(
        int, re.search(r"(\d+) steps, actor moves \(PA\) (\d+)", coordinated[2]).groups()
    )
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["N"] == steps and run["PA"] == moves and len(run["steps"]) == steps + 1
    for step, where in cells.items():  # never two robots on one cell
        assert len(set(where.values())) == len(where), (step, where)
    faults = re.findall(r"(\d+) auction states dropped and (\d+) repeated late", done.stdout)
    assert len(faults) == 4, done.stdout[-2000:]  # every peer's closing line
    dropped, repeated = (sum(int(f[i]) for f in faults) for i in (0, 1))
    assert (dropped > 100 and repeated > 50) if drop else dropped == repeated == 0
    assert "conflicting claims" in done.stdout and " 0 conflicting" in done.stdout


@pytest.mark.parametrize(
    ("victim", "restart"), [("obs1", True), ("obs2", True), ("obs3", False)]
)  # obs1 speaks for the team
def test_sigkill_of_any_observer_at_a_random_moment_and_the_auction_still_reaches_the_goal(
    victim, restart, tmp_path
):
    """Restarted (the default), the killed peer comes back in: every peer takes it back at
    the step it named, and the four end alike, nobody lost. With `[agent] restart = false` its
    area goes to the others."""
    delay = random.Random(victim).uniform(0.0, 3.0)  # seconds after step 10: any phase
    path = paper_auction() if restart else paper_auction("\n[agent]\nrestart = false\n")
    out = tmp_path / "run.mcap"
    # 0.1 s of wall time a step: the kill lands somewhere in steps 10 to 40
    proc = start(str(path), "--world", "grid", "--speed", "60", "--record", str(out))
    pid = None
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if m := re.match(rf"started {victim} pid (\d+)", line):
                pid = int(m.group(1))
            if line.startswith("step 10:"):
                break
        assert pid is not None, "".join(lines)
        time.sleep(delay)
        os.kill(pid, signal.SIGKILL)
        rest = proc.communicate(timeout=120)[0]
    finally:
        proc.kill()
    text = "".join(lines) + rest
    assert proc.returncode == 0, text[-2000:]
    _, cells = recorded(out)
    for step, where in cells.items():
        assert len(set(where.values())) == len(where), (step, where)
    ends = re.findall(r"\[(\w+)\].* (\S+) after (\d+) steps \(auction\), lost: (.*?);", text)
    if not restart:
        assert re.search(rf"mission reached: .*robots lost: {victim}$", text, re.M), text[-2000:]
        assert "--rejoin" not in text and f"restart: the {victim}" not in text
        return
    assert re.search(rf"restart: the {victim} exited with status -9; started it again", text)
    cue = re.search(
        rf"\[{victim}\].*restarted after step (\d+): back in the auction at step (\d+)", text
    )
    assert cue, text[-3000:]
    back = int(cue.group(2))
    taken = re.findall(rf"\[(\w+)\].*step (\d+): {victim} is back: it rejoins", text)
    others = {"obs1", "obs2", "obs3", "actor"} - {victim}
    assert {peer for peer, _ in taken} == others, taken  # every live peer took it back ...
    assert {int(step) for _, step in taken} == {back - 1}, taken  # ... after the same step
    assert re.search(r"mission reached: .*robots lost: none$", text, re.M), text[-2000:]
    # the four peers, the returned one too, ended the same mission: same status, same steps
    assert {peer for peer, *_ in ends} == others | {victim}, ends
    assert len({(status, steps, lost) for _, status, steps, lost in ends}) == 1, ends
    assert ends[0][1:] == ("reached", ends[0][2], "none")
    assert any(victim in where for step, where in cells.items() if step >= back)  # it moved on


def test_killing_the_recorder_does_not_disturb_the_auction(tmp_path):
    out = tmp_path / "cut.mcap"
    proc = start(paper_auction(), *FAST, "--record", str(out))
    try:
        pid = None
        for line in proc.stdout:
            if m := re.match(r"started recorder pid (\d+)", line):
                pid = int(m.group(1))
            if line.startswith("step 20:"):
                break
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        rest = proc.communicate(timeout=120)[0]
    finally:
        proc.kill()
    assert proc.returncode == 0, rest[-2000:]
    assert "mission reached: 85 steps, actor moves (PA) 58" in rest  # as if nothing happened


def test_the_auction_drives_real_motion_too():
    """Physics: virtual e-pucks, the DFL loop, the serial links, and no coordinator — the
    first 25 steps (the whole mission takes longer and ends the same). obs2's agent is
    SIGKILLed mid-step 8: the launcher stops its robot first, then starts the agent again,
    and it rejoins."""
    text = AUCTION.read_text().replace("max_steps = 400", "max_steps = 25")
    text += '\n[[fault]]\nat_step = 8\nkill = "obs2"\n'
    done = launch(variant(text, "auction-physics"), "--speed", "15", timeout=300)
    out = done.stdout
    assert "mission max-steps: 25 steps" in out, out[-2000:]
    assert "robots lost: none" in out
    assert "at the end, every robot stopped" in out
    stopped = re.search(r"safety: obs2's agent exited with status -9: stopped obs2's wheels", out)
    again = re.search(r"restart: the obs2 exited with status -9; started it again", out)
    assert stopped and again and stopped.start() < again.start(), out[-3000:]
    assert re.search(r"step \d+: obs2 is back: it rejoins", out), out[-3000:]


def test_the_papers_rules_in_auction_mode_give_the_coordinators_commands_step_by_step(tmp_path):
    """C's bids are each observer's squared distances to the frontier; every peer runs C's
    rounds on them, and settles the moves by the same rule (the shipped auction runs CP,
    whose bids are rows of path costs: the test above)."""
    runs = {}
    for mode in ("coordinator", "auction"):
        out = tmp_path / f"{mode}.mcap"
        done = launch(
            str(LAUNCH / "navlab-paper.toml"), *FAST, "--coordination", mode, "--record", str(out)
        )
        assert done.returncode == 0, done.stdout[-2000:]
        assert ("started coordinator" in done.stdout) == (mode == "coordinator")
        runs[mode] = recorded(out), re.search(r"mission reached: .*", done.stdout).group(0)
    (commands, cells), line = runs["auction"]
    assert commands == runs["coordinator"][0][0]  # every target and next cell, every step
    assert cells == runs["coordinator"][0][1] and line == runs["coordinator"][1]
    assert "robots lost: none" in line
