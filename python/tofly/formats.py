"""Mission and trajectory file formats: QGC ``.plan``, ``QGC WPL 110`` text, sampled CSV and JSON.

The formats are re-implemented from their public descriptions.

Frames and datums
-----------------
Waypoints are given in metres in a local frame about an explicit geodetic ``origin = (lat, lon,
alt_amsl)``, which is written as the QGC ``plannedHomePosition`` (or the WPL home item):

- ``x`` east and ``y`` north are the horizontal ENU coordinates (``pymap3d.geodetic2enu`` about the
  origin) of the waypoint's geodetic position;
- ``z`` is the altitude *relative to home* (QGC's default frame 3, ``MAV_FRAME_GLOBAL_RELATIVE_ALT``),
  that is the height above the origin's altitude.

Near the origin ``z`` equals the ENU up coordinate; they differ by the Earth's curvature drop
``d² / 2R`` (about 8 cm at ``d = 1`` km). With this convention a flat survey at ``z = 50`` is written
at a constant ``Altitude`` of 50, and the survey polygon, which lies at the origin's altitude, reads back
with :meth:`tofly.survey.Region.from_qgc_plan` to the same ``x, y``.

Reading applies ``pymap3d.geodetic2enu`` (closed form); writing solves it exactly for the latitude and
longitude, with Newton's method on ``pymap3d.enu2geodetic``, and checks the result by reading it back:
writing then reading gives the same coordinates to well below a micrometre at any distance. The east
and north coordinates pin a point down only within :data:`tofly.survey.regions.MAX_ARC_DEG` (60°) of
arc of the origin; a waypoint farther away (or with east/north beyond the Earth's radius, which no
point at its altitude has) is refused with InvalidInputError, by the writers and the readers alike.

QGC ``.plan`` stores ``[lat, lon]`` pairs (not GeoJSON's ``lon, lat``).

Every writer validates its input and builds the whole text first, then writes it to a temporary file
in the target directory and renames it over the target (``os.replace``), so a failed write never
leaves a partial or stray file behind. Files are created with mode ``0o666`` less the umask, as by
any other tool, and errors name the target, not the temporary file.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import secrets
import shutil
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pymap3d

from ._validate import as_float_array, finite_float, positive_float, show
from .errors import InvalidInputError, OutputError, SolverError
from .survey.camera import Camera
from .survey.regions import MAX_ARC_DEG, _arc_cosine, _check_near_origin, _parse_json

__all__ = [
    "SurveySpec",
    "read_qgc_plan",
    "read_wpl",
    "write_qgc_plan",
    "write_trajectory_csv",
    "write_trajectory_json",
    "write_wpl",
]

PathLike = str | os.PathLike

#: MAV_CMD_NAV_WAYPOINT.
_CMD_WAYPOINT = 16
#: MAV_FRAME_GLOBAL (AMSL altitude) and MAV_FRAME_GLOBAL_RELATIVE_ALT.
_FRAME_GLOBAL = 0
_FRAME_RELATIVE = 3
#: QGC firmwareType 12 = PX4, vehicleType 2 = quadrotor.
_FIRMWARE_PX4 = 12
_VEHICLE_QUADROTOR = 2
_WPL_HEADER = "QGC WPL 110"
#: Height residual at which the east/north -> latitude/longitude solve stops, m. pymap3d's
#: ecef2geodetic, which gives the height, is accurate to about 3e-9 m (measured on 1e5 random points,
#: heights -500 m to 20 km), so 1e-8 m is reached and is not lost in its noise.
_HEIGHT_TOL = 1e-8
#: Newton steps of that solve: it converges quadratically, in 3 to 6 steps on the whole 60° domain.
_NEWTON_STEPS = 50
#: Largest horizontal error of a written position, read back with geodetic2enu, m: the module's
#: "well below a micrometre" (the solve gives about 1e-8 m; 64-bit rounding at 6e6 m is 1e-9 m).
_ROUND_TRIP_TOL = 1e-7


# --------------------------------------------------------------------------------------------------
# Validation and geodesy helpers
# --------------------------------------------------------------------------------------------------


def _array(name: str, value: Any, shape: tuple[int | None, ...], min_rows: int = 1) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (None = any length, at least ``min_rows``)."""
    arr = as_float_array(value, name, shape)
    if arr.shape[0] < min_rows:
        raise InvalidInputError(f"{name} needs at least {min_rows} row(s), got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite (no NaN or inf)")
    return arr


