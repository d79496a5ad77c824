"""Batch two-point solving: :func:`steer_many`."""

from __future__ import annotations

import enum
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

from . import _core
from .defaults import GRAVITY, MAX_ROWS
from .errors import InvalidInputError

__all__ = ["MAX_ROWS", "BatchStatus", "SteerStatus", "steer_many"]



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
    accel_max: float | np.ndarray,
    gravity: Any = GRAVITY,
    progress: bool | Callable[[int, int], None] = False,
) -> _core.BatchResult:
    """Solve B independent two-point problems in parallel, without a Python loop.

    Parameters
    ----------
    start_positions, start_velocities, end_positions, end_velocities
        (B, 3) arrays, B at most :data:`MAX_ROWS` (split larger sweeps into several calls).
    accel_max
        A scalar or a (B,) array (m/s²).
    gravity
        One gravity vector for the whole batch (m/s²).
    progress
        ``True`` for a text progress bar on stderr, or a callable ``(done, total)``
        called after each chunk of 65,536 problems.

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
    return _core.steer_many(
        start_positions,
        start_velocities,
        end_positions,
        end_velocities,
        accel_max=accel_max,
        gravity=gravity,
        progress=cb,
    )
