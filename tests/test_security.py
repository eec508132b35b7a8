"""TLS and access rules on the bus: who may read, who may publish what, and whole missions."""

from __future__ import annotations

import json
import stat
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest
from conftest import ROOT, launch, shipped
from cryptography import x509
from cryptography.x509.oid import NameOID

from base.bus import Bus
from base.errors import InputError
from base.launchfile import load
from base.messages import Command, Report
from base.scenario import Scenario
from base.security import Security, access_rules, make_certs, missing_certs
from coordinator.mission import run_json
from sim.stepsim import run

TEAM = ["coordinator", "world", "launcher", "obs1", "obs2"]
WAIT = 10.0


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("certs")
    make_certs(folder, [*TEAM, "stranger"], days=1)  # a CA signature, but no team member
    return folder


@pytest.fixture(scope="module")
def foreign(tmp_path_factory) -> Path:
    """Another team's CA, with a certificate named like one of ours."""
    folder = tmp_path_factory.mktemp("foreign")
    make_certs(folder, ["coordinator"], days=1)
    return folder


class Inbox:
    def __init__(self) -> None:
        self.items: list[tuple[str, object]] = []
        self.changed = threading.Condition()

    def __call__(self, key: str, message: object) -> None:
        with self.changed:
            self.items.append((key, message))
            self.changed.notify_all()

    def wait(self, predicate, timeout: float = WAIT) -> bool:
        with self.changed:
            return self.changed.wait_for(lambda: predicate(self.items), timeout)


def member(certs: Path, name: str, namespace: str, connect=(), folder: Path | None = None) -> Bus:
    security = Security(folder or certs, name, TEAM)
    return Bus(namespace, connect=connect, security=security)


def command(step: int) -> Command:
    return Command("obs1", step, (3, 4), None)


def report(robot: str, step: int) -> Report:
    return Report(robot, step, (1, 2), True, [(0, 1, 0)])


def test_the_rules_give_each_role_its_own_keys_and_nothing_by_default():
    rules = access_rules("ns", TEAM)
    assert rules["default_permission"] == "deny"
    say = {r["id"]: r["key_exprs"] for r in rules["rules"] if r["id"].startswith("say-")}
    assert "ns/robot/*/cmd" in say["say-coordinator"]
    assert "ns/robot/obs1/report" in say["say-obs1"]
    assert not any("cmd" in k for k in say["say-obs1"])  # an agent never commands …
    assert not any("obs2" in k for k in say["say-obs1"])  # … nor reports for another
    assert say["say-launcher"] == ["ns/log/launcher"]
    auction = access_rules("ns", TEAM, "auction")
    said = next(r["key_exprs"] for r in auction["rules"] if r["id"] == "say-obs1")
    assert "ns/robot/obs1/cmd" in said and "ns/robot/obs2/cmd" not in said  # its own robot
    subjects = {s["id"]: s["cert_common_names"] for s in rules["subjects"]}
    assert subjects == {name: [name] for name in TEAM}


def test_certificates_name_their_holder_are_signed_by_the_ca_and_keys_stay_private(tmp_path):
    make_certs(tmp_path, ["obs1"], days=3)
    ca = x509.load_pem_x509_certificate((tmp_path / "ca.pem").read_bytes())
    cert = x509.load_pem_x509_certificate((tmp_path / "obs1.pem").read_bytes())
    assert cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == "obs1"
    cert.verify_directly_issued_by(ca)
    assert stat.S_IMODE((tmp_path / "obs1.key").stat().st_mode) == 0o600
    assert stat.S_IMODE((tmp_path / "ca.key").stat().st_mode) == 0o600
    # a later robot gets a certificate of the same CA; the CA is kept
    before = (tmp_path / "ca.pem").read_bytes()
    make_certs(tmp_path, ["obs2"])
    assert (tmp_path / "ca.pem").read_bytes() == before
    x509.load_pem_x509_certificate((tmp_path / "obs2.pem").read_bytes()).verify_directly_issued_by(
        ca
    )
    assert missing_certs(tmp_path, ["obs1", "obs2", "obs3"]) == ["obs3"]
    (tmp_path / "obs2.key").unlink()
    assert missing_certs(tmp_path, ["obs1", "obs2", "obs3"]) == ["obs3", "obs2"]
    other = tmp_path / "other"
    other.mkdir()
    assert missing_certs(other, ["obs1"]) == ["ca", "obs1"]  # no CA at all


