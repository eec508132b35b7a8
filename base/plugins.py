"""Where a plug-in is: "module:attribute", imported when first needed. The exploration
algorithms (`base.policy`) and the world kinds (`base.world_kinds`) are found this way, by their
rows or by such a place a launch file names."""

from __future__ import annotations

import importlib
import re

PLACE = re.compile(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*")


def is_place(text: str) -> bool:
    """Whether `text` has the form of a place, "module:attribute"."""
    return PLACE.fullmatch(text) is not None


def load(place: str, what: str) -> object:
    """The object at `place` ("module:attribute"), imported; ValueError naming `what` (an
    algorithm 'X', a world 'Y') and saying why there is none."""
    module, _, attribute = place.partition(":")
    try:
        return getattr(importlib.import_module(module), attribute)
    except ImportError as err:
        raise ValueError(f"{what}: cannot import {module}: {err}") from err
    except AttributeError:
        raise ValueError(f"{what}: {module} has no {attribute!r}") from None
