"""Installed from a wheel, away from the checkout, the command finds its maps and launch files
and runs a whole mission: what a user who pip-installs the project gets."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile

from conftest import FAST, ROOT

from seeingeye.paths import shipped

PIP = (sys.executable, "-m", "pip")


def test_a_name_is_the_users_file_first_then_a_shipped_one(tmp_path, monkeypatch):
    shelf = tmp_path / "share"
    shelf.mkdir()
    (shelf / "navlab.toml").write_text("shipped")
    monkeypatch.chdir(tmp_path)
    assert shipped("navlab.toml", shelf) == str(shelf / "navlab.toml")
    assert shipped("launch/navlab.toml", shelf) == str(shelf / "navlab.toml")
    (tmp_path / "navlab.toml").write_text("mine")
    assert shipped("navlab.toml", shelf) == "navlab.toml"  # the user's own, in the folder
    assert shipped("nowhere.toml", shelf) == "nowhere.toml"  # left for the reader to refuse


def test_the_installed_wheel_runs_a_mission_from_any_folder(tmp_path):
    built = subprocess.run(
        [
            *PIP,
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            str(ROOT),
            "-w",
            str(tmp_path / "wheel"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert built.returncode == 0, built.stderr[-2000:]
    (wheel,) = (tmp_path / "wheel").glob("seeingeye-*.whl")
    shipped_files = {n for n in zipfile.ZipFile(wheel).namelist() if "/data/share/" in n}
    assert any(n.endswith("share/seeingeye/maps/navlab.txt") for n in shipped_files)
    assert any(n.endswith("share/seeingeye/launch/navlab.toml") for n in shipped_files)

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    installed = subprocess.run(
        [
            *PIP,
            "--python",
            str(venv / "bin" / "python"),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert installed.returncode == 0, installed.stderr[-2000:]
    # the dependencies from our own environment, but not our editable checkout: a path on
    # PYTHONPATH is searched without its .pth files, where the editable finder hides
    env = {**os.environ, "PYTHONPATH": sysconfig.get_paths()["purelib"]}
    folder = tmp_path / "elsewhere"
    folder.mkdir()
    where = subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import seeingeye.paths as p; print(p.ROOT)"],
        capture_output=True,
        text=True,
        cwd=folder,
        env=env,
    )
    assert where.stdout.strip() == str(venv / "share" / "seeingeye"), where.stderr
    run = subprocess.run(
        [
            str(venv / "bin" / "seeingeye"),
            "launch",
            "navlab.toml",
            *FAST,
            "--json",
            "run.json",
        ],
        capture_output=True,
        text=True,
        cwd=folder,
        env=env,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert json.loads((folder / "run.json").read_text())["status"] == "reached"
