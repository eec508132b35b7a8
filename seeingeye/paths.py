"""Where the project's own files are: the checkout (or editable install) this code runs from,
its maps and its launch files."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAPS = ROOT / "maps"
LAUNCH = ROOT / "launch"
