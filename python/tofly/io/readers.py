"""Reading the command line's inputs: waypoint files and survey regions, by their suffix.

- :func:`read_waypoints`: a QGC ``.plan`` or ``QGC WPL 110`` mission, or a CSV or whitespace-separated
  file of x, y, z rows;
- :func:`read_region`: GeoJSON, KML, a QGC ``.plan`` survey polygon, or a CSV of ENU x, y rows;
- :func:`read_rows`: the row reader of both CSV forms.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._validate import show
from ..errors import InvalidInputError
from ..survey.regions import Region
from .files import PathLike, read_text
from .qgc import read_qgc_plan, read_wpl

__all__ = ["read_region", "read_rows", "read_waypoints"]

#: A column name in a header row: a letter or underscore first (so ``1O``, a typo of 10, is not one),
#: then letters, digits and ``_.-``, optionally a unit in brackets: ``x``, ``east_m``, ``z (m)``.
_COLUMN_NAME = re.compile(r"[^\W\d][\w.\-]*(?:\s*[\[(][^\]()\[]*[\])])?")


def _fields(line: str) -> list[str]:
    """The fields of a row: comma-separated (as the csv module reads them) if it has a comma, else by
    whitespace; an empty field stays empty (and is then not a number)."""
    if "," in line:
        return [f.strip() for f in next(csv.reader([line]))]
    return line.split()


def read_rows(path: PathLike, columns: tuple[str, ...]) -> list[list[float]]:
    """Rows of ``len(columns)`` numbers from a CSV or whitespace-separated text file.

    Blank lines and lines starting with ``#`` are skipped, and so is the first row if it is a header:
    as many fields as columns, each a column name (``x,y,z``; see :data:`_COLUMN_NAME`). Any other
    row must hold exactly ``len(columns)`` numbers, else InvalidInputError naming its line; so a first
    row with a typo (``1O,0,10``) is an error, not a header. A UTF-8 byte-order mark is dropped.
    """
    text = read_text(path, "waypoint" if len(columns) == 3 else "region")
    n = len(columns)
    rows: list[list[float]] = []
    first = True
    for k, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = _fields(line)
        header = first and len(fields) == n and all(_COLUMN_NAME.fullmatch(f) for f in fields)
        first = False
        if header:
            continue
        try:
            values = [float(f) for f in fields]
        except ValueError:
            values = []
        if len(values) != n or len(fields) != n:
            raise InvalidInputError(
                f"{path}, line {k}: expected {n} numbers ({', '.join(columns)}), got {show(line)}"
            )
        rows.append(values)
    if not rows:
        raise InvalidInputError(f"{path}: no rows of {', '.join(columns)} (m)")
    return rows


def read_waypoints(path: PathLike) -> np.ndarray:
    """An (N, 3) array of ENU waypoints, m.

    From a QGC ``.plan`` or ``QGC WPL 110`` (``.waypoints``) mission, in ENU about its home (as
    written by ``tofly survey``), or else from a CSV or whitespace-separated file of x, y, z rows
    (a header of column names is allowed; see :func:`read_rows`).
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".plan":
        return read_qgc_plan(path)[0]
    if suffix in (".waypoints", ".wpl"):
        return read_wpl(path)[0]
    return np.array(read_rows(path, ("x", "y", "z")), dtype=float)


def read_region(path: PathLike, origin: Sequence[float] | None = None) -> Region:
    """The survey region of a file: GeoJSON (``.geojson``, ``.json``), KML, the survey polygon of a
    QGC ``.plan``, or ENU x, y rows in metres (``.csv``, ``.txt``; ``origin`` is then not used).

    ``origin`` (lat, lon[, alt]) is the ENU origin of a geodetic region (default: the file's own).
    """
    suffix = Path(path).suffix.lower()
    if suffix in (".csv", ".txt"):
        return Region.from_enu(read_rows(path, ("x", "y")))
    readers = {".geojson": Region.from_geojson, ".json": Region.from_geojson, ".kml": Region.from_kml,
               ".plan": Region.from_qgc_plan}
    if suffix not in readers:
        raise InvalidInputError(
            f"{path}: unknown region format {show(suffix)} (use .geojson, .kml, .plan or .csv)"
        )
    return readers[suffix](read_text(path, "region"), origin=origin)
