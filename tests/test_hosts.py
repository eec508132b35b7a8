"""Several hosts: three network namespaces joined by veth links stand in for three computers.

lab1 runs the world, the coordinator and the recorder (and the launcher); obs1 and obs2 run on
lab2, obs3 and the actor on lab3. Addresses 10.77.0.0/24 exist only inside the namespaces.
Needs root and iproute2; skipped elsewhere."""

import re
import subprocess
import sys
import threading
import time

import pytest
from conftest import ROOT, shipped

from sim.netns import Lab, available

pytestmark = pytest.mark.skipif(
    not available(), reason="needs root and iproute2 network namespaces"
)


@pytest.fixture(scope="module")
def lab():
    with Lab() as made:
        yield made


def launch_file(tmp_path, lab: Lab, router: bool = False, auction: bool = False):
    """navlab on three hosts: peers meeting at the world's listener, or with `router` every
    process a client of a router on lab1; with `auction`, no coordinator."""
    text = shipped("navlab-auction.toml" if auction else "navlab-paper.toml")
    text = text.replace('world = "physics"', 'world = "grid"')
    path = tmp_path / "hosts.toml"
    placed = lab.placed(text, {"obs1": 2, "obs2": 2, "obs3": 3, "actor": 3})
    path.write_text(placed + ("\n[router]\n" if router else ""))
    return path


def launcher(lab: Lab, path, *extra):
    return subprocess.Popen(
        [*lab.run(1), sys.executable, "-m", "seeingeye", "launch", str(path), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )


def test_three_hosts_run_the_mission_to_the_goal(lab, tmp_path):
    proc = launcher(
        lab, launch_file(tmp_path, lab), "--speed", "100", "--record", str(tmp_path / "run.mcap")
    )
    out = proc.communicate(timeout=180)[0]
    assert proc.returncode == 0, out[-3000:]
    assert re.search(r"started obs1 pid \d+ on lab2 \(10\.77\.0\.2\)", out)
    assert re.search(r"started actor pid \d+ on lab3 \(10\.77\.0\.3\)", out)
    assert re.search(r"started coordinator pid \d+ on lab1 \(10\.77\.0\.1\)", out)
    assert "mission reached: 85 steps, actor moves (PA) 58" in out  # as on one host
    assert "robots lost: none" in out


HOSTS = {2: ("obs1", "obs2"), 3: ("obs3", "actor")}


@pytest.mark.parametrize(
    ("host", "auction"), [(2, False), (3, False), (2, True), (3, True)], ids=str
)
def test_a_cut_link_stops_that_hosts_robots_and_the_mission_resumes_when_it_returns(
    lab, tmp_path, host, auction
):
    """Every process a client of a router on lab1 (a peer mesh is not cut-proof: README). A
    host's link goes down for 4 s mid-mission: its robots are lost (their cells held as
    obstacles). With lab2 cut the others carry on; with lab3 cut the actor is gone too, and
    the coordinator waits for it, no step counted. When the link returns they rejoin, and
    the mission reaches the goal with nobody lost. In auction mode each cut-off peer is out
    of sight of the team and holds: with lab2 cut the others (the actor with them) carry on,
    and the two cut-off peers, back in sight and counted lost, leave and come back in as
    restarted peers; with lab3 cut no side sees enough of the team, every peer holds, and
    the step goes on when the link returns, nobody lost."""
    path = launch_file(tmp_path, lab, router=True, auction=auction)
    proc = launcher(lab, path, "--speed", "30")
    lines, stamps = [], []
    cut = threading.Event()

    def read():
        for line in proc.stdout:
            lines.append(line)
            stamps.append(time.monotonic())
            if line.startswith("step 10:"):
                cut.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert cut.wait(60), "".join(lines)[-2000:]
        down = time.monotonic()
        lab.cut(host)
        time.sleep(4.0)
        lab.mend(host)
        up = time.monotonic()
        proc.wait(timeout=180)
        reader.join(timeout=5)
    finally:
        proc.kill()
    out = "".join(lines)
    assert proc.returncode == 0, out[-3000:]
    assert "Traceback" not in out
    here = "|".join(HOSTS[host])
    there = "|".join(HOSTS[5 - host])
    timed = list(zip(stamps, lines, strict=True))
    gone = [t for t, line in timed if re.search(rf"({here}) (is gone|missed)", line)]
    back = [t for t, line in timed if re.search(rf"({here}) is back", line)]
    held = [t for t, line in timed if "out of sight: holding" in line]
    if auction:
        assert held and min(held) > down, out[-3000:]  # nobody judged for a team it cannot see
    if auction and host == 3:  # no side saw enough of the team: no one was lost
        assert not gone and not back, out[-3000:]
        assert "back in sight after" in out and "went on without us" not in out
        assert re.search(r"mission reached: .*robots lost: none", out), out[-3000:]
        return
    assert gone and back, out[-3000:]
    if auction:  # the cut-off peers left (status 4) and were started again to come back in
        for robot in HOSTS[host]:
            assert re.search(rf"\[{robot}\].*went on without us: leaving", out), out[-3000:]
            assert f"restart: the {robot} exited with status 4" in out, out[-3000:]
    # the other host never noticed the cut (a robot whose lease lapsed on a busy machine, at
    # another moment, is lost and rejoins like any other: that is not the cut)
    noticed = [
        line
        for t, line in timed
        if down <= t <= up + 3.0 and re.search(rf"({there}) (is gone|missed)", line)
    ]
    assert not noticed, noticed
    assert min(gone) > down and max(back) > up
    if host == 3:
        assert re.search(r"waiting for .*actor.* to come back", out), out[-3000:]
    assert re.search(r"mission reached: .*robots lost: none", out), out[-3000:]
    print(f"lost {min(gone) - down:.1f} s after the cut; back {max(back) - up:.1f} s after")
