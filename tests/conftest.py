"""Shared test helpers: small maps from text, the repository's map folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from base.mapfile import parse_map

ROOT = Path(__file__).resolve().parent.parent
MAPS = ROOT / "maps"
LAUNCH = ROOT / "launch"
SPEED = "300"  # 6 s steps in 20 ms of wall time
# the distributed machinery, fast: cell hops instead of physics
FAST = ("--world", "grid", "--speed", SPEED)


def launch(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """`seeingeye launch ARGS` to its end, output captured."""
    return subprocess.run(
        [sys.executable, "-m", "seeingeye", "launch", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
    )


def shipped(name: str) -> str:
    """A shipped launch file's text, ready to be changed and written anywhere."""
    from base.launchfile import relocated

    return relocated(ROOT / "launch" / name)


class MapRows:
    """The known map rebuilt by hand from the `map` stream, as a user's own tool would read it
    (not base.mapstream): a keyframe's states row by row, then each delta's cells written in.
    `take` accepts the JSON copy's dicts or decoded messages; None until the first keyframe."""

    def __init__(self) -> None:
        self.cells: list[str] | None = None

    def take(self, message: object) -> list[str] | None:
        m = message if isinstance(message, dict) else vars(message)
        if m["keyframe"]:
            self.cells = list(m["states"])
        elif self.cells is not None:
            for index, char in zip(m["cells"], m["states"], strict=True):
                self.cells[index] = char
        if self.cells is None:
            return None
        cols = m["cols"]
        return ["".join(self.cells[r * cols : (r + 1) * cols]) for r in range(m["rows"])]


def frontier_by_hand(rows: list[str]) -> set[tuple[int, int]]:
    """F from map rows, written out (not base.grid): the free cells ('.') with an unknown
    cell ('?') among their eight neighbours."""
    height, width = len(rows), len(rows[0])
    return {
        (k, j)
        for k in range(height)
        for j in range(width)
        if rows[k][j] == "."
        and any(
            rows[a][b] == "?"
            for a in range(max(k - 1, 0), min(k + 2, height))
            for b in range(max(j - 1, 0), min(j + 2, width))
        )
    }


def grid(text: str) -> np.ndarray:
    """A map from an indented block of map-file text."""
    lines = [line.strip() for line in text.strip().splitlines()]
    return parse_map("\n".join(lines), "<test>")


def tours_text() -> str:
    """`navlab.toml` without its actor and goal: CP explores by coverage tours (the
    shipped launch files all have an actor)."""
    text = shipped("navlab.toml")
    for line in ("goal = [9, 15]\n", 'actor = "OA"\n'):
        assert line in text
        text = text.replace(line, "")
    actor = text.index('[[robot]]\nid = "actor"')
    assert "[[robot]]" not in text[actor + 1 :]
    return text[:actor]


@pytest.fixture(scope="session")
def tours_recording(tmp_path_factory) -> Path:
    """A tours mission (CP, no actor; grid motion, fast), recorded once."""
    folder = tmp_path_factory.mktemp("tours")
    (folder / "tours.toml").write_text(tours_text())
    out = folder / "run.mcap"
    done = launch(str(folder / "tours.toml"), *FAST, "--record", str(out))
    assert done.returncode == 0 and "mission explored" in done.stdout, done.stdout[-2000:]
    return out


@pytest.fixture
def navlab() -> np.ndarray:
    from base.mapfile import read_map

    return read_map(MAPS / "navlab.txt")


@pytest.fixture(scope="session")
def navlab_recording(tmp_path_factory) -> Path:
    """The navlab mission (grid motion, fast) recorded once for every test that reads a
    recording; the run's JSON beside it (`run.json`)."""
    out = tmp_path_factory.mktemp("recording") / "run.mcap"
    run = str(out.with_name("run.json"))
    done = launch(str(LAUNCH / "navlab-paper.toml"), *FAST, "--record", str(out), "--json", run)
    assert done.returncode == 0, done.stdout[-2000:]
    return out


@pytest.fixture(scope="session")
def camera_mission(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    """The navlab mission with the lab loop closed (the rendered camera, physics), to a
    nearer goal (⟨5, 17⟩: about 40 steps, half the shipped mission's), the camera blind for
    three steps from step 10, recorded: the slowest mission of the suite, run once for the
    tests of the loop, of a blind camera and of the camera's views."""
    out = tmp_path_factory.mktemp("camera") / "camera.mcap"
    text = shipped("navlab-camera.toml").replace("goal = [9, 15]", "goal = [5, 17]")
    assert "goal = [5, 17]" in text
    text += "\n[[fault]]\nat_step = 10\nblind = 3\n"
    path = out.with_suffix(".toml")
    path.write_text(text)
    done = launch(str(path), "--record", str(out), timeout=400)
    return done, out


#: the test modules whose tests start processes (missions, routers, node, the installer) or
#: sessions; `make check` runs the others (`-m "not processes"`), `make test` all
PROCESSES = {
    "test_access", "test_app_ws", "test_auction", "test_bus", "test_camera", "test_cli",
    "test_deploy", "test_flood", "test_full_disk", "test_hosts", "test_install", "test_lab",
    "test_live", "test_mapserver", "test_picture", "test_plugins", "test_processes", "test_radio",
    "test_record_history", "test_replay", "test_restart", "test_ros2_bag", "test_ros2_bridge",
    "test_router", "test_safety", "test_security", "test_stopping", "test_views", "test_link",
    "test_calibration", "test_lens", "test_arenas",
}  # fmt: skip
#: fixtures that launch a mission
MISSIONS = {"navlab_recording", "tours_recording", "camera_mission"}


def pytest_collection_modifyitems(items) -> None:
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        if module in PROCESSES or MISSIONS & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.processes)
