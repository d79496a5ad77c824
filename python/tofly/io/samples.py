"""Sampled trajectories as files: CSV with the ``pmm_uav_planner`` columns, and JSON.

Numbers are written so that they read back exactly (``%.17g`` in CSV, ``repr`` in JSON), and every file
is written atomically (:func:`tofly.io.files.write_atomic`): a bad input leaves no file behind.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import numpy as np

from .._validate import finite_rows
from ..errors import InvalidInputError
from .files import PathLike, write_atomic

__all__ = ["write_trajectory_csv", "write_trajectory_json"]


def _sample_arrays(sample: Any, thrust: bool) -> dict[str, np.ndarray]:
    names = ["time", "position", "velocity", "acceleration"] + (["thrust"] if thrust else [])
    out: dict[str, np.ndarray] = {}
    for name in names:
        if not hasattr(sample, name):
            raise InvalidInputError(f"sample has no attribute {name!r}")
        shape: tuple[int | None, ...] = (None,) if name == "time" else (None, 3)
        out[name] = finite_rows(getattr(sample, name), f"sample.{name}", shape)
    n = len(out["time"])
    for name, arr in out.items():
        if len(arr) != n:
            raise InvalidInputError(f"sample.{name} has {len(arr)} rows but sample.time has {n}")
    return out


def write_trajectory_csv(path: PathLike, sample: Any, *, thrust: bool = False) -> None:
    """Write a sampled trajectory as CSV with the ``pmm_uav_planner`` columns.

    The header is ``t,px,py,pz,vx,vy,vz,ax,ay,az`` (then ``ux,uy,uz`` if ``thrust``); one row per
    sample, numbers formatted ``%.17g`` so they read back exactly. Written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output file.
    sample : Sample-like, or an iterable of them
        An object with ``time`` (N,) and ``position``, ``velocity``, ``acceleration`` (and, if
        ``thrust``, ``thrust``) (N, 3) arrays, such as :class:`tofly.Sample`; or consecutive slices of
        one, made and written one at a time so that a long series never sits in memory whole.
    thrust : bool, default False
        Also write the specific thrust columns ``ux,uy,uz``.

    Raises
    ------
    InvalidInputError
        On missing attributes, wrong shapes, mismatched lengths or NaN/inf. No file is left then.
    """
    cols = ["t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"]
    if thrust:
        cols += ["ux", "uy", "uz"]
    # Slices are checked as they are written; a bad one removes the temporary file (_write_atomic).
    slices = sample if isinstance(sample, (list, tuple, Iterator)) else [sample]

    def pieces() -> Iterator[str]:
        yield ",".join(cols) + "\n"
        for part in slices:
            arrays = _sample_arrays(part, thrust)
            table = np.column_stack([arrays["time"]] + [arrays[k] for k in list(arrays)[1:]])
            yield "".join(",".join(f"{v:.17g}" for v in row) + "\n" for row in table.tolist())

    write_atomic(path, pieces())


def write_trajectory_json(path: PathLike, sample: Any) -> None:
    """Write a sampled trajectory as JSON.

    The object has keys ``t`` (list of N floats) and ``position``, ``velocity``, ``acceleration``,
    ``thrust`` (lists of N ``[x, y, z]`` lists). Floats are written with ``repr`` precision, so they
    read back exactly. Written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output file.
    sample : Sample-like
        An object with ``time`` (N,) and ``position``, ``velocity``, ``acceleration``, ``thrust``
        (N, 3) arrays, such as :class:`tofly.Sample`.

    Raises
    ------
    InvalidInputError
        On missing attributes, wrong shapes, mismatched lengths or NaN/inf. No file is left then.
    """
    arrays = _sample_arrays(sample, thrust=True)
    obj = {
        "t": arrays["time"].tolist(),
        "position": arrays["position"].tolist(),
        "velocity": arrays["velocity"].tolist(),
        "acceleration": arrays["acceleration"].tolist(),
        "thrust": arrays["thrust"].tolist(),
    }
    write_atomic(path, json.dumps(obj, allow_nan=False) + "\n")
