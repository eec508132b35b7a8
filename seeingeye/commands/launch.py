"""`seeingeye launch FILE`: start every process of a mission, show them, stop them all.

It checks the launch file (one line and status 2 for a mistake, before anything starts),
starts the world, one agent per robot and the coordinator, prints each one's name and PID,
prefixes their output, shows the mission's progress, carries out the scripted faults, and on
the mission's end, Ctrl-C or SIGTERM stops every process it started. Its status is the
coordinator's: 0 when the mission succeeded.
"""

from __future__ import annotations

import argparse
import json
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from base.bus import NAMESPACE, Bus, tls_endpoints
from base.errors import DISK_FULL, InputError
from base.launchfile import (
    ROS2_ROUTER,
    LaunchConfig,
    Robot,
    check_clock,
    describe,
    load,
    ros2_endpoint,
)
from base.messages import Mission, Unattended
from base.security import Security, make_certs, missing_certs, router_names, team_names
from base.stopping import leave_on
from coordinator.mission import SUCCESS
from seeingeye.brakes import Brakes, wheels_of

STOP_GRACE = 5.0
MAX_RESTARTS = 10  # a process that keeps dying is a bug, not bad luck
#: the mission's own processes the launcher watches (besides the coordinator and the agents)
SERVICES = ("world", "recorder", "camera", "router", "bridge")


def service(name: str) -> str:
    """A process's kind: `router2` … are routers."""
    return "router" if name.startswith("router") else name


DIED = 3  # the exit status when a process the mission needs died: not the mission's own failure
#: a process's line saying a member's malformed messages pile up (base.bus)
NOISE = re.compile(r"noise: (\d+) messages dropped on (\S+) from (\S+) so far")
STANDBY = "standby"  # `seeingeye.standby`: imported, waiting to become a restarted process
SPARE_AFTER = 3.0  # seconds after a standby took over before the next one starts (CPU for it)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def port_is_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


_OUT = threading.Lock()


def say(text: str = "", end: str = "\n") -> None:
    """Write one whole line (the relay threads' and ours): a line never lands inside another."""
    with _OUT:
        sys.stdout.write(text + end)
        sys.stdout.flush()


