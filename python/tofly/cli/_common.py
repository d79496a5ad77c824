"""What the subcommands share: the parser class, the vehicle arguments, the IPOPT progress line and
writing several output files together."""

from __future__ import annotations

import argparse
import contextlib
import os
import secrets
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import NoReturn

from ..defaults import PAPER_DRONE
from ..errors import InvalidInputError, OutputError
from ..io.files import PathLike
from ..limits import Limits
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


def add_limit_args(p: argparse.ArgumentParser) -> None:
    """The optional :class:`~tofly.Limits` beyond ``--accel-max``; read them with :func:`limits_of`."""
    g = p.add_argument_group("limits (tofly.Limits; none by default: the paper's model)")
    g.add_argument("--max-speed", type=float, help="speed limit along the whole path, m/s")
    g.add_argument("--max-climb", type=float, help="climb-rate limit, m/s")
    g.add_argument("--max-descent", type=float, help="descent-rate limit, m/s")
    g.add_argument("--max-tilt", type=float, help="largest angle of the thrust from up, degrees (at most 90)")
    g.add_argument("--max-thrust-rate", type=float, help="bound on the rate of change of the thrust, m/s³")
    g.add_argument("--hover-ends", action="store_true",
                   help="start and end the thrust at hover (needs --max-thrust-rate)")
    g.add_argument("--max-tracking-error", type=float,
                   help="bound on the tracking error that the vehicle's measured model of its controller "
                        "predicts, m (tofly.sim.tracking_model; needs --max-thrust-rate)")
    g.add_argument("--tracking-vehicle",
                   help="the vehicle whose tracking model --max-tracking-error uses (default crazyflie)")


def limits_of(args: argparse.Namespace) -> Limits | None:
    """The :class:`~tofly.Limits` of the flags of :func:`add_limit_args`, or None when none is given."""
    names = ("max_speed", "max_climb", "max_descent", "max_tilt", "max_thrust_rate", "max_tracking_error")
    given = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    if not given and not args.hover_ends:
        return None
    if args.tracking_vehicle is not None and "max_tracking_error" not in given:
        raise InvalidInputError("--tracking-vehicle needs --max-tracking-error (the bound the model is for)")
    if "max_tracking_error" in given:
        from ..sim.tracking import tracking_model

        given["tracking"] = tracking_model(args.tracking_vehicle or "crazyflie")
    return Limits(accel_max=args.accel_max, hover_ends=args.hover_ends, **given)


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


def write_together(outputs: Sequence[tuple[PathLike, Callable[[Path], None]]]) -> None:
    """Write several files so that either all of them are replaced or none: each ``write(path)`` writes
    a hidden staging file beside its target, and only when every one is made are they renamed into
    place. An error (or Ctrl-C) while writing leaves the targets as they were and no staging file.

    Raises
    ------
    InvalidInputError
        Two outputs are one file.
    OutputError
        A file cannot be written; the message names the target, not the staging file.
    """
    targets = [Path(p) for p, _ in outputs]
    for i, a in enumerate(targets):
        for b in targets[:i]:
            if os.path.abspath(a) == os.path.abspath(b):
                raise InvalidInputError(f"{a} is given for two outputs")
        if a.is_dir():
            raise InvalidInputError(f"{a} is a directory: a file goes there")
    staged: list[Path] = []
    try:
        for target, (_, write) in zip(targets, outputs, strict=True):
            tmp = target.parent / f".{target.name}.{secrets.token_hex(4)}.tmp"
            staged.append(tmp)
            try:
                write(tmp)
            except OutputError as exc:
                if exc.errno is None:
                    raise
                raise OutputError(exc.errno, exc.strerror, os.fspath(target)) from None
        for tmp, target in zip(staged, targets, strict=True):
            try:
                os.replace(tmp, target)
            except OSError as exc:
                raise OutputError(exc.errno, exc.strerror, os.fspath(target)) from None
    finally:
        for tmp in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
