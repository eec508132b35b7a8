"""What a recording says about the run that made it: the project's version and commit, the
launch file, the map, the policy and the team — a metadata record and attached files."""

from __future__ import annotations

import contextlib
import json
import subprocess
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

from base.launchfile import LaunchConfig
from seeingeye.paths import ROOT


def version() -> str:
    try:
        return metadata.version("seeingeye")
    except metadata.PackageNotFoundError:  # run from a checkout that was never installed
        return "unknown"


def git_commit(folder: Path = ROOT) -> str:
    """The checkout's commit (with `+changes` when the tree differs), or "" outside git."""
    try:
        head = subprocess.run(
            ["git", "-C", str(folder), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        if head.returncode != 0:
            return ""
        dirty = subprocess.run(
            ["git", "-C", str(folder), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return head.stdout.strip() + ("+changes" if dirty.stdout.strip() else "")


def run_metadata(config: LaunchConfig, launch_file: str, namespace: str) -> dict[str, str]:
    """The `seeingeye` metadata record: string keys and values, as MCAP wants them."""
    policy = asdict(config.policy)
    return {
        "version": version(),
        "git_commit": git_commit() or "unknown",
        "launch_file": launch_file,
        "launch_name": config.name,
        "map": config.map,
        "goal": "" if config.goal is None else f"{config.goal[0] + 1},{config.goal[1] + 1}",
        "algorithm": config.policy.algorithm,
        "actor_policy": config.policy.actor,
        "policy": json.dumps(policy, sort_keys=True),
        "coordination": config.coordination,
        "world": config.world,
        "camera": config.camera,
        "speed": f"{config.speed:g}",
        "step_time": f"{config.step_time:g}",
        "max_steps": str(config.max_steps),
        "robots": ",".join(f"{r.id}:{r.role}" for r in config.robots),
        "namespace": namespace,
        # a launch file names no seed: the world's and the rendered camera's noise come from
        # seed 0 in every run (sim/physics_world.py, sim/camera.py)
        "seed": "0",
    }


def attachments(config: LaunchConfig, launch_file: str) -> list[tuple[str, str, bytes]]:
    """(name, media type, bytes) of the files a viewer may want beside the messages."""
    out = []
    for path, media in ((launch_file, "application/toml"), (config.map, "text/plain")):
        if path:
            with contextlib.suppress(OSError):  # the recording matters more than these
                out.append((Path(path).name, media, Path(path).read_bytes()))
    checked = json.dumps(asdict(config), indent=1).encode()
    out.append(("run.json", "application/json", checked))
    return out
