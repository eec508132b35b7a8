"""The launch file's keys are written once (`base/launchkeys.py`): the loader takes those and
no other, `launch --keys` prints them, and the README's table and the loader's docstring say
the same."""

from __future__ import annotations

import re
import subprocess
import sys

from conftest import ROOT

from base import launchfile, launchkeys


def test_the_loader_takes_the_tables_keys_and_no_other():
    assert launchkeys.names() == launchfile._TOP


def test_the_readme_shows_the_table():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert launchkeys.table() in readme


def test_the_loaders_docstring_shows_every_key():
    doc = launchfile.__doc__ or ""
    shown = set(re.findall(r"^\s*\[*\[?([a-z_0-9]+)\]?\]*(?:\s*=|\s*#|\s*$)", doc, re.M))
    assert launchkeys.names() - shown == set()


def test_launch_keys_prints_the_table():
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", "launch", "--keys"],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0 and done.stdout.strip() == launchkeys.table()