def _check_latlon(lat: np.ndarray, lon: np.ndarray, what: str) -> None:
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))):
        raise InvalidInputError(f"{what}: latitude and longitude must be finite")
    if np.any(np.abs(lat) > 90.0):
        raise InvalidInputError(f"{what}: latitude outside [-90, 90]: {show(lat[np.abs(lat) > 90.0][0])}")
    if np.any(np.abs(lon) > 180.0):
        bad = show(lon[np.abs(lon) > 180.0][0])
        raise InvalidInputError(f"{what}: longitude outside [-180, 180]: {bad}")


def _origin(origin: Any) -> tuple[float, float, float]:
    o = _array("origin", origin, (3,), min_rows=3)
    _check_latlon(o[:1], o[1:2], "origin")
    return float(o[0]), float(o[1]), float(o[2])


def _latlon_at_height(
    x: np.ndarray, y: np.ndarray, h: np.ndarray, origin: tuple[float, float, float], what: str = "waypoint"
) -> tuple[np.ndarray, np.ndarray]:
    """Latitude and longitude of the points at ellipsoid height ``h`` whose ENU east/north are ``x, y``.

    The inverse of ``geodetic2enu(lat, lon, h, *origin)[:2]``. The point lies on the line
    ``(x, y, u)`` (ENU) along the origin's vertical, at the ``u`` where its height is ``h``: Newton's
    method on ``u`` with pymap3d's exact ``enu2geodetic``, whose slope ``dh/du`` is the cosine between
    the verticals at the point and at the origin. The height is convex along the line and the start
    ``u = h - h0`` (the tangent plane lifted to ``h``, outside the convex surface of height ``h``)
    lies above the root, so the iterates fall monotonically to it and their arc from the origin only
    grows towards the root's: one beyond :data:`MAX_ARC_DEG` means the root is too (or does not exist).

    Raises
    ------
    InvalidInputError
        A point lies beyond MAX_ARC_DEG of arc or has no position at its height.
    SolverError
        The solve or its check by ``geodetic2enu`` failed (not seen; it would be a bug).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    h = np.asarray(h, dtype=float)
    cos_max = math.cos(math.radians(MAX_ARC_DEG))
    u = h - origin[2]
    with np.errstate(all="ignore"):  # far points may overflow; they are refused below
        for _ in range(_NEWTON_STEPS):
            lat, lon, alt = (np.atleast_1d(v) for v in pymap3d.enu2geodetic(x, y, u, *origin))
            cos = np.atleast_1d(_arc_cosine(lat, lon, origin))
            far = np.flatnonzero(~(cos >= cos_max))
            if far.size:
                k = int(far[0])
                raise InvalidInputError(
                    f"{what} {k} (east {show(x[k])} m, north {show(y[k])} m, height {show(h[k])} m) is "
                    f"too far from the origin: a point at that height with these east/north coordinates lies "
                    f"more than {MAX_ARC_DEG:g}° of arc away, or does not exist (east/north beyond the "
                    "Earth's radius); choose an origin nearer to the points"
                )
            res = alt - h
            if np.max(np.abs(res), initial=0.0) <= _HEIGHT_TOL:
                break
            u = u - res / cos
        else:
            raise SolverError(f"{what}s: the east/north -> latitude/longitude solve did not converge")
    e, n, _u = pymap3d.geodetic2enu(lat, lon, h, *origin)
    miss = float(np.max(np.hypot(np.atleast_1d(e) - x, np.atleast_1d(n) - y), initial=0.0))
    if not miss <= _ROUND_TRIP_TOL:
        raise SolverError(
            f"{what}s: latitude/longitude read back {miss:.3g} m off (tolerance {_ROUND_TRIP_TOL:g} m)"
        )
    _check_latlon(lat, lon, f"converted {what}s")
    return lat, lon


def _enu_to_latlon(points: np.ndarray, origin: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 3)`` local points (z relative to home) -> latitude and longitude, degrees."""
    return _latlon_at_height(points[:, 0], points[:, 1], origin[2] + points[:, 2], origin)