class Process:
    """A child process whose output lines are printed with its name in front; `output`, the
    file it writes that the launcher reads or moves on (the recorder's MCAP file, the
    coordinator's checkpoint), named in its argv after `--out` or `--checkpoint`; `on_exit`,
    called (from the thread that relays its output) as soon as it has ended."""

    def __init__(
        self, name: str, argv: list[str], output: Path | None = None, *, standby: bool = False
    ) -> None:
        self.name = name
        self.argv = argv
        self.output = output
        self.on_exit: Callable[[Process], None] | None = None
        self.on_line: Callable[[str, str], None] | None = None  # each line it says
        self.popen = subprocess.Popen(
            argv,
            stdin=subprocess.PIPE if standby else None,  # a standby waits for its go there
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,  # Ctrl-C in the terminal reaches the launcher only
        )
        self.pump = threading.Thread(target=self._relay, daemon=True)
        self.pump.start()

    def _relay(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            say(f"[{self.name}] {line.rstrip()}")
            if self.on_line is not None:
                self.on_line(self.name, line)
        self.popen.wait()  # its output ends when it does
        if self.on_exit is not None:
            self.on_exit(self)

    def become(self, name: str, argv: list[str], output: Path | None) -> bool:
        """A standby made the process `argv` would start; False if it cannot be (it died, or
        it runs elsewhere: another host's prefix)."""
        head = self.argv[: self.argv.index("-m") + 1]
        if argv[: len(head)] != head or self.popen.poll() is not None:
            return False
        try:
            assert self.popen.stdin is not None
            self.popen.stdin.write(json.dumps(argv[len(head) :]) + "\n")
            self.popen.stdin.flush()
        except (OSError, ValueError):
            return False
        self.name, self.argv, self.output = name, argv, output
        return True

    def kill(self) -> None:
        if self.popen.poll() is None:
            self.popen.kill()

    def stop(self) -> None:
        if self.popen.poll() is None:
            self.popen.terminate()


def _writable(path: str, what: str) -> None:
    """Refuse, before anything starts, an output file that could not be written at the end."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.touch()
    except OSError as err:
        raise InputError(f"{path}: cannot write the {what}: {err.strerror or err}") from err


def configured(args: argparse.Namespace) -> LaunchConfig:
    """The launch file with the command line's overrides, checked."""
    config = load(args.file)
    if args.speed is not None:
        config = replace(config, speed=args.speed)
    if args.world is not None:
        config = replace(config, world=args.world)
    if args.coordination is not None:
        config = replace(config, coordination=args.coordination)
    check_clock(config, args.file)
    if args.record or args.live:
        config = replace(config, recorded=True)
    if args.tls:
        config = replace(config, tls=True)
    if args.ros2 is not None:  # --ros2 alone: the launch file's router, or rmw_zenoh's default
        endpoint = config.ros2 or ROS2_ROUTER
        if args.ros2 != "launch-file":
            endpoint = ros2_endpoint("--ros2", args.ros2)
        config = replace(config, ros2=endpoint)
    return config


def preflight(args: argparse.Namespace, config: LaunchConfig) -> tuple[str, str, list[str]]:
    """Everything that could fail before a process starts, refused in one line: the run's
    namespace, where its processes meet, and the team's names."""
    namespace = args.namespace or f"seeingeye-{uuid.uuid4().hex[:8]}"
    if not NAMESPACE.fullmatch(namespace):
        raise InputError(
            f"--namespace {namespace!r}: use letters, digits, _ and -, parts joined by /"
        )
    if args.record:
        _writable(args.record, "recording")
    if args.json:
        _writable(args.json, "run's JSON")
    if args.live and not port_is_free(args.live_port):
        raise InputError(f"--live: port {args.live_port} is already taken on 127.0.0.1")
    port = config.port or free_port()
    if config.port and not port_is_free(port):
        raise InputError(f"{args.file}: port {port} is already taken on 127.0.0.1")
    world_host = config.host_of("world")
    here = world_host.address if world_host else "127.0.0.1"
    # peers meet at the world's listener, or at routers: started here, or already running
    endpoints = config.router_endpoints or [f"tcp/{here}:{port}"]
    if config.router == "start":
        endpoints += [f"tcp/{here}:{free_port()}" for _ in range(config.routers - 1)]
    endpoint = ",".join(endpoints)
    names = team_names(
        [r.id for r in config.robots],
        camera=config.camera != "perfect",
        recorder=True,
        routers=config.routers,
        bridge=bool(config.ros2),
    )
    if config.certs and (missing := missing_certs(Path(config.certs), names)):
        raise InputError(
            f"{args.file}: [security] certs {config.certs} has no key pair for "
            f"{', '.join(missing)} (make them: seeingeye certs {config.certs} --launch {args.file})"
        )
    return namespace, endpoint, names


@dataclass
class Commands:
    """The command line of each process of a run: how it is started on its host, the
    options every process shares, and its own."""

    config: LaunchConfig
    args: argparse.Namespace
    folder: Path
    namespace: str
    endpoint: str
    secured: bool

    @property
    def security(self) -> list[str]:
        return ["--security", str(self.folder / "security.json")] if self.secured else []

    @property
    def shared(self) -> list[str]:
        """The bus options of every process: the run, its security, the router's clients."""
        client = ["--client"] if self.config.router else []  # all traffic through the router
        level = ["--log-level", self.args.log_level]
        run = ["--config", str(self.folder / "run.json"), "--namespace", self.namespace]
        return [*run, *self.security, *client, *level]

    def start(self, process: str, module: str) -> list[str]:
        """How to start `module` for `process` on its host."""
        host = self.config.host_of(process)
        return [*(host.run if host is not None else []), sys.executable, "-m", module]

    def listen(self, process: str) -> list[str]:
        host = self.config.host_of(process)
        return ["--listen", f"tcp/{host.address}:0"] if host is not None else []

    def router(self, index: int = 0) -> list[str]:
        """The `index`th router the launcher starts: it listens on its endpoint and links to
        the routers before it (each client knows them all)."""
        level = ["--log-level", self.args.log_level]
        endpoints = self.endpoint.split(",")
        meet = ["--listen", endpoints[index], "--namespace", self.namespace]
        links = [a for e in endpoints[:index] for a in ("--connect", e)]
        name = ["--name", router_names(index + 1)[-1]]
        argv = [*self.start("world", "seeingeye.router"), *meet, *links, *name]
        return [*argv, *level, *self.security]

    def world(self) -> list[str]:
        argv = [*self.start("world", "sim.world"), *self.shared, "--links", str(self.folder)]
        if self.config.router:  # the world is one peer among others
            return [
                *argv,
                *(self.listen("world") or ["--listen", "tcp/127.0.0.1:0"]),
                "--connect",
                self.endpoint,
            ]
        return [*argv, "--listen", self.endpoint]

    def camera(self) -> list[str]:
        argv = [*self.start("world", "camera_gps"), *self.shared, "--connect", self.endpoint]
        if self.config.camera == "rendered":  # the simulation's camera, plugged in by name
            argv += ["--frames", "sim.frames:rendered"]
        # its empty floor and tracks, for a camera started again mid-mission
        argv += ["--checkpoint", str(self.folder / "camera.checkpoint.json")]
        return [*argv, *self.listen("world")]

    def recorder(self, out: Path) -> list[str]:
        live = ["--live", str(self.args.live_port)] if self.args.live else []
        return [
            *self.start("recorder", "seeingeye.recorder"),
            *self.listen("recorder"),
            *self.shared,
            *("--connect", self.endpoint, "--out", str(out)),
            *("--launch-file", str(Path(self.args.file).resolve())),
            *live,
        ]

    def agent(self, robot: Robot) -> list[str]:
        port = self.config.ports(self.folder).get(robot.id)
        serial = ["--port", port] if port else []
        if self.config.coordination == "auction" and self.args.json:
            serial += ["--json", self.args.json]  # whichever peer speaks last writes it
        return [
            *self.start(robot.id, "agents"),
            *self.listen(robot.id),
            *("--id", robot.id, "--role", robot.role),
            *self.shared,
            *("--connect", self.endpoint),
            *serial,
        ]

    def bridge(self) -> list[str]:
        """The live bridge to ROS 2 (`seeingeye.ros2.bridge`), beside the world."""
        return [
            *self.start("world", "seeingeye.ros2.bridge"),
            *self.shared,
            *("--connect", self.endpoint),
            *("--ros2", self.config.ros2, "--domain", str(self.config.ros2_domain)),
            *self.listen("world"),
        ]

    def coordinator(self, checkpoint: Path) -> list[str]:
        extra = ["--json", self.args.json] if self.args.json else []
        return [
            *self.start("coordinator", "coordinator"),
            *self.shared,
            *("--connect", self.endpoint),
            *extra,
            *("--checkpoint", str(checkpoint)),
            *self.listen("coordinator"),
        ]


def launch(args: argparse.Namespace) -> int:
    if args.keys:  # the key table, as the README shows it
        from base.launchkeys import table

        say(table())
        return 0
    if args.file is None:
        raise InputError("launch: name a launch file (or --keys for the keys it may hold)")
    config = configured(args)
    namespace, endpoint, names = preflight(args, config)
    say(f"launch {describe(config)}")
    shown = ",".join(tls_endpoints(endpoint.split(","))) if config.tls else endpoint
    say(f"namespace {namespace} endpoint {shown}")

    # before the first child, so none is left behind; raised only where no lock is cut short
    leave_on(KeyboardInterrupt, (signal.SIGTERM, signal.SIGINT))
    procs: list[Process] = []
    with tempfile.TemporaryDirectory(prefix="seeingeye-") as tmp:
        folder = Path(tmp)
        try:
            config.write_json(folder / "run.json")
            security = secure(config, names, folder)
            argv = Commands(config, args, folder, namespace, endpoint, security is not None)
            if config.router == "start":
                for index, name in enumerate(router_names(config.routers)):
                    procs.append(Process(name, argv.router(index)))
            procs.append(Process("world", argv.world()))
            if config.camera != "perfect":
                procs.append(Process("camera", argv.camera()))
            if args.record or args.live:  # the live view is the recorder's, file or not
                out = Path(args.record or folder / "live.mcap")
                procs.append(Process("recorder", argv.recorder(out), out))
            if config.ros2:
                procs.append(Process("bridge", argv.bridge()))
            procs += [Process(robot.id, argv.agent(robot)) for robot in config.robots]
            coordinator = None
            if config.coordination == "coordinator":
                checkpoint = folder / "coordinator.checkpoint.json"
                coordinator = Process("coordinator", argv.coordinator(checkpoint), checkpoint)
                procs.append(coordinator)
            for p in procs:
                host = config.host_of(
                    "world" if service(p.name) in ("camera", "router", "bridge") else p.name
                )
                where = f" on {host.name} ({host.address})" if host is not None else ""
                say(f"started {p.name} pid {p.popen.pid}{where}")
            brakes = Brakes(wheels_of(config, folder), say)
            return supervise(config, namespace, endpoint, procs, coordinator, security, brakes)
        finally:
            shutdown(procs)


def supervise(
    config: LaunchConfig,
    namespace: str,
    endpoint: str,
    procs: list[Process],
    coordinator: Process | None,
    security: Security | None = None,
    brakes: Brakes | None = None,
) -> int:
    """Watch the mission to its end: the coordinator's exit, or in auction mode (no
    coordinator) the final mission state or the last agent's exit. A robot whose agent ends,
    or that the world says drives unattended, is stopped by `brakes` meanwhile."""
    import zenoh

    # the launcher runs on the world's host: it listens there, so every peer can reach it
    here = config.host_of("world")
    listen = f"tcp/{here.address}:0" if here is not None else "tcp/127.0.0.1:0"
    try:
        bus = Bus(
            namespace,
            listen=listen,
            connect=endpoint.split(","),
            security=security,
            client=bool(config.router),
        )
    except zenoh.ZError as err:  # a router that is not there
        say(f"launch: cannot join the bus at {endpoint}: {err}")
        return 1
    watch = Supervisor(config, procs, coordinator, brakes)
    with bus:
        bus.subscribe("mission", Mission, watch.on_mission)
        bus.subscribe("robot/*/unattended", Unattended, watch.on_unattended)
        if not watch.watch():
            return 1
    return watch.finish()


class Supervisor:
    """The launcher's watch over a running mission: its progress, the scripted kills, the
    restarts (the recorder into a new part, the coordinator from its checkpoint), its end."""

    def __init__(
        self,
        config: LaunchConfig,
        procs: list[Process],
        coordinator: Process | None,
        brakes: Brakes | None = None,
    ):
        self.config = config
        self.procs = procs
        self.coordinator = coordinator
        self.brakes = brakes or Brakes({}, say)
        self.agents = [p for p in procs if p.name in {r.id for r in config.robots}]
        self.pending = sorted((f for f in config.faults if f.kill), key=lambda f: f.at_step)
        self.armed: list[tuple[float, int, Process]] = []  # (when, step, victim) of kills under way
        self.last: list[Mission] = []
        self.got = threading.Event()
        self.restarts = 0
        self.shown = -1
        self.fatal = ""  # why the mission cannot go on, when a process it needs died
        self.disk_full = False  # the recorder stopped for a full disk (said once)
        # a `seeingeye.standby` on the world's host (`spare`)
        self.standby: Process | None = None
        self.spare_due = 0.0
        world = next((p for p in procs if p.name == "world"), None)
        self.standby_argv = None
        if world is not None:
            head = world.argv[: world.argv.index("-m") + 1]
            self.standby_argv = [*head, "seeingeye.standby"]
        for agent in self.agents:
            self.guard(agent)
        self.noisy: set[str] = set()  # members named as flooding
        for p in procs:
            p.on_line = self.on_line

    def on_line(self, name: str, line: str) -> None:
        """A process's line: a member whose messages it drops by the hundred is named, once."""
        noise = NOISE.search(line)
        if noise is None:
            return
        count, key, member = noise.groups()
        with _OUT:
            if member in self.noisy:
                return
            self.noisy.add(member)
        say(
            f"launch: {member} floods the bus: {name} dropped {count} of its messages on {key} "
            "(malformed), and drops what comes"
        )

    def guard(self, agent: Process) -> None:
        """`agent`'s robot stopped as soon as its process ends (while the mission runs)."""
        agent.on_exit = self.on_agent_exit
        if agent.popen.poll() is not None:  # it ended before it was guarded
            self.on_agent_exit(agent)

    def on_agent_exit(self, agent: Process) -> None:
        code = agent.popen.returncode
        if self.over() and code == 0:
            return  # it stopped its robot on its way out
        self.brakes.stop(agent.name, f"{agent.name}'s agent exited with status {code}", agent)

    def on_unattended(self, _key: str, report: Unattended) -> None:
        self.brakes.stop(
            report.robot,
            f"the world sees {report.robot} driving at ({report.left}, {report.right}) "
            f"steps/s with nothing on its link for {report.quiet:.2f} s",
        )

    def on_mission(self, _key: str, mission: Mission) -> None:
        self.last[:] = [mission]
        self.got.set()

    def over(self) -> bool:
        return bool(self.last) and self.last[0].status != "running"

    def revive(
        self, dead: Process, what: str, output: Path | None = None, *, warm: bool = True
    ) -> Process:
        """`dead` started again, from the standby if `warm` and one is ready; writing `output`
        instead of its own, when given."""
        self.restarts += 1
        dead.pump.join(timeout=1.0)
        argv = dead.argv
        if output is not None:
            argv = [str(output) if a == str(dead.output) else a for a in argv]
        spare, self.standby = self.standby, None
        if warm and spare is not None and spare.become(dead.name, argv, output or dead.output):
            self.procs.remove(spare)
            again, how = spare, ", from the standby"
            self.spare_due = time.monotonic() + SPARE_AFTER
        else:
            if spare is not None and spare.popen.poll() is None:
                self.standby = spare  # it runs on another host: it stays for one of there
            again, how = Process(dead.name, argv, output or dead.output), ""
        self.procs[self.procs.index(dead)] = again
        again.on_line = self.on_line
        say(
            f"restart: the {dead.name} exited with status {dead.popen.returncode}; started it "
            f"again, pid {again.popen.pid}{how}{what} ({self.restarts} of at most {MAX_RESTARTS})",
        )
        return again

    def running(self) -> bool:
        """Whether the mission goes on, after restarting what may be restarted: the recorder
        (into a new part), the camera and the router (as they were), the coordinator (from
        its checkpoint). A dead world ends it."""
        for process in list(self.procs):
            code = process.popen.poll()
            if code is None or self.over() or service(process.name) not in SERVICES:
                continue
            if process.name == "world":
                if code != 0:  # 0: it saw the end
                    self.fatal = f"the world exited with status {code}: the mission cannot go on"
                    return False
                continue
            if process.name == "recorder" and code == DISK_FULL:
                if not self.disk_full:  # its disk is full: a new part could not be written
                    self.disk_full = True
                    say(
                        f"launch: recording stopped: the recorder's disk is full; "
                        f"{process.output} holds what came before (the mission goes on)"
                    )
                continue
            if self.restarts >= MAX_RESTARTS:
                continue
            if process.name == "recorder" and self.config.restart_recorder:
                # a new part, beside the cut one: nothing already written is touched
                assert process.output is not None
                part = next_part(process.output)
                self.revive(process, f", recording into {part}", part)
            elif process.name == "camera":
                # not from the standby: a camera back within the step (0.5 s) let the robots
                # drive on mid-step, and obs2 hit something in 3 of 5 runs of the kill test; a new
                # process is back after the step, which the coordinator holds (the cause is not
                # found: see docs/faults.md)
                self.revive(process, "", warm=False)
            elif service(process.name) == "router" or process.name == "bridge":
                self.revive(process, "")
        self.spare()
        coordinator = self.coordinator
        if coordinator is None:
            self.rejoin()
            return not self.over() and any(a.popen.poll() is None for a in self.agents)
        if coordinator.popen.poll() is None:
            return True
        if not self.over() and (final := ended(coordinator)) is not None:
            self.last[:] = [final]  # it ended the mission, but its last words were lost
        if self.over() or not self.config.restart_coordinator or self.restarts >= MAX_RESTARTS:
            return False
        # it died mid-mission: a new one carries on from its checkpoint
        self.coordinator = self.revive(coordinator, "")
        return True

    def spare(self) -> None:
        """A standby ready for the next restart: from the start (its imports overlap the
        mission's own start), and `SPARE_AFTER` after the last one stood in (none when nothing
        may be restarted any more)."""
        if self.standby is not None and self.standby.popen.poll() is None:
            return
        if self.standby_argv is None:
            return
        if time.monotonic() < self.spare_due or self.over() or self.restarts >= MAX_RESTARTS:
            return
        self.standby = Process(STANDBY, self.standby_argv, standby=True)
        self.procs.append(self.standby)
        say(f"standby pid {self.standby.popen.pid}: ready for a restart")

    def rejoin(self) -> None:
        """Auction mode: an observer's agent that died mid-mission is started again with
        `--rejoin` (it comes back into the auction: `agents.peer`). The actor is not: the
        mission ends when it is lost."""
        observers = {r.id for r in self.config.observers}
        for agent in list(self.agents):
            code = agent.popen.poll()
            if code in (None, 0) or self.over() or agent.name not in observers:
                continue
            if not self.config.restart_agents or self.restarts >= MAX_RESTARTS:
                continue
            if "--rejoin" not in agent.argv:
                agent.argv = [*agent.argv, "--rejoin"]
            self.on_agent_exit(agent)  # its robot stopped before the port is handed on
            self.brakes.wait(agent.name)
            again = self.revive(agent, ", to rejoin the auction")
            self.agents[self.agents.index(agent)] = again
            self.guard(again)

    def fire(self) -> None:
        """The armed kills that are due."""
        while self.armed and time.monotonic() >= self.armed[0][0]:
            _, step, victim = self.armed.pop(0)
            say(f"fault: step {step}: SIGKILL {victim.name} (pid {victim.popen.pid})")
            victim.kill()

    def arm(self, mission: Mission) -> None:
        """The state after step N is announced right after step N + 1's commands went out: a
        kill of step N + 1 is armed to land halfway through it, with the robots moving."""
        while self.pending and mission.step + 1 >= self.pending[0].at_step:
            fault = self.pending.pop(0)
            due = time.monotonic() + self.config.wall_step / 2
            victim = next((p for p in self.procs if p.name == fault.kill), None)
            if victim is not None:  # a recorder only runs with --record
                self.armed.append((due, mission.step + 1, victim))

    def watch(self) -> bool:
        """Until the mission ends; False when it overran its time bound."""
        config = self.config
        deadline = (
            time.monotonic()
            + 60
            + config.max_steps * (4 * config.wall_step + config.report_timeout)
        )
        while self.running():
            if time.monotonic() > deadline:
                say("launch: the mission overran its time bound; stopping")
                return False
            soon = max(0.0, min(0.1, self.armed[0][0] - time.monotonic())) if self.armed else 0.1
            self.got.wait(soon)
            self.got.clear()
            self.fire()
            if not self.last:
                continue
            mission = self.last[0]
            self.arm(mission)
            if mission.step != self.shown and mission.status == "running":
                self.shown = mission.step
                progress(mission)
        return True

    def finish(self) -> int:
        """The exit status, once the processes that end the mission have; the result said."""
        if self.fatal:
            say(f"launch: {self.fatal}")
            return DIED
        mission = self.last[0] if self.last else None
        if self.coordinator is not None:
            code = self.coordinator.popen.wait()
        else:
            code = 0 if mission is not None and mission.status in SUCCESS else 1
            end = time.monotonic() + STOP_GRACE  # the agents stop their robots and leave
            for agent in self.agents:
                try:
                    agent.popen.wait(max(0.0, end - time.monotonic()))
                except subprocess.TimeoutExpired:
                    break
        if sys.stdout.isatty():
            say()
        if mission is not None and mission.status != "running":
            lost = ", ".join(mission.lost) or "none"
            say(
                f"mission {mission.status}: {mission.step} steps, actor moves (PA) "
                f"{mission.actor_moves}, η {mission.eta:.1f} %, robots lost: {lost}",
            )
        else:
            who = "coordinator" if self.coordinator is not None else "agents"
            say(f"mission ended without a result ({who} status {code})")
        return code


def secure(config: LaunchConfig, names: list[str], folder: Path) -> Security | None:
    """With TLS on, the run's security file in `folder` (and, without a certs folder of the
    launch file's, a fresh CA and key pairs for the run there too); the launcher's own view."""
    if not config.tls:
        return None
    certs = Path(config.certs) if config.certs else folder / "certs"
    if not config.certs:
        make_certs(certs, names, days=2, addresses=[h.address for h in config.hosts])
    security = Security(certs, "launcher", names, config.coordination, config.acl)
    security.to_json(folder / "security.json")
    return security


def ended(coordinator: Process) -> Mission | None:
    """The final state a coordinator wrote beside its checkpoint when the mission ended."""
    assert coordinator.output is not None
    final = Path(f"{coordinator.output}.final")
    try:
        return Mission(**json.loads(final.read_text(encoding="utf-8")))
    except (OSError, ValueError, TypeError):
        return None


def next_part(path: Path) -> Path:
    """Where a restarted recorder writes: run.mcap → run.part2.mcap → run.part3.mcap …"""
    stem = path.stem.split(".part")[0]
    n = 2
    while (candidate := path.with_name(f"{stem}.part{n}{path.suffix}")).exists():
        n += 1
    return candidate


def progress(mission: Mission) -> None:
    """The live progress line: rewritten in place on a terminal, every 10th step otherwise."""
    distance = (
        ""
        if mission.actor_distance < 0
        else (f", actor {mission.actor_distance} cells from the goal")
    )
    line = f"step {mission.step}: η {mission.eta:.1f} %{distance}"
    if sys.stdout.isatty():
        say(f"\r\033[K{line}", end="")
    elif mission.step % 10 == 0:
        say(line)


def shutdown(procs: list[Process]) -> None:
    """SIGTERM every child, then SIGKILL what is left after a grace period. The agents and the
    coordinator go first: an agent stops its robot on the way out, through the world's link,
    and the recorder keeps their last words; a router goes last."""
    last = [p for p in procs if p.name in ("world", "camera", "recorder", "bridge")]
    hub = [p for p in procs if service(p.name) == "router"]  # it carries the others' last words
    end = time.monotonic() + STOP_GRACE
    for group in ([p for p in procs if p not in last + hub], last, hub):
        for p in group:
            p.stop()
        for p in group:
            try:
                p.popen.wait(max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                try:
                    p.popen.wait(STOP_GRACE)
                except subprocess.TimeoutExpired:  # stuck in the kernel: say so, go on
                    say(f"launch: {p.name} (pid {p.popen.pid}) outlived SIGKILL")
    for p in procs:
        p.pump.join(timeout=1.0)
