"""``tofly batch PROBLEMS --out RESULTS``: a table of two-point problems solved on Dask, partition by
partition, into a directory of Parquet files.

PROBLEMS is a ``.csv`` file or a ``.parquet`` file or directory with the columns of
:data:`tofly.dask.INPUT_COLUMNS` (``p0x p0y p0z v0x v0y v0z p1x p1y p1z v1x v1y v1z``), an optional
``accel_max`` column (else ``--accel-max``) and an optional ``id`` column copied through. RESULTS is a
directory: ``part-000000.parquet``, ... (one per input partition, rows in input order; read it whole
with ``pandas.read_parquet(RESULTS)``) with the columns ``id`` (if given), ``duration`` (float64, s,
NaN where unsolved), ``status`` (uint8 :class:`tofly.BatchStatus` code), ``message`` (string, null
when solved) and with ``--costates`` ``eta_x eta_y eta_z xi_x xi_y xi_z`` (the navigation vectors:
thrust ∝ η − ξ t, from which any sample can be rebuilt), plus ``_tofly_batch.json`` describing the run.

Each partition is solved by one worker and written to a hidden file renamed into place, so a file that
exists is complete; re-running the same command skips them (resume). With ``--scheduler`` the workers
write RESULTS themselves: it must be on a file system they share. A row with NaN or an out-of-range
value gets its status; a missing or non-numeric column, an unreadable file or an unreachable scheduler
exit 2 with one line.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import secrets
import sys
import time
from pathlib import Path
from typing import Any

from ..defaults import PAPER_DRONE
from ..errors import InvalidInputError, OutputError, ToflyError
from ._common import Subparsers

#: The run description written beside the parts; a re-run must match it to resume.
MANIFEST = "_tofly_batch.json"
#: The name of partition ``i``'s file.
PART = "part-{:06d}.parquet"


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly batch``."""
    drone = PAPER_DRONE
    p = sub.add_parser(
        "batch",
        help="solve a table of two-point problems on Dask into Parquet (resumable)",
        description="Solve every row of PROBLEMS (CSV or Parquet: p0x p0y p0z v0x v0y v0z p1x p1y p1z "
        "v1x v1y v1z, optional accel_max and id) with steer_many, partition by partition on a Dask "
        "cluster (local unless --scheduler), into RESULTS/part-*.parquet (id, duration, status, message, "
        "with --costates eta_* xi_*). Re-running resumes. Needs pip install 'tofly[dask]'.",
    )
    p.add_argument("problems", help="a .csv file, or a .parquet file or directory")
    p.add_argument("--out", required=True, help="the results directory (created; parts in it are kept)")
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler (default: local)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--blocksize", default="64MB", help="CSV bytes per partition (default 64MB); Parquet: "
                   "one partition per row group or file")
    p.add_argument("--accel-max", type=float, default=None,
                   help=f"thrust bound where no accel_max column, m/s² (default {drone.accel_max:g})")
    p.add_argument("--gravity", type=float, nargs=3, default=drone.gravity, metavar=("GX", "GY", "GZ"),
                   help="gravity, m/s² (default {:g} {:g} {:g})".format(*drone.gravity))
    p.add_argument("--costates", action="store_true", help="also write the navigation vectors eta, xi")
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    p.set_defaults(func=run)


def _read(path: Path, blocksize: str) -> Any:
    import dask.dataframe as dd

    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            return dd.read_csv(str(path), blocksize=blocksize, sample_rows=1000)
        if suffix in (".parquet", ".pq") or path.is_dir():
            return dd.read_parquet(str(path), split_row_groups=True)
    except (ValueError, TypeError, OSError) as exc:
        raise InvalidInputError(f"cannot read {path}: {' '.join(str(exc).split())}") from None
    raise InvalidInputError(f"{path}: give a .csv or .parquet file (or a directory of Parquet files)")


def write_partition(frame: Any, index: int, out: str, accel_max: float | None, gravity: list[float],
                    costates: bool) -> tuple[int, list[int]]:
    """Solve one partition and write it to ``out/part-<index>.parquet`` through a hidden file renamed
    into place; return the row count and the count of each status. Runs on a worker."""
    import numpy as np

    from ..dask import solve_frame

    result = solve_frame(frame, accel_max=accel_max, gravity=gravity, costates=costates)
    result = result.reset_index(drop=True)
    target = Path(out) / PART.format(index)
    tmp = target.parent / f".{target.name}.{secrets.token_hex(4)}.tmp"
    try:
        result.to_parquet(tmp, index=False, engine="pyarrow")
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    counts = np.bincount(result["status"].to_numpy(), minlength=4)
    return len(result), [int(c) for c in counts]