def test_a_process_without_its_key_pair_is_refused_in_one_line(certs, tmp_path):
    with pytest.raises(InputError, match="not in the team"):
        Security(certs, "obs9", TEAM).check()
    partial = tmp_path / "partial"
    make_certs(partial, ["obs1"])
    (partial / "obs1.key").unlink()
    with pytest.raises(InputError, match=r"no obs1\.key"):
        Security(partial, "obs1", TEAM).check()
    file = tmp_path / "security.json"
    file.write_text("{not json")
    with pytest.raises(InputError, match="not a security file"):
        Security.load(file, "obs1")


def test_only_the_coordinator_commands_and_only_each_agent_reports(certs):
    namespace = f"sec-{uuid.uuid4().hex[:8]}"
    with member(certs, "obs1", namespace) as agent:
        hub = agent.endpoints()
        commands, reports = Inbox(), Inbox()
        agent.subscribe("robot/*/cmd", Command, commands)
        agent.subscribe("robot/*/report", Report, reports)
        with (
            member(certs, "coordinator", namespace, hub) as coordinator,
            member(certs, "obs2", namespace, hub) as impostor,
        ):
            deadline = time.monotonic() + WAIT
            step = 0
            while time.monotonic() < deadline and not (
                commands.wait(lambda got: any(m.step >= 1000 for _, m in got), 0.1)
                and reports.wait(lambda got: got, 0.1)
            ):
                step += 1
                impostor.publish("robot/obs1/cmd", command(step))  # an agent's command
                impostor.publish("robot/obs1/report", report("obs1", step))  # another's report
                impostor.publish("robot/obs2/report", report("obs2", step))  # its own: heard
                coordinator.publish("robot/obs1/cmd", command(1000 + step))
            assert step > 0
            time.sleep(0.3)  # anything the impostor sent last is in by now
    assert commands.items and reports.items  # the rightful messages crossed …
    assert all(m.step >= 1000 for _, m in commands.items)  # … and only they did
    assert {key.rsplit("/", 2)[1] for key, _ in reports.items} == {"obs2"}


@pytest.mark.parametrize("intruder", ["plain tcp", "another CA", "not in the team"])
def test_a_session_without_the_teams_credentials_neither_reads_nor_publishes(
    certs, foreign, intruder
):
    namespace = f"sec-{uuid.uuid4().hex[:8]}"
    with member(certs, "coordinator", namespace) as coordinator:
        hub = coordinator.endpoints()
        heard, overheard, spoken = Inbox(), Inbox(), Inbox()
        coordinator.subscribe("robot/*/report", Report, spoken)
        if intruder == "plain tcp":
            outsider = Bus(namespace, connect=[e.replace("tls/", "tcp/") for e in hub])
        elif intruder == "another CA":
            outsider = member(certs, "coordinator", namespace, hub, folder=foreign)
        else:
            outsider = Bus(namespace, connect=hub, security=Security(certs, "stranger", TEAM))
        with outsider, member(certs, "obs1", namespace, hub) as agent:
            outsider.subscribe("robot/*/cmd", Command, overheard)
            agent.subscribe("robot/*/cmd", Command, heard)
            deadline = time.monotonic() + 3.0  # the member hears within this: control below
            while time.monotonic() < deadline:
                coordinator.publish("robot/obs1/cmd", command(1))
                outsider.publish("robot/obs1/report", report("obs1", 1))
                if heard.wait(lambda got: len(got) >= 20, 0.05):
                    break
        assert len(heard.items) >= 20  # the team member heard the coordinator …
        assert overheard.items == []  # … the intruder heard nothing
        assert spoken.items == []  # and nobody heard the intruder


def test_an_agent_cannot_fake_the_coordinators_liveliness(certs):
    namespace = f"sec-{uuid.uuid4().hex[:8]}"
    seen = Inbox()
    with member(certs, "world", namespace) as world:
        world.watch_alive(seen)
        hub = world.endpoints()
        with member(certs, "obs1", namespace, hub) as agent:
            agent.token("coordinator")  # a lie
            agent.token("obs1")
            assert seen.wait(lambda got: ("obs1", True) in got)
            time.sleep(0.3)
        assert ("coordinator", True) not in seen.items


@pytest.mark.parametrize("coordination", ["coordinator", "auction"])
def test_the_mission_over_tls_reaches_the_goal_as_over_tcp(tmp_path, coordination):
    """Under the rules, whoever plans: the coordinator, or the agents (who then also command
    their own robots and announce the map, the plan and the mission)."""
    out = tmp_path / "tls.json"
    done = launch(
        "launch/navlab-paper.toml",
        *("--world", "grid", "--speed", "300", "--tls", "--json", str(out)),
        *("--coordination", coordination),
    )
    assert done.returncode == 0, done.stdout[-3000:]
    assert "endpoint tls/127.0.0.1:" in done.stdout
    over_tls = json.loads(out.read_text())
    config = load(ROOT / "launch" / "navlab-paper.toml")
    scenario = Scenario(
        config.truth(),
        tuple(r.start for r in config.observers),
        config.actor_robot.start,
        config.goal,
    )
    alone = run_json(run(scenario, config.policy, max_steps=config.max_steps), True)
    assert over_tls["status"] == "reached"
    assert over_tls["steps"] == alone["steps"]  # every robot's cell at every step