def _latlon_to_enu(
    lat: np.ndarray, lon: np.ndarray, z_rel: np.ndarray, origin: tuple[float, float, float]
) -> np.ndarray:
    """Latitude, longitude and altitude relative to home -> ``(N, 3)`` local points."""
    _check_latlon(lat, lon, "waypoints")
    _check_near_origin(lat, lon, origin, "waypoint")
    e, n, _u = pymap3d.geodetic2enu(lat, lon, origin[2] + z_rel, *origin)
    return np.column_stack([np.atleast_1d(e), np.atleast_1d(n), z_rel])


# --------------------------------------------------------------------------------------------------
# Atomic writes and input loading
# --------------------------------------------------------------------------------------------------


_T = TypeVar("_T")


def _user_oserror(exc: OSError, path: PathLike) -> OutputError:
    """``exc`` as an :class:`OutputError` (same errno) naming the user's ``path``, not a temporary file."""
    if exc.errno is None:
        return OutputError(f"{os.fspath(path)}: {exc}")
    return OutputError(exc.errno, exc.strerror, os.fspath(path))


def _fresh(parent: Path, name: str, create: Callable[[Path], _T]) -> tuple[_T, Path]:
    """``create(p)`` on a new hidden path ``parent/.name.XXXXXXXX.tmp``; ``create`` fails if ``p`` exists.

    Not tempfile.mkstemp/mkdtemp: they create mode 0600/0700 whatever the umask, and the file or
    directory made here becomes the output.
    """
    for _ in range(100):
        path = parent / f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            return create(path), path
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary name", os.fspath(parent / name))


def _create_file(path: Path) -> int:
    # 0o666 less the umask, as for any file a tool creates.
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)


def _create_dir(path: Path) -> None:
    os.mkdir(path, 0o777)  # 0o777 less the umask


def _write_atomic(path: PathLike, text: str | Iterable[str]) -> None:
    """Write ``text`` (a string, or pieces of one) to ``path`` through a temporary file in the same
    directory and ``os.replace``: an error or Ctrl-C while the pieces are made leaves no file."""
    target = Path(path)
    try:
        fd, tmp = _fresh(target.parent, target.name, _create_file)
    except OSError as exc:
        raise _user_oserror(exc, target) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            for piece in [text] if isinstance(text, str) else text:
                fh.write(piece)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _user_oserror(exc, target) from None
        raise


def _same_file(a: PathLike, b: PathLike) -> bool:
    """Whether ``a`` and ``b`` are the same existing file (through links, ``..`` and all)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False  # one does not exist


def _check_not_inputs(outputs: Iterable[PathLike], inputs: Iterable[PathLike]) -> None:
    """InvalidInputError if one of ``outputs`` is one of ``inputs``: tofly never overwrites its input."""
    ins = [i for i in inputs if i is not None]
    for out in outputs:
        for i in ins:
            if _same_file(out, i):
                raise InvalidInputError(
                    f"the output {os.fspath(out)} is the input {os.fspath(i)}: tofly does not overwrite its "
                    "input; choose another output"
                )


def _check_out_dir(out: PathLike, files: Iterable[str] = (), dirs: Iterable[str] = ()) -> None:
    """InvalidInputError if ``out`` is not a directory (when it exists), or if a directory is in the
    way of one of ``files`` or a non-directory in the way of one of ``dirs`` (names in ``out``).

    :func:`_staged_output` checks this on what it finally moves; calling it first fails fast.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"the output directory {out} exists and is not a directory")
    for name in files:
        if (out / name).is_dir():
            raise InvalidInputError(f"{out / name} is a directory: a file goes there")
    for name in dirs:
        if (out / name).exists() and not (out / name).is_dir():
            raise InvalidInputError(f"{out / name} exists and is not a directory: a directory goes there")


def _existing_ancestor(path: Path) -> Path:
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path


