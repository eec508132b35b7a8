"""Where the project's own files are: its maps and launch files, in the checkout this code runs
from (or an editable install of it) or, installed from a wheel, under `<prefix>/share/seeingeye`.

A map or launch file named on the command line is the user's own when it exists; otherwise a
shipped one of that name (`navlab.toml`, `launch/navlab.toml`, `maps/office.txt`) is taken.
"""

import sys
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parent.parent
SHARED = Path(sys.prefix) / "share" / "seeingeye"


def _root(checkout: Path = CHECKOUT, shared: Path = SHARED) -> Path:
    return checkout if (checkout / "maps").is_dir() else shared


ROOT = _root()
MAPS = ROOT / "maps"
LAUNCH = ROOT / "launch"


def shipped(name: str, folder: Path) -> str:
    """`name` itself when it exists; else the file of that name in `folder` when there is one;
    else `name`, left for the reader to refuse."""
    if Path(name).exists():
        return name
    for candidate in (folder / name, folder / Path(name).name):
        if candidate.is_file():
            return str(candidate)
    return name


def launch_file(name: str) -> str:
    return shipped(name, LAUNCH)


def map_file(name: str) -> str:
    return shipped(name, MAPS)
