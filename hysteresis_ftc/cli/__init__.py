"""Command line: ``hysteresis-ftc SUBCOMMAND ...``.

Each subcommand is one module of this package that exposes
``add_parser(sub)`` (``_reproduce``, ``_sweep``); a new subcommand is one
new module and one entry in :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from . import _reproduce, _sweep

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence

#: The subcommands' modules, in the order ``--help`` lists them.
COMMANDS = [_reproduce, _sweep]

__all__ = ["main", "build_parser", "COMMANDS"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :mod:`hysteresis_ftc.cli`.

    Examples
    --------
    >>> from hysteresis_ftc.cli import build_parser
    >>> args = build_parser().parse_args(["sweep", "adaptation_gain", "--workers", "2"])
    >>> args.command, args.study, args.workers, args.engine
    ('sweep', 'adaptation_gain', 2, None)
    """
    parser = argparse.ArgumentParser(
        prog="hysteresis-ftc",
        description="Adaptive failure compensation of hysteretic actuators.")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hysteresis-ftc`` script.

    Returns the exit status: 0 on success, 1 when a run failed, 2 for a
    user's mistake (reported in one line on stderr, argparse's shape), 130
    when interrupted.

    Examples
    --------
    >>> from hysteresis_ftc.cli import main
    >>> main(["sweep", "--list"])  # as ``hysteresis-ftc sweep --list``; returns the exit status
    built-in studies (hysteresis-ftc sweep NAME):
      actuator_lag            Case 2: lagged actuators tau w' = uc - w against the exact derivative
      adaptation_gain         Case 1: tracking-error floor against the adaptation gain Gamma
    ...
    0
    """
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print(f"hysteresis-ftc {args.command}: interrupted", file=sys.stderr)
        return 130