@contextlib.contextmanager
def _staged_output(out: PathLike, inputs: Iterable[PathLike] = ()) -> Iterator[Path]:
    """A fresh directory in which to build the output directory ``out``, moved into place on success.

    Nothing is written to ``out`` unless the body completes. Then every staged path is checked first
    (no directory where a file goes or the reverse, no input overwritten); if ``out`` does not exist,
    the staged directory is renamed to it (atomic), else each staged file replaces its namesake in
    ``out`` and other files are left alone. The staging directory is removed in any case. Files and
    directories get the modes that the umask gives.
    """
    out = Path(out)
    inputs = list(inputs)
    _check_out_dir(out)
    # Staged on the same file system as the result, so that the moves are renames.
    base = out if out.is_dir() else _existing_ancestor(out.parent)
    try:
        _, tmp = _fresh(base, out.name or "out", _create_dir)
    except OSError as exc:
        raise _user_oserror(exc, out) from None
    try:
        try:
            yield tmp
        except OSError as exc:  # say where the file was going, not where it was being built
            inside = exc.filename is not None and Path(os.fsdecode(exc.filename)).is_relative_to(tmp)
            if not inside:
                raise
            raise _user_oserror(exc, out / Path(os.fsdecode(exc.filename)).relative_to(tmp)) from None
        staged = sorted(tmp.rglob("*"))  # a directory before its contents
        for src in staged:
            rel = src.relative_to(tmp)
            _check_out_dir(out / rel.parent, dirs=[rel.name] if src.is_dir() else [],
                           files=[] if src.is_dir() else [rel.name])
        _check_not_inputs([out / s.relative_to(tmp) for s in staged if not s.is_dir()], inputs)
        if not out.exists():
            try:
                out.parent.mkdir(parents=True, exist_ok=True)
                os.replace(tmp, out)
            except OSError as exc:
                raise _user_oserror(exc, out) from None
            return
        for src in staged:
            dst = out / src.relative_to(tmp)
            try:
                if src.is_dir():
                    dst.mkdir(exist_ok=True)
                else:
                    os.replace(src, dst)
            except OSError as exc:
                raise _user_oserror(exc, dst) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _read_text(source: PathLike, what: str) -> str:
    """The UTF-8 text of a file (a byte-order mark dropped)."""
    name = repr(os.fspath(source))
    if len(name) > 4096:  # longer than any path (PATH_MAX): text taken for a path; cut it short
        name = name[:60] + "..."
    try:
        return Path(source).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InvalidInputError(f"cannot read {what} file {name}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"{what} file {name} is not UTF-8 text: {exc}") from None


def _finite(name: str, value: Any) -> float:
    """:func:`finite_float`, an integer beyond the float range included."""
    return finite_float(name, value)


# --------------------------------------------------------------------------------------------------
# QGC .plan
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SurveySpec:
    """The survey settings written into a QGC ``.plan`` ``ComplexItem`` (``complexItemType "survey"``).

    Parameters
    ----------
    polygon_enu : (K, 2) array_like
        Survey area in local ENU metres about the plan's origin, ``K >= 3`` vertices (open ring).
        Stored as a tuple of ``(x, y)`` tuples.
    camera : Camera
        The survey camera (QGC ``CameraCalc``).
    distance_to_surface : float
        Distance to the surface, m (QGC ``DistanceToSurface``, > 0).
    front_overlap, side_overlap : float
        Frontal and side overlaps, percent in [0, 100).
    angle_deg : float
        Grid angle, degrees; 0 = north-south transects, positive clockwise (QGC ``angle``).
    entry_location : int
        Start corner (QGC ``entryLocation``, >= 0).
    turnaround_distance : float, default 10.0
        Turnaround distance, m (QGC ``TurnAroundDistance``, >= 0).

    Raises
    ------
    InvalidInputError
        If a field is malformed (shape, NaN, out-of-range overlap, negative distance).
    """

    polygon_enu: Any
    camera: Camera
    distance_to_surface: float
    front_overlap: float
    side_overlap: float
    angle_deg: float
    entry_location: int
    turnaround_distance: float = 10.0

    def __post_init__(self) -> None:
        poly = _array("polygon_enu", self.polygon_enu, (None, 2), min_rows=3)
        object.__setattr__(self, "polygon_enu", tuple((float(x), float(y)) for x, y in poly))
        if not isinstance(self.camera, Camera):
            raise InvalidInputError(f"camera must be a tofly.survey.Camera, got {type(self.camera).__name__}")
        d = positive_float("distance_to_surface", self.distance_to_surface)
        object.__setattr__(self, "distance_to_surface", d)
        # Camera validates the overlaps (percent in [0, 100)).
        self.camera.lane_spacing(d, self.side_overlap)
        self.camera.trigger_distance(d, self.front_overlap)
        object.__setattr__(self, "front_overlap", float(self.front_overlap))
        object.__setattr__(self, "side_overlap", float(self.side_overlap))
        object.__setattr__(self, "angle_deg", _finite("angle_deg", self.angle_deg))
        entry = self.entry_location
        if isinstance(entry, bool) or not isinstance(entry, (int, np.integer)) or entry < 0:
            raise InvalidInputError(f"entry_location must be a non-negative integer, got {show(entry)}")
        object.__setattr__(self, "entry_location", int(entry))
        turn = _finite("turnaround_distance", self.turnaround_distance)
        if turn < 0.0:
            raise InvalidInputError(f"turnaround_distance must be >= 0, got {show(turn)}")
        object.__setattr__(self, "turnaround_distance", turn)


def _simple_items(
    points: np.ndarray, lat: np.ndarray, lon: np.ndarray, first_jump_id: int
) -> list[dict[str, Any]]:
    items = []
    for k, (p, la, lo) in enumerate(zip(points, lat, lon, strict=True)):
        z = float(p[2])
        items.append(
            {
                "AMSLAltAboveTerrain": None,
                "Altitude": z,
                "AltitudeMode": 1,
                "autoContinue": True,
                "command": _CMD_WAYPOINT,
                "doJumpId": first_jump_id + k,
                "frame": _FRAME_RELATIVE,
                "params": [0, 0, 0, None, float(la), float(lo), z],
                "type": "SimpleItem",
            }
        )
    return items


def _survey_item(
    spec: SurveySpec, items: list[dict[str, Any]], lat: np.ndarray, lon: np.ndarray, origin: tuple
) -> dict[str, Any]:
    poly = np.asarray(spec.polygon_enu, dtype=float)
    # The polygon lies at the origin's altitude, as Region.from_qgc_plan reads it.
    plat, plon = _latlon_at_height(poly[:, 0], poly[:, 1], np.full(len(poly), origin[2]), origin,
                                   "survey polygon vertex")
    cam = spec.camera
    d = spec.distance_to_surface
    side, frontal = cam.footprint(d)
    return {
        "type": "ComplexItem",
        "complexItemType": "survey",
        "version": 5,
        "angle": spec.angle_deg,
        "entryLocation": spec.entry_location,
        "flyAlternateTransects": False,
        "splitConcavePolygons": False,
        "polygon": [[float(a), float(b)] for a, b in zip(plat, plon, strict=True)],
        "TransectStyleComplexItem": {
            "version": 2,
            "TurnAroundDistance": spec.turnaround_distance,
            "CameraTriggerInTurnAround": True,
            "HoverAndCapture": False,
            "Refly90Degrees": False,
            "CameraShots": len(items),
            "VisualTransectPoints": [[float(a), float(b)] for a, b in zip(lat, lon, strict=True)],
            "Items": items,
            "CameraCalc": {
                "version": 2,
                "CameraName": cam.name or "Custom Camera",
                "DistanceMode": 1,
                "DistanceToSurface": d,
                # QGC stores the footprint reduced by the overlap: the trigger distance and the
                # lane spacing (its golden vector: 272.4 and 409.2).
                "AdjustedFootprintFrontal": cam.trigger_distance(d, spec.front_overlap),
                "AdjustedFootprintSide": cam.lane_spacing(d, spec.side_overlap),
                "ValueSetIsDistance": True,
                "ImageDensity": cam.gsd_cm_per_px(d),
                "FrontalOverlap": spec.front_overlap,
                "SideOverlap": spec.side_overlap,
                "SensorWidth": cam.sensor_width_mm,
                "SensorHeight": cam.sensor_height_mm,
                "ImageWidth": cam.image_width_px,
                "ImageHeight": cam.image_height_px,
                "FocalLength": cam.focal_length_mm,
                "Landscape": cam.landscape,
                "FixedOrientation": False,
                "MinTriggerInterval": cam.min_trigger_interval_s,
            },
        },
    }


def write_qgc_plan(
    path: PathLike | None,
    waypoints_enu: Any,
    origin: Sequence[float],
    *,
    cruise_speed: float,
    hover_speed: float | None = None,
    survey: SurveySpec | None = None,
) -> dict[str, Any]:
    """Build a QGroundControl ``.plan`` (JSON) for PX4 multirotors, and write it if ``path`` is given.

    Parameters
    ----------
    path : str, os.PathLike or None
        Output file; None only builds the plan. Written atomically.
    waypoints_enu : (N, 3) array_like
        Waypoints: ``x`` east, ``y`` north (ENU, m) and ``z`` altitude relative to home (m); see the
        module docstring. ``N >= 1``.
    origin : (lat, lon, alt_amsl)
        Geodetic origin and home, degrees and metres AMSL (``plannedHomePosition``).
    cruise_speed : float
        ``mission.cruiseSpeed``, m/s (> 0).
    hover_speed : float, optional
        ``mission.hoverSpeed``, m/s (> 0); default ``cruise_speed``.
    survey : SurveySpec, optional
        If given, the waypoints are written as the expanded ``Items`` of one survey ``ComplexItem``
        instead of bare ``SimpleItem`` s.

    Returns
    -------
    dict
        The plan object (what is written as JSON).

    Raises
    ------
    InvalidInputError
        On wrong shapes, NaN or inf, latitude/longitude out of range, non-positive speeds or a
        ``survey`` that is not a :class:`SurveySpec`. No file is written then.
    """
    points = _array("waypoints_enu", waypoints_enu, (None, 3))
    o = _origin(origin)
    cruise = positive_float("cruise_speed", cruise_speed)
    hover = cruise if hover_speed is None else positive_float("hover_speed", hover_speed)
    if survey is not None and not isinstance(survey, SurveySpec):
        raise InvalidInputError(f"survey must be a SurveySpec, got {type(survey).__name__}")
    lat, lon = _enu_to_latlon(points, o)
    simple = _simple_items(points, lat, lon, first_jump_id=1)
    items = simple if survey is None else [_survey_item(survey, simple, lat, lon, o)]
    plan = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "tofly",
        "mission": {
            "version": 2,
            "firmwareType": _FIRMWARE_PX4,
            "vehicleType": _VEHICLE_QUADROTOR,
            "cruiseSpeed": cruise,
            "hoverSpeed": hover,
            "plannedHomePosition": [o[0], o[1], o[2]],
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }
    if path is not None:
        try:
            text = json.dumps(plan, indent=4, allow_nan=False) + "\n"
        except ValueError as exc:  # pragma: no cover - inputs are validated finite
            raise InvalidInputError(f"plan is not valid JSON: {exc}") from exc
        _write_atomic(path, text)
    return plan


def _load_plan(source: Any) -> dict[str, Any]:
    if isinstance(source, dict):
        obj: Any = source
    else:
        if isinstance(source, str) and source.lstrip("\ufeff \t\r\n").startswith("{"):
            text = source
        elif isinstance(source, (str, os.PathLike)):
            text = _read_text(source, "QGC plan")
        else:
            raise InvalidInputError(
                f"expected a QGC plan dict, JSON text or path, got {type(source).__name__}"
            )
        obj = _parse_json(text, "QGC plan")
    if not isinstance(obj, dict) or obj.get("fileType") != "Plan":
        raise InvalidInputError('not a QGC plan: top level needs "fileType": "Plan"')
    return obj


def _item_point(item: dict[str, Any], home_alt: float) -> tuple[float, float, float] | None:
    """``(lat, lon, z_rel)`` of a waypoint ``SimpleItem``, or None for another command."""
    if item.get("command") != _CMD_WAYPOINT:
        return None
    params = item.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise InvalidInputError(f"SimpleItem params must be a list of 7 values, got {show(params)}")
    lat = _finite("waypoint latitude", params[4])
    lon = _finite("waypoint longitude", params[5])
    alt = _finite("waypoint altitude", params[6])
    frame = item.get("frame")
    if frame == _FRAME_RELATIVE:
        return lat, lon, alt
    if frame == _FRAME_GLOBAL:
        return lat, lon, alt - home_alt
    raise InvalidInputError(
        f"unsupported waypoint frame {show(frame)} (supported: 0 AMSL, 3 relative to home)"
    )


def read_qgc_plan(source: Any) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Read the waypoints of a QGroundControl ``.plan``.

    Waypoint ``SimpleItem`` s (command 16) are read in order, including the expanded ``Items`` of
    complex items such as surveys; other commands (takeoff, RTL, camera) are skipped.

    Parameters
    ----------
    source : dict, str or os.PathLike
        The plan object, its JSON text (a string starting with ``{``) or a path to it.

    Returns
    -------
    waypoints_enu : (N, 3) ndarray
        ``x`` east, ``y`` north (ENU, m) and ``z`` altitude relative to home, about the
        ``plannedHomePosition``.
    origin : (lat, lon, alt_amsl)
        The ``plannedHomePosition``.

    Raises
    ------
    InvalidInputError
        If the input is not a QGC plan, is malformed, has an unsupported waypoint frame, a complex
        item without expanded ``Items``, or no waypoint.
    """
    obj = _load_plan(source)
    mission = obj.get("mission")
    if not isinstance(mission, dict):
        raise InvalidInputError("QGC plan has no mission object")
    o = _origin(mission.get("plannedHomePosition"))
    items = mission.get("items")
    if not isinstance(items, list):
        raise InvalidInputError("QGC plan has no mission.items list")

    rows: list[tuple[float, float, float]] = []

    def visit(item: Any) -> None:
        if not isinstance(item, dict):
            raise InvalidInputError(f"mission item must be an object, got {show(item)}")
        kind = item.get("type")
        if kind == "SimpleItem":
            row = _item_point(item, o[2])
            if row is not None:
                rows.append(row)
        elif kind == "ComplexItem":
            transect = item.get("TransectStyleComplexItem")
            sub = transect.get("Items") if isinstance(transect, dict) else None
            if not isinstance(sub, list):
                name = item.get("complexItemType")
                raise InvalidInputError(f"complex item {show(name)} has no TransectStyleComplexItem.Items")
            for s in sub:
                visit(s)
        else:
            raise InvalidInputError(f"unknown mission item type {show(kind)}")

    for item in items:
        visit(item)
    if not rows:
        raise InvalidInputError("QGC plan has no waypoint (command 16)")
    arr = np.array(rows, dtype=float)
    return _latlon_to_enu(arr[:, 0], arr[:, 1], arr[:, 2], o), o


# --------------------------------------------------------------------------------------------------
# QGC WPL 110
# --------------------------------------------------------------------------------------------------


def _wpl_line(seq: int, current: int, frame: int, lat: float, lon: float, alt: float) -> str:
    fields = [str(seq), str(current), str(frame), str(_CMD_WAYPOINT), "0", "0", "0", "0"]
    fields += [f"{lat:.17g}", f"{lon:.17g}", f"{alt:.17g}", "1"]
    return "\t".join(fields)


def write_wpl(path: PathLike | None, waypoints_enu: Any, origin: Sequence[float]) -> str:
    """Build a ``QGC WPL 110`` mission (Mission Planner, mavros), and write it if ``path`` is given.

    The first line is the header; then one tab-separated item per line,
    ``seq current frame command p1 p2 p3 p4 lat lon alt autocontinue``. Item 0 is the home
    (``current 1``, frame 0 = AMSL altitude); the waypoints follow with frame 3 (altitude relative to
    home) and command 16. Numbers are written with 17 significant digits so they read back exactly.

    Parameters
    ----------
    path : str, os.PathLike or None
        Output file; None only builds the text. Written atomically.
    waypoints_enu : (N, 3) array_like
        ``x`` east, ``y`` north (ENU, m), ``z`` altitude relative to home (m); ``N >= 1``.
    origin : (lat, lon, alt_amsl)
        Geodetic origin and home.

    Returns
    -------
    str
        The file text.

    Raises
    ------
    InvalidInputError
        On wrong shapes, NaN or inf, or latitude/longitude out of range. No file is written then.
    """
    points = _array("waypoints_enu", waypoints_enu, (None, 3))
    o = _origin(origin)
    lat, lon = _enu_to_latlon(points, o)
    lines = [_WPL_HEADER, _wpl_line(0, 1, _FRAME_GLOBAL, o[0], o[1], o[2])]
    for k, (p, la, lo) in enumerate(zip(points, lat, lon, strict=True), start=1):
        lines.append(_wpl_line(k, 0, _FRAME_RELATIVE, float(la), float(lo), float(p[2])))
    text = "\n".join(lines) + "\n"
    if path is not None:
        _write_atomic(path, text)
    return text


def read_wpl(source: PathLike) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Read a ``QGC WPL 110`` mission.

    Item 0 is the home and gives the origin. Waypoints (command 16) in frame 3 (relative to home) or
    frame 0 (AMSL) are read; other commands are skipped.

    Parameters
    ----------
    source : str or os.PathLike
        The file text (a string starting with ``QGC WPL``) or a path to it.

    Returns
    -------
    waypoints_enu : (N, 3) ndarray
        ``x`` east, ``y`` north (ENU, m), ``z`` altitude relative to home.
    origin : (lat, lon, alt_amsl)
        The home item.

    Raises
    ------
    InvalidInputError
        If the header is not ``QGC WPL 110``, a line is malformed, a waypoint frame is unsupported or
        there is no waypoint.
    """
    if isinstance(source, str) and source.startswith("QGC WPL"):
        text = source
    elif isinstance(source, (str, os.PathLike)):
        text = _read_text(source, "WPL")
    else:
        raise InvalidInputError(f"expected WPL text or a path, got {type(source).__name__}")
    lines = [(k, ln) for k, ln in enumerate(text.splitlines(), start=1) if ln.strip()]
    if not lines or lines[0][1].strip() != _WPL_HEADER:
        raise InvalidInputError(f"not a WPL file: the first line must be {_WPL_HEADER!r}")
    parsed = []
    for k, ln in lines[1:]:
        fields = ln.split()
        if len(fields) != 12:
            raise InvalidInputError(f"WPL line {k} needs 12 fields, got {len(fields)}: {show(ln)}")
        try:
            ints = [int(fields[i]) for i in (0, 1, 2, 3)]
            lat, lon, alt = (float(fields[i]) for i in (8, 9, 10))
        except ValueError:
            raise InvalidInputError(
                f"WPL line {k}: fields 1-4 must be integers and 9-11 numbers: {show(ln)}"
            ) from None
        parsed.append((ints, lat, lon, alt))
    if not parsed or parsed[0][0][0] != 0:
        raise InvalidInputError("WPL file has no home item (seq 0)")
    _, hlat, hlon, halt = parsed[0]
    o = _origin((hlat, hlon, halt))
    rows = []
    for (_seq, _cur, frame, command), lat, lon, alt in parsed[1:]:
        if command != _CMD_WAYPOINT:
            continue
        _finite("waypoint altitude", alt)
        if frame == _FRAME_RELATIVE:
            rows.append((lat, lon, alt))
        elif frame == _FRAME_GLOBAL:
            rows.append((lat, lon, alt - o[2]))
        else:
            raise InvalidInputError(f"unsupported WPL waypoint frame {frame} (supported: 0, 3)")
    if not rows:
        raise InvalidInputError("WPL file has no waypoint (command 16)")
    arr = np.array(rows, dtype=float)
    return _latlon_to_enu(arr[:, 0], arr[:, 1], arr[:, 2], o), o


# --------------------------------------------------------------------------------------------------
# Sampled trajectories
# --------------------------------------------------------------------------------------------------


def _sample_arrays(sample: Any, thrust: bool) -> dict[str, np.ndarray]:
    names = ["time", "position", "velocity", "acceleration"] + (["thrust"] if thrust else [])
    out: dict[str, np.ndarray] = {}
    for name in names:
        if not hasattr(sample, name):
            raise InvalidInputError(f"sample has no attribute {name!r}")
        shape: tuple[int | None, ...] = (None,) if name == "time" else (None, 3)
        out[name] = _array(f"sample.{name}", getattr(sample, name), shape)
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

    _write_atomic(path, pieces())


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
    _write_atomic(path, json.dumps(obj, allow_nan=False) + "\n")
