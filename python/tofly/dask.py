"""Dataset scale on Dask: :func:`steer_many` per block of Dask arrays, :func:`steer_frame` per partition
of a Dask dataframe, and :func:`plan_many` over a Dask bag of waypoint lists.

``import tofly`` does not load this module (nor Dask); ``import tofly.dask`` does, and needs the extra
``pip install tofly[dask]`` (dask, distributed, pyarrow). Every function only builds a lazy Dask
collection; nothing runs until it is computed, on whatever scheduler is active (a
``dask.distributed.Client`` or Dask's local default). The GIL is released while Rust solves, so
threaded workers run in parallel too.

The table of two-point problems (:data:`INPUT_COLUMNS`) and of their results (:data:`OUTPUT_COLUMNS`,
:data:`COSTATE_COLUMNS`) is the schema of ``tofly batch``:

======================  ==========  ==============================================================
column                  type        meaning
======================  ==========  ==============================================================
``p0x p0y p0z``         float       start position, m
``v0x v0y v0z``         float       start velocity, m/s
``p1x p1y p1z``         float       end position, m
``v1x v1y v1z``         float       end velocity, m/s
``accel_max``           float       optional per-row thrust bound, m/s² (else one for all rows)
``id``                  any         optional, copied to the output unchanged
----------------------  ----------  --------------------------------------------------------------
``duration``            float64     minimum time, s; NaN where unsolved
``status``              uint8       :class:`tofly.BatchStatus` code (0 SOLVED, 1 INFEASIBLE,
                                    2 INVALID_INPUT, 3 SOLVER_FAILURE)
``message``             string      why the row was not solved; null when solved
``eta_x .. xi_z``       float64     with costates: the navigation vectors (η, ξ), thrust ∝ η − ξ t;
                                    NaN where unsolved or of zero duration
======================  ==========  ==============================================================

A row with NaN, inf or an out-of-range value gets its status (INVALID_INPUT) and never spoils the
others; a missing column or a column that is not numeric raises :class:`~tofly.InvalidInputError`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from . import batch
from .defaults import GRAVITY, MAX_ROWS
from .errors import InvalidInputError, ToflyError

try:
    import dask.array as da
    import dask.bag as db
    import dask.dataframe as dd
    import pandas as pd
except ImportError as exc:  # pragma: no cover - depends on the installation
    raise ImportError(f"tofly.dask needs Dask: pip install 'tofly[dask]' ({exc})") from exc

__all__ = [
    "COSTATE_COLUMNS",
    "INPUT_COLUMNS",
    "OUTPUT_COLUMNS",
    "DaskBatchResult",
    "plan_many",
    "solve_frame",
    "steer_frame",
    "steer_many",
]

#: The twelve columns of a two-point problem, in the order of steer_many's arguments.
INPUT_COLUMNS = tuple(f"{v}{a}" for v in ("p0", "v0", "p1", "v1") for a in "xyz")
#: The optional per-row thrust bound.
ACCEL_COLUMN = "accel_max"
#: An optional column copied from the input to the output unchanged.
ID_COLUMN = "id"
#: The result columns, always present.
OUTPUT_COLUMNS = ("duration", "status", "message")
#: The dtype of ``message``: pandas' nullable string (missing, ``pd.NA``, where solved).
MESSAGE_DTYPE = pd.StringDtype()
#: The costate parameters (``costates=True``): the navigation vectors η (unit) and ξ.
COSTATE_COLUMNS = ("eta_x", "eta_y", "eta_z", "xi_x", "xi_y", "xi_z")


def check_columns(columns: Sequence[str], dtypes: Sequence[Any] | None = None) -> bool:
    """Check a table's columns against :data:`INPUT_COLUMNS`; return whether it has ``accel_max``.

    Raises :class:`~tofly.InvalidInputError` naming the missing or non-numeric columns."""
    names = [str(c) for c in columns]
    missing = [c for c in INPUT_COLUMNS if c not in names]
    if missing:
        raise InvalidInputError(
            f"the problems lack the column(s) {', '.join(missing)} (needed: {' '.join(INPUT_COLUMNS)})"
        )
    has_accel = ACCEL_COLUMN in names
    if dtypes is not None:
        kinds = dict(zip(names, dtypes, strict=True))
        wanted = INPUT_COLUMNS + ((ACCEL_COLUMN,) if has_accel else ())
        bad = [c for c in wanted if not _numeric(kinds[c])]
        if bad:
            raise InvalidInputError(
                "the column(s) " + ", ".join(f"{c} ({kinds[c]})" for c in bad) + " are not numeric"
            )
    return has_accel


def _numeric(dtype: Any) -> bool:
    try:
        return bool(pd.api.types.is_numeric_dtype(dtype)) and not pd.api.types.is_bool_dtype(dtype)
    except TypeError:
        return False


def _meta(costates: bool, with_id: Any = None) -> pd.DataFrame:
    cols: dict[str, Any] = {}
    if with_id is not None:
        cols[ID_COLUMN] = pd.Series([], dtype=with_id)
    cols["duration"] = pd.Series([], dtype="float64")
    cols["status"] = pd.Series([], dtype="uint8")
    cols["message"] = pd.Series([], dtype=MESSAGE_DTYPE)
    if costates:
        for c in COSTATE_COLUMNS:
            cols[c] = pd.Series([], dtype="float64")
    return pd.DataFrame(cols)


def _solve_arrays(
    p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray, accel: Any, gravity: Any, costates: bool
) -> tuple[np.ndarray, np.ndarray, list[str | None], np.ndarray | None]:
    """steer_many in calls of at most MAX_ROWS rows: duration, status, messages, (B, 6) costates."""
    n = len(p0)
    duration = np.empty(n, dtype=np.float64)
    status = np.empty(n, dtype=np.uint8)
    messages: list[str | None] = [None] * n
    nav = np.full((n, 6), np.nan) if costates else None
    for lo in range(0, n, MAX_ROWS):
        hi = min(lo + MAX_ROWS, n)
        a = accel if np.ndim(accel) == 0 else accel[lo:hi]
        r = batch.steer_many(p0[lo:hi], v0[lo:hi], p1[lo:hi], v1[lo:hi], accel_max=a, gravity=gravity)
        duration[lo:hi] = r.duration
        status[lo:hi] = r.status
        for i in np.flatnonzero(r.status != batch.BatchStatus.SOLVED):
            messages[lo + i] = r.message(int(i))
        if nav is not None:
            for i in np.flatnonzero(r.status == batch.BatchStatus.SOLVED):
                vectors = r.segment(int(i)).navigation_vectors
                if vectors is not None:
                    nav[lo + i, :3], nav[lo + i, 3:] = vectors
    return duration, status, messages, nav


def solve_frame(
    frame: pd.DataFrame, *, accel_max: float | None = None, gravity: Any = GRAVITY, costates: bool = False
) -> pd.DataFrame:
    """Solve every row of a pandas DataFrame of problems (:data:`INPUT_COLUMNS`); the result has the
    index of ``frame`` and the columns ``id`` (if ``frame`` has one), :data:`OUTPUT_COLUMNS` and, with
    ``costates``, :data:`COSTATE_COLUMNS`. ``accel_max`` is for frames without an ``accel_max``
    column; a column wins over it."""
    has_accel = check_columns(list(frame.columns), list(frame.dtypes))
    if has_accel:
        accel: Any = frame[ACCEL_COLUMN].to_numpy(dtype=np.float64)
    elif accel_max is None:
        raise InvalidInputError("the problems have no accel_max column: give accel_max")
    else:
        accel = float(accel_max)
    arrays = [frame[list(INPUT_COLUMNS[3 * k : 3 * k + 3])].to_numpy(dtype=np.float64) for k in range(4)]
    duration, status, messages, nav = _solve_arrays(*arrays, accel, gravity, costates)
    out: dict[str, Any] = {}
    if ID_COLUMN in frame.columns:
        out[ID_COLUMN] = frame[ID_COLUMN].to_numpy()
    out["duration"] = duration
    out["status"] = status
    out["message"] = pd.Series(messages, dtype=MESSAGE_DTYPE, index=frame.index)
    if nav is not None:
        for k, c in enumerate(COSTATE_COLUMNS):
            out[c] = nav[:, k]
    return pd.DataFrame(out, index=frame.index)


def steer_frame(
    frame: dd.DataFrame, *, accel_max: float | None = None, gravity: Any = GRAVITY, costates: bool = False
) -> dd.DataFrame:
    """:func:`solve_frame` on every partition of a Dask dataframe (lazy): one ``steer_many`` per
    partition (in calls of at most :data:`~tofly.defaults.MAX_ROWS` rows)."""
    has_accel = check_columns(list(frame.columns), list(frame.dtypes))
    if not has_accel and accel_max is None:
        raise InvalidInputError("the problems have no accel_max column: give accel_max")
    id_dtype = frame.dtypes[ID_COLUMN] if ID_COLUMN in frame.columns else None
    return frame.map_partitions(
        solve_frame, accel_max=accel_max, gravity=gravity, costates=costates, meta=_meta(costates, id_dtype)
    )


class DaskBatchResult:
    """The lazy result of :func:`steer_many` on Dask arrays: ``duration`` (B,) float64 and ``status``
    (B,) uint8 (:class:`tofly.BatchStatus` codes), Dask arrays chunked like the inputs' rows and
    computed from one solve per block. ``compute()`` computes both at once."""

    def __init__(self, packed: da.Array) -> None:
        self._packed = packed
        self.duration: da.Array = packed[:, 0]
        self.status: da.Array = packed[:, 1].astype(np.uint8)

    def __len__(self) -> int:
        return int(self._packed.shape[0])

    def compute(self, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        """(duration, status) as numpy arrays, from one pass over the blocks."""
        import dask

        return dask.compute(self.duration, self.status, **kwargs)


def _solve_block(p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray, accel: Any,
                 gravity: Any) -> np.ndarray:
    duration, status, _, _ = _solve_arrays(p0, v0, p1, v1, accel, gravity, False)
    return np.stack([duration, status.astype(np.float64)], axis=1)


def steer_many(
    start_positions: Any,
    start_velocities: Any,
    end_positions: Any,
    end_velocities: Any,
    *,
    accel_max: float | Any,
    gravity: Any = GRAVITY,
) -> DaskBatchResult:
    """:func:`tofly.steer_many` over (B, 3) Dask arrays (or numpy arrays, chunked like the first Dask
    one), one solve per block of rows: bit for bit the same durations and statuses as one call.

    ``accel_max`` is a scalar or a (B,) array (Dask or numpy). Raises
    :class:`~tofly.InvalidInputError` for inputs that are not (B, 3) with one B."""
    arrays = [start_positions, start_velocities, end_positions, end_velocities]
    chunks = next((a.chunks[0] for a in arrays if isinstance(a, da.Array)), None)
    out = []
    for name, a in zip(("start_positions", "start_velocities", "end_positions", "end_velocities"),
                       arrays, strict=True):
        if not isinstance(a, da.Array):
            a = np.asarray(a, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InvalidInputError(f"{name} must be (B, 3), got shape {tuple(a.shape)}")
        out.append(a)
    n = out[0].shape[0]
    if any(a.shape[0] != n for a in out):
        raise InvalidInputError(f"the inputs disagree on B: {[a.shape[0] for a in out]}")
    if chunks is None:
        chunks = (n,) if n else (0,)
    out = [da.asarray(a).astype(np.float64).rechunk((chunks, 3)) for a in out]
    args: list[Any] = list(out)
    if np.ndim(accel_max) == 0 and not isinstance(accel_max, da.Array):
        accel_arg: Any = float(accel_max)
        block_args = args
        kwargs = {"accel": accel_arg}
    else:
        acc = accel_max if isinstance(accel_max, da.Array) else np.asarray(accel_max, dtype=np.float64)
        if acc.ndim != 1 or acc.shape[0] != n:
            raise InvalidInputError(f"accel_max must be a scalar or ({n},), got shape {tuple(acc.shape)}")
        acc = da.asarray(acc).astype(np.float64).rechunk((chunks,))[:, None]
        block_args = [*args, acc]
        kwargs = {}

    def block(*blocks: np.ndarray, accel: Any = None) -> np.ndarray:
        if accel is None:
            *blocks, a = blocks
            accel = a[:, 0]
        return _solve_block(*blocks, accel, gravity)

    gravity = np.asarray(gravity, dtype=np.float64).tolist()
    packed = da.map_blocks(block, *block_args, dtype=np.float64, chunks=(chunks, (2,)), **kwargs)
    return DaskBatchResult(packed)


def _summary(traj: Any) -> dict[str, Any]:
    return {
        "duration": float(traj.duration),
        "segment_durations": np.asarray(traj.segment_durations, dtype=np.float64),
        "waypoint_velocities": np.asarray(traj.waypoint_velocities, dtype=np.float64),
        "method": str(traj.method),
    }


def _plan_one(waypoints: Any, options: dict[str, Any], reduce: Callable[[Any], Any], errors: str) -> Any:
    from .planner import plan

    try:
        return reduce(plan(waypoints, **options))
    except ToflyError as exc:
        if errors == "return":
            return exc
        raise


def plan_many(
    waypoint_lists: db.Bag | Sequence[Any],
    *,
    reduce: Callable[[Any], Any] | None = None,
    errors: str = "raise",
    npartitions: int | None = None,
    **options: Any,
) -> db.Bag:
    """:func:`tofly.plan` on every waypoint list of a Dask bag (or a sequence, made a bag of
    ``npartitions``), with the same keyword options (``accel_max``, ``gravity``, ``speed_cap``, ...).

    Trajectories hold native segments that do not pickle, so each is reduced on its worker by
    ``reduce(trajectory)``; the default gives a dict of ``duration``, ``segment_durations``,
    ``waypoint_velocities`` and ``method``. ``errors="return"`` puts a failed plan's
    :class:`~tofly.ToflyError` in its place instead of failing the computation."""
    if errors not in ("raise", "return"):
        raise InvalidInputError(f"errors must be 'raise' or 'return', got {errors!r}")
    if "progress" in options:
        raise InvalidInputError("plan_many: progress is not supported (use the Dask dashboard)")
    if not isinstance(waypoint_lists, db.Bag):
        items = list(waypoint_lists)
        waypoint_lists = db.from_sequence(items, npartitions=npartitions or max(1, min(len(items), 100)))
    return waypoint_lists.map(_plan_one, options, reduce or _summary, errors)
