"""What the subcommands share: the parser class, the vehicle arguments and the IPOPT progress line."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from typing import NoReturn

from ..defaults import PAPER_DRONE
from ..nlp import ProgressCallback

Subparsers = argparse._SubParsersAction


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors on one line (exit 2), like every other error of the command."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def add_vehicle_args(p: argparse.ArgumentParser, *, scalar_gravity: bool = False) -> None:
    """``--accel-max`` and ``--gravity``, both defaulting to :data:`tofly.defaults.PAPER_DRONE`.

    ``--gravity`` is a vector ``GX GY GZ``, or with ``scalar_gravity`` (``tofly survey``) the positive
    magnitude ``g`` of gravity along −z: read it with :func:`gravity_of`.
    """
    drone = PAPER_DRONE
    p.add_argument("--accel-max", type=float, default=drone.accel_max,
                   help=f"thrust bound, m/s² (default {drone.accel_max:g}, the paper's drone)")
    if scalar_gravity:
        g = -drone.gravity[2]  # the paper's gravity is along -z: (0, 0, -g)
        p.add_argument("--gravity", type=float, default=g, help=f"gravity, m/s² (default {g:g})")
    else:
        p.add_argument("--gravity", type=float, nargs=3, default=drone.gravity, metavar=("GX", "GY", "GZ"),
                       help="gravity, m/s² (default {:g} {:g} {:g})".format(*drone.gravity))


def gravity_of(args: argparse.Namespace) -> tuple[float, float, float]:
    """The gravity vector of ``--gravity``: as given, or ``(0, 0, -g)`` for the scalar form."""
    if isinstance(args.gravity, float):
        return (0.0, 0.0, -args.gravity)
    return tuple(args.gravity)  # type: ignore[return-value]


def _print_ipopt(iteration: int, objective: float, inf_pr: float) -> None:
    line = f"IPOPT iteration {iteration:4d}  total time {objective:12.6f} s  infeasibility {inf_pr:.1e}"
    sys.stderr.write("\r" + line)
    sys.stderr.flush()


@contextlib.contextmanager
def ipopt_progress(show: bool) -> Iterator[ProgressCallback | None]:
    """A progress callback that rewrites one stderr line per IPOPT iteration, ended by a newline when
    the block ends (however it ends); None if not ``show``."""
    if not show:
        yield None
        return
    try:
        yield _print_ipopt
    finally:
        sys.stderr.write("\n")