def _manifest(path: Path, args: argparse.Namespace, npartitions: int, accel: float | None) -> dict[str, Any]:
    st = path.stat()
    return {
        "problems": str(path.resolve()),
        "size": st.st_size,
        "mtime_ns": st.st_mtime_ns,
        "partitions": npartitions,
        "blocksize": args.blocksize if path.suffix.lower() == ".csv" else None,
        "accel_max": accel,
        "gravity": list(args.gravity),
        "costates": bool(args.costates),
    }


def _check_manifest(out: Path, manifest: dict[str, Any]) -> None:
    file = out / MANIFEST
    if file.exists():
        try:
            old = json.loads(file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = None
        if old != manifest:
            raise InvalidInputError(
                f"{out} holds the results of another run ({file.name} differs): give a new --out or delete it"
            )
        return
    tmp = out / f".{MANIFEST}.{secrets.token_hex(4)}.tmp"
    tmp.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, file)


@contextlib.contextmanager
def _client(args: argparse.Namespace) -> Any:
    from distributed import Client, LocalCluster

    if args.scheduler:
        try:
            client = Client(args.scheduler, timeout="5s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InvalidInputError(
                f"cannot reach the Dask scheduler {args.scheduler}: {' '.join(str(exc).split())}"
            ) from None
        with client:
            yield client
        return
    cores = os.cpu_count() or 1
    workers = args.workers or cores
    if workers < 1:
        raise InvalidInputError(f"--workers must be at least 1, got {workers}")
    # One Rust thread per core in all: each worker process solves its partition on cores // workers.
    env = {"RAYON_NUM_THREADS": str(max(1, cores // workers))}
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0", silence_logs=logging.CRITICAL, env=env) as cluster, \
            Client(cluster) as client:
        yield client


def run(args: argparse.Namespace) -> int:
    """Run ``tofly batch``."""
    try:
        import distributed  # noqa: F401

        from ..dask import check_columns
    except ImportError as exc:
        raise InvalidInputError(f"tofly batch needs Dask: pip install 'tofly[dask]' ({exc})") from None
    start = time.perf_counter()
    path = Path(args.problems)
    if not path.exists():
        raise InvalidInputError(f"{path}: no such file")
    frame = _read(path, args.blocksize)
    has_accel = check_columns(list(frame.columns), list(frame.dtypes))
    accel = None if has_accel else (args.accel_max if args.accel_max is not None else PAPER_DRONE.accel_max)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"--out {out} is a file: the results are a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(exc.errno, exc.strerror, os.fspath(out)) from None
    parts = frame.to_delayed()
    _check_manifest(out, _manifest(path, args, len(parts), accel))
    todo = [i for i in range(len(parts)) if not (out / PART.format(i)).exists()]
    skipped = len(parts) - len(todo)
    rows, counts = 0, [0, 0, 0, 0]
    with _client(args) as client:
        from distributed import as_completed

        nworkers = max(1, len(client.scheduler_info().get("workers", {})))
        pending = iter(todo)
        index_of: dict[Any, int] = {}

        def submit() -> Any:
            i = next(pending, None)
            if i is None:
                return None
            import dask

            task = dask.delayed(write_partition)(parts[i], i, str(out.resolve()), accel, list(args.gravity),
                                                 bool(args.costates))
            future = client.compute(task)  # a dead worker's tasks are rescheduled by the scheduler
            index_of[future] = i
            return future

        first = [f for f in (submit() for _ in range(2 * nworkers)) if f is not None]
        done = 0
        queue = as_completed(first)
        for future in queue if first else ():
            try:
                n, c = future.result()
            except ToflyError as exc:
                raise type(exc)(f"partition {index_of[future]}: {exc}") from None
            except Exception as exc:  # a worker's pandas/pyarrow error: bad data in that partition
                raise InvalidInputError(
                    f"partition {index_of[future]}: {type(exc).__name__}: {' '.join(str(exc).split())}"
                ) from None
            rows += n
            counts = [a + b for a, b in zip(counts, c, strict=True)]
            done += 1
            if not args.quiet:
                sys.stderr.write(f"\rtofly batch: {done}/{len(todo)} partitions, {rows} rows")
                sys.stderr.flush()
            nxt = submit()
            if nxt is not None:
                queue.add(nxt)
        if todo and not args.quiet:
            sys.stderr.write("\n")
    from ..batch import BatchStatus

    tally = ", ".join(f"{s.name} {counts[s.value]}" for s in BatchStatus)
    print(f"tofly batch: {rows} rows in {len(todo)} partitions solved ({skipped} already written) "
          f"into {out} in {time.perf_counter() - start:.1f} s; {tally}")
    return 0

