"""Shared test helpers: small maps from text, the repository's map folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seeingeye.mapfile import parse_map

ROOT = Path(__file__).resolve().parent.parent
MAPS = ROOT / "maps"


def grid(text: str) -> np.ndarray:
    """A map from an indented block of map-file text."""
    lines = [line.strip() for line in text.strip().splitlines()]
    return parse_map("\n".join(lines), "<test>")


@pytest.fixture
def navlab() -> np.ndarray:
    from seeingeye.mapfile import read_map

    return read_map(MAPS / "navlab.txt")
