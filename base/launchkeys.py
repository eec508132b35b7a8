"""The launch file's keys: each one's meaning and default, written once. `seeingeye launch
--keys` prints them, and the README's table is this one (a test holds it so); the loader
(`base.launchfile`) refuses any key not here."""

from __future__ import annotations

from base.world_kinds import WORLDS

#: the world kinds, from their table
WORLD_MEANING = "; ".join(f'`"{k.name}"`: {k.meaning}' for k in WORLDS.values())

#: (key, meaning, default), as the README shows them
KEYS: list[tuple[str, str, str]] = [
    ("`name`", "the run's name", "the file's name without `.toml`"),
    (
        "`map`",
        (
            "the map file, relative to the launch file; ours (`.txt`) or a map_server `.yaml` "
            "([ros2](docs/ros2.md#the-maps-ros-users-have))"
        ),
        "required",
    ),
    ("`cell`", "a `.yaml` map: metres of it per cell of ours", "0.1"),
    (
        "`goal`",
        "the actor's goal `[k, j]`; an actor needs a goal and a goal an actor",
        "none: pure exploration",
    ),
    (
        "`algorithm`",
        (
            '`"C"`, `"NC"`, `"EB"` (the paper\'s), `"CP"` (ours), or a plug-in, '
            '`"module:attribute"` (an `Exploration` of `coordinator/algorithm.py`, importable by '
            "every process)"
        ),
        '`"C"`',
    ),
    ("`alpha`", "α, C's distance weight", "30.0"),
    ("`penalty`", "EB's potential added per visit", "1.0"),
    ("`actor`", '`"MA"`, `"NMA"` (the paper\'s) or `"OA"` (ours)', '`"MA"`'),
    (
        "`method`",
        "path planner: `scan`, `heap`, `bidir-scan`, `bidir-heap`, `astar`, `csgraph` or `auto`",
        '`"auto"`',
    ),
    ("`give_way`", "our give-way rule (above)", "true"),
    ("`escape`", "our escape rule (above)", "true"),
    ("`step_time`", "T, world seconds per step", "6.0"),
    ("`control_period`", "Tc, world seconds; at most T, and at most 0.5 s with physics", "0.2"),
    ("`speed`", "world time per wall time; with physics Tc / speed must be ≥ 4 ms", "30.0"),
    (
        "`history`",
        (
            "wall seconds of what it sent every publisher keeps, for a recorder that missed it "
            "([faults](docs/faults.md#a-recorder-that-stalls-or-dies)); 0: none"
        ),
        "15.0",
    ),
    ("`max_steps`", "the mission ends `max-steps` after this many steps", "1000"),
    ("`report_timeout`", "wall seconds a step waits for reports beyond 3 T of wall time", "2.0"),
    ("`world`", WORLD_MEANING, '`"physics"`'),
    (
        "`camera`",
        (
            '`"perfect"`: the world\'s poses; `"rendered"`: `camera_gps` on rendered frames; '
            '`"real"`: `camera_gps` on a real camera'
        ),
        '`"perfect"`',
    ),
    ("`pose_noise`", "metres, ± on each axis of a camera pose (and ± noise / 35 mm on θ)", "0.0"),
    ("`slip`", "the share of each wheel step lost", "0.0"),
    ("`speed_noise`", "relative σ of each wheel's speed", "0.0"),
    ("`port`", "the world's loopback port; a taken one is refused", "0: a free one"),
    ("`coordination`", '`"coordinator"` or `"auction"`', '`"coordinator"`'),
    (
        "`auction_faults`",
        "for tests: the share of auction states each peer drops, and repeats late",
        "0.0",
    ),
    (
        "`[[robot]]`",
        (
            '`id`, `role` (`"observer"` or `"actor"`, at most one actor), `start` `[k, j]`; '
            "optional `port` (a real e-puck's device, [lab](docs/lab.md)) and `host`"
        ),
        "—",
    ),
    (
        "`[[fault]]`",
        (
            "`at_step` with `kill` (a robot or one of the mission's own processes), `trap` (a "
            "robot), `blind = N`, or `cut` (a robot's serial link) and `seconds` "
            "([faults](docs/faults.md))"
        ),
        "none",
    ),
    (
        "`[coordinator]`, `[recorder]`, `[agent]`",
        (
            "`restart`: start it again when it dies (`[agent]`: an auction observer's, which "
            "comes back in) ([faults](docs/faults.md))"
        ),
        "`restart = true`",
    ),
    (
        "`[[host]]`",
        (
            "`name`, `address`, `run` (a command prefix), `runs` "
            "([faults](docs/faults.md#several-hosts))"
        ),
        "none: all here",
    ),
    (
        "`[security]`",
        "`tls`, `certs`, `acl` ([security](docs/security.md))",
        "none: plain TCP; in the table, `tls` and `acl` are true unless set",
    ),
    (
        "`[router]`",
        (
            "`endpoint` of a running router (or a list of them); `count`: how many the launcher "
            "starts (an empty table: one) ([faults](docs/faults.md#a-router-that-dies))"
        ),
        "none: no router",
    ),
    (
        "`[link]`",
        (
            "the virtual e-pucks' serial links' faults: `latency`, `jitter`, `loss`, "
            "`corruption`, `outage`, `outage_every` "
            "([faults](docs/faults.md#links-as-lossy-as-real-bluetooth))"
        ),
        "none: a perfect wire; an empty table: a loaded piconet's",
    ),
    (
        "`[ros2]`",
        (
            "the live bridge to ROS 2: `connect` (rmw_zenoh's router), `domain` "
            "([ros2](docs/ros2.md#the-live-bridge))"
        ),
        "none: no bridge; in the table `tcp/127.0.0.1:7447` and 0",
    ),
    (
        "`[camera_gps]`",
        (
            "`source`, `height`, `nadir`, `points`, `lens_matrix` and `distortion` "
            "([camera](docs/camera.md#calibration))"
        ),
        (
            "`height` 2.5 m, `nadir` the floor's centre, no `points`: the ideal pinhole; no lens: "
            "no distortion"
        ),
    ),
]


def table() -> str:
    """The keys as a Markdown table."""
    lines = ["| key | meaning | default |", "|---|---|---|"]
    lines += [f"| {key} | {meaning} | {default} |" for key, meaning, default in KEYS]
    return "\n".join(lines)


def names() -> set[str]:
    """Every top-level key and table the table names (`[[robot]]` → robot …)."""
    out = set()
    for key, _, _ in KEYS:
        for part in key.split(", "):
            out.add(part.strip("`[]"))
    return out
