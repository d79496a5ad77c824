"""The ``tofly`` command line: a thin layer over the library, imported by nothing in it.

Each subcommand is a module with ``add_parser(sub)`` and ``run(args)`` (:data:`COMMANDS`): ``demo``,
``plan``, ``survey``, ``report``, and for the ``trajectory.json`` that ``plan`` and ``survey`` write,
``stream`` (MAVLink offboard), ``export`` (ROS 2 bags) and ``fly`` (rotorpy's simulator), and for
tables of two-point problems ``batch`` (Dask). Every failure of a command exits 2 with one line
``tofly: error: ...`` on stderr and writes nothing; Ctrl-C exits 130.
"""

from __future__ import annotations

import sys

from ..errors import ToflyError
from . import batch, demo, export, fly, plan, report, stream, survey
from ._common import _Parser

__all__ = ["COMMANDS", "main"]

#: The subcommands, in the order of ``tofly --help``.
COMMANDS = (demo, plan, survey, report, stream, export, fly, batch)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tofly`` command."""
    parser = _Parser(prog="tofly", description="The ``tofly`` command line.")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("tofly: interrupted", file=sys.stderr)
        return 130  # 128 + SIGINT, as shells report it
    except (ToflyError, OSError) as e:
        message = " ".join(str(e).splitlines())  # one line, whatever the message holds
        print(f"tofly: error: {message}", file=sys.stderr)
        return 2
