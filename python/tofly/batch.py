"""Batch two-point solving: :func:`steer_many`."""

from __future__ import annotations

import enum
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
from ._validate import as_float_array, is_integer
from .defaults import GRAVITY, MAX_ROWS
from .errors import InfeasibleError, InvalidInputError, ToflyError
from .limits import Limits
from .steering import steer
from .trajectory import Trajectory

__all__ = ["MAX_ROWS", "BatchStatus", "LimitedBatchResult", "SteerStatus", "steer_many"]


class BatchStatus(enum.IntEnum):
    """Per-problem outcome in :attr:`BatchResult.status`: Rust's ``tofly_core::BatchStatus``, member
    for member (``tofly._core.BATCH_STATUS`` lists the Rust variants; a test checks they agree)."""

    #: Solved and verified.
    SOLVED = 0
    #: The goal cannot be reached (``accel_max ≤ |g|`` and the goal is out of reach).
    INFEASIBLE = 1
    #: Bad input in this row (NaN, inf, ``accel_max ≤ 0``, magnitudes beyond the accepted range).
    INVALID_INPUT = 2
    #: The solver or its verification failed (a :class:`~tofly.PrecisionError` near hover included).
    SOLVER_FAILURE = 3


#: Former name of :class:`BatchStatus` (the Rust name is BatchStatus), kept for one release.
SteerStatus = BatchStatus


def _text_bar(done: int, total: int) -> None:
    width = 30
    filled = width * done // max(total, 1)
    end = "\n" if done >= total else ""
    sys.stderr.write(f"\rsteer_many [{'#' * filled}{'.' * (width - filled)}] {done}/{total}{end}")
    sys.stderr.flush()


def steer_many(
    start_positions: Any,
    start_velocities: Any,
    end_positions: Any,
    end_velocities: Any,
    *,
    accel_max: float | np.ndarray | None = None,
    gravity: Any = GRAVITY,
    progress: bool | Callable[[int, int], None] = False,
    limits: Limits | None = None,
) -> _core.BatchResult | LimitedBatchResult:
    """Solve B independent two-point problems in parallel, without a Python loop.

    Parameters
    ----------
    start_positions, start_velocities, end_positions, end_velocities
        (B, 3) arrays, B at most :data:`MAX_ROWS` (split larger sweeps into several calls).
    accel_max
        A scalar or a (B,) array (m/s²). Give it or ``limits``.
    gravity
        One gravity vector for the whole batch (m/s²).
    progress
        ``True`` for a text progress bar on stderr, or a callable ``(done, total)``
        called after each chunk of 65,536 problems (with ``limits``: after each problem).
    limits
        One :class:`~tofly.Limits` for the whole batch. Each row is then solved by
        :func:`tofly.steer` with those limits, one after the other in Python (the exact solve is
        microseconds; the direct method, where the exact trajectory breaks a limit, tenths of a
        second), and the result is a :class:`LimitedBatchResult`.

    Returns
    -------
    BatchResult
        ``duration`` (B,) with NaN where unsolved, ``status`` (B,) of :class:`BatchStatus`
        codes, both read-only arrays (writing raises ValueError: they describe the segments),
        ``segment(i)`` and ``message(i)`` (an ``i`` that is not an integer in ``0..B-1`` raises
        :class:`~tofly.InvalidInputError`). One bad row never spoils the others; only a
        malformed array (wrong shape) or more than :data:`MAX_ROWS` rows raise
        :class:`~tofly.InvalidInputError`. The GIL is released while Rust works.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C: the batch is solved in chunks of 16,384 problems (tens of milliseconds) with
        Python's signal handlers run between them, and nothing is returned.
    """
    if not (isinstance(progress, bool) or callable(progress)):
        raise InvalidInputError(f"progress must be True, False or a callable (done, total), got {progress!r}")
    cb = _text_bar if progress is True else (progress or None)
    if limits is not None:
        if accel_max is not None:
            raise InvalidInputError("steer_many: give accel_max or limits (limits.accel_max), not both")
        return _steer_many_limited(
            (start_positions, start_velocities, end_positions, end_velocities), limits, gravity, cb
        )
    if accel_max is None:
        raise InvalidInputError("steer_many needs accel_max= (or limits=tofly.Limits(...))")
    return _core.steer_many(
        start_positions,
        start_velocities,
        end_positions,
        end_velocities,
        accel_max=accel_max,
        gravity=gravity,
        progress=cb,
    )


@dataclass(frozen=True, eq=False)
class LimitedBatchResult:
    """The results of ``steer_many(..., limits=...)``, one per problem in the order of the inputs.

    Attributes
    ----------
    duration : numpy.ndarray, shape (B,)
        s, NaN where unsolved; read-only.
    status : numpy.ndarray of uint8, shape (B,)
        :class:`BatchStatus` codes; read-only.
    """

    duration: np.ndarray
    status: np.ndarray
    _trajectories: tuple[Trajectory | None, ...]
    _messages: tuple[str | None, ...]

    def __len__(self) -> int:
        return len(self._trajectories)

    def _index(self, i: object) -> int:
        if not is_integer(i) or not 0 <= int(i) < len(self):  # type: ignore[call-overload]
            raise InvalidInputError(f"index must be an integer in 0..{len(self) - 1}, got {i!r}")
        return int(i)  # type: ignore[call-overload]

    def segment(self, i: int) -> Trajectory | None:
        """The verified trajectory of problem ``i`` (an ExactTrajectory or RampThrustTrajectory), or
        None if it was not solved."""
        return self._trajectories[self._index(i)]

    def message(self, i: int) -> str | None:
        """Why problem ``i`` was not solved, or None if it was."""
        return self._messages[self._index(i)]


def _steer_many_limited(
    arrays: tuple[Any, Any, Any, Any],
    limits: Limits,
    gravity: Any,
    progress: Callable[[int, int], None] | None,
) -> LimitedBatchResult:
    names = ("start_positions", "start_velocities", "end_positions", "end_velocities")
    rows = [as_float_array(a, n, (None, 3)) for a, n in zip(arrays, names, strict=True)]
    b = len(rows[0])
    if any(len(r) != b for r in rows):
        raise InvalidInputError(
            f"the four arrays must have the same number of rows, got {[len(r) for r in rows]}"
        )
    if b > MAX_ROWS:
        raise InvalidInputError(f"{b:,} rows, more than the limit of {MAX_ROWS:,}")
    duration = np.full(b, np.nan)
    status = np.zeros(b, np.uint8)
    trajs: list[Trajectory | None] = []
    messages: list[str | None] = []
    for i in range(b):
        try:
            traj = steer(*(r[i] for r in rows), limits=limits, gravity=gravity)
        except ToflyError as exc:
            kind = (
                BatchStatus.INFEASIBLE
                if isinstance(exc, InfeasibleError)
                else BatchStatus.INVALID_INPUT
                if isinstance(exc, InvalidInputError)
                else BatchStatus.SOLVER_FAILURE
            )
            status[i] = kind
            trajs.append(None)
            messages.append(str(exc))
        else:
            duration[i] = traj.duration
            trajs.append(traj)  # type: ignore[arg-type]
            messages.append(None)
        if progress is not None:
            progress(i + 1, b)
    duration.flags.writeable = False
    status.flags.writeable = False
    return LimitedBatchResult(duration, status, tuple(trajs), tuple(messages))
