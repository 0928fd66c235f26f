"""Subcommands of ``hysteresis-ftc``; each module exposes ``add_parser(sub)``.

A new subcommand is one new module here and one line in :data:`COMMANDS`.
"""

from . import reproduce, sweep

COMMANDS = [reproduce, sweep]