def test_certs_for_a_launch_file_serve_its_mission_and_a_missing_one_is_one_line(tmp_path):
    folder = tmp_path / "team"
    made = subprocess.run(
        [
            sys.executable,
            "-m",
            "seeingeye",
            "certs",
            str(folder),
            "--launch",
            "launch/navlab-paper.toml",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert made.returncode == 0, made.stderr
    assert "certificates for launcher, world, coordinator, router, recorder, obs1" in made.stdout
    text = shipped("navlab-paper.toml")
    mission = tmp_path / "mission.toml"
    mission.write_text(text + f'\n[security]\ncerts = "{folder}"\n')
    (folder / "obs3.pem").unlink()
    refused = launch(str(mission), "--world", "grid")
    assert refused.returncode == 2
    assert refused.stderr.strip().count("\n") == 0  # one line, before anything started
    assert "has no key pair for obs3" in refused.stderr and "started" not in refused.stdout
    subprocess.run(
        [sys.executable, "-m", "seeingeye", "certs", str(folder), "--names", "obs3"],
        check=True,
        capture_output=True,
        cwd=ROOT,
        timeout=60,
    )
    done = launch(str(mission), "--world", "grid", "--speed", "300")
    assert done.returncode == 0, done.stdout[-3000:]
    assert "mission reached: 85 steps" in done.stdout


@pytest.mark.parametrize(
    "table, message",
    [
        ("[security]\ntls = 1\n", "tls and acl must be true or false"),
        ("[security]\nkey = 2\n", "[security] may hold tls, certs and acl"),
        ('[security]\ncerts = "nowhere"\n', "is no folder"),
        ('[router]\nendpoint = "10.0.0.1"\n', "endpoint must be like tcp/10.0.0.1:7447"),
    ],
)
def test_a_bad_security_or_router_table_is_refused(tmp_path, table, message):
    text = shipped("navlab-paper.toml")
    mission = tmp_path / "mission.toml"
    mission.write_text(text + "\n" + table)
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace(".", r"\.")):
        load(mission)


def test_every_topic_has_an_owner_and_the_rules_give_it_to_that_owner_alone():
    from base.messages import TOPICS
    from base.security import SERVICES, owned

    roles = {*SERVICES.values(), "agent"} - {"router"}
    for topic in TOPICS:
        assert topic.says in roles | {"everyone"}, topic
        assert topic.traffic in ("put", "query", "token"), topic
        mine = (
            topic.key,
            topic.key.replace("robot/*/", "robot/{me}/"),
            topic.key.replace("*", "{me}"),
        )
        owners = sorted(r for r in roles if any(k in mine for k in owned(r, topic.traffic)))
        assert owners == (sorted(roles) if topic.says == "everyone" else [topic.says]), topic.key


def test_lifetimes_a_kept_ca_bounds_its_certificates_and_expired_ones_are_refused(tmp_path):
    from base.security import expiry

    team = tmp_path / "team"
    make_certs(team, ["obs1"], days=3)
    make_certs(team, ["obs2"], days=365)  # a robot added later: not past the CA's own expiry
    assert expiry(team / "obs2.pem") == expiry(team / "ca.pem")
    make_certs(team, ["obs3"], days=1)  # shorter than the CA: as asked
    assert expiry(team / "obs3.pem") < expiry(team / "ca.pem")
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "certs", str(team), "--names", "obs4"],
        capture_output=True,
        text=True,
    )
    assert "cut to the kept CA's expiry" in done.stdout, done.stdout + done.stderr

    old = tmp_path / "old"
    make_certs(old, ["obs1"], days=0)  # a team whose time is up
    with pytest.raises(InputError, match=r"the team's CA expired on .*empty folder"):
        make_certs(old, ["obs2"])
    with pytest.raises(InputError, match=r"ca\.pem expired on .* UTC: make new ones"):
        Security(old, "obs1", ["obs1"]).check()
    fresh = tmp_path / "fresh"
    make_certs(fresh, ["obs1"], days=1)
    (fresh / "obs1.pem").write_bytes((old / "obs1.pem").read_bytes())
    with pytest.raises(InputError, match=r"obs1\.pem expired on"):
        Security(fresh, "obs1", ["obs1"]).check()
