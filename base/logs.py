"""Every process's log lines in one shape — time, level, process, message — and the
`--log-level` option that sets how much of it shows. Loggers live under one name,
`seeingeye.<part>`, so a process can quieten or raise all of ours at once."""

from __future__ import annotations

import argparse
import logging

LEVELS = ("debug", "info", "warning", "error")
ROOT = "seeingeye"


def logger(part: str) -> logging.Logger:
    """The logger of one part of the system (`coordinator`, `link`, `camera` …)."""
    return logging.getLogger(f"{ROOT}.{part}")


def add_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--log-level", choices=LEVELS, default="info", help="how much to log (info)"
    )


def setup(process: str, level: str = "info") -> None:
    """Log lines as `12:03:04.567 INFO coordinator: message` on standard error."""
    logging.basicConfig(
        level=level.upper(),
        format=f"%(asctime)s.%(msecs)03d %(levelname)s {process}: %(message)s",
        datefmt="%H:%M:%S",
    )
