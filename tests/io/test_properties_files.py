"""Property tests of the file readers and writers: QGC ``.plan`` and ``QGC WPL 110`` missions, sampled
trajectories as CSV and JSON (``tofly.io``) and survey regions from GeoJSON, KML and ``.plan``
(``tofly.survey.Region``). The contract: a verified result or a typed error, and a failed write leaves
no file behind (``properties``).

Round trips are checked against the documented accuracy ("writing then reading gives the same
coordinates to well below a micrometre", tofly.io.geodesy); region vertices against pymap3d's own
``geodetic2enu`` of the coordinates written into the file (the documented conversion, regions.py).
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pymap3d
import pytest
import tofly
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from properties import (
    MALFORMED_VECTORS,
    NO_SHRINK,
    NOT_A_NUMBER,
    NOT_POSITIVE,
    breaches,
    call,
    log_uniform,
    malformed_vectors,
    must,
    no_new_files,
)
from tofly import io as tio
from tofly.survey import Camera, Region

#: The documented round-trip accuracy of the mission formats, m ("well below a micrometre").
ROUND_TRIP_TOL = 1e-6

# Hypothesis runs each example in the same directory, so every test cleans up after itself.
FILE_SETTINGS = settings(suppress_health_check=[HealthCheck.function_scoped_fixture])

QX1 = Camera(23.2, 15.4, 5456, 3632, 16.0, name="Sony ILCE-QX1")


def _breaches_and_leftovers(label: str, thunk: Any, d: Path) -> list[str]:
    """The contract breaches of one call on malformed input, and any file a refused write left in ``d``."""
    found = breaches([(label, thunk)])
    left = sorted(p.name for p in d.iterdir())
    if left and not any(": accepted," in f for f in found):  # an accepted write leaves its file, rightly
        found.append(f"{label}: refused, but left {left} behind")
    _clear(d)
    return found


def _clear(d: Path) -> None:
    for p in d.iterdir():
        if p.is_dir():
            for q in p.iterdir():
                q.unlink()
            p.rmdir()
        else:
            p.unlink()


# --------------------------------------------------------------------------------------------------
# Strategies

origins = st.tuples(st.floats(-89.0, 89.0), st.floats(-180.0, 180.0), st.floats(-400.0, 9000.0))


@st.composite
def enu_waypoints(draw: st.DrawFn) -> np.ndarray:
    """1 to 8 waypoints within 1 m to 100 km of the origin, altitudes −100 m to 5 km above home."""
    n = draw(st.integers(1, 8))
    radius = draw(log_uniform(0, 5))
    xy = np.array([[draw(st.floats(-1, 1)) * radius, draw(st.floats(-1, 1)) * radius] for _ in range(n)])
    z = np.array([draw(st.floats(-100.0, 5000.0)) for _ in range(n)])
    return np.column_stack([xy, z])


@st.composite
def star_polygons(draw: st.DrawFn) -> np.ndarray:
    """A simple polygon (star-shaped about the origin), 3 to 12 vertices, 1 m to 10 km across."""
    k = draw(st.integers(3, 12))
    size = draw(log_uniform(0, 4))
    angles = np.sort(np.array(draw(st.lists(st.floats(0, 1), min_size=k, max_size=k, unique=True))))
    gaps = np.diff(np.concatenate([angles, [angles[0] + 1]]))
    # Each angular gap under half a turn keeps the origin inside, so the polygon is simple and non-flat.
    if np.max(gaps) >= 0.45 or np.min(gaps) < 1e-3:
        angles = (np.arange(k) + 0.5) / k
    radii = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=k, max_size=k))) * size
    t = 2 * np.pi * angles
    return np.column_stack([radii * np.cos(t), radii * np.sin(t)])


def _to_lonlat(poly: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    lat, lon, _ = pymap3d.enu2geodetic(poly[:, 0], poly[:, 1], np.zeros(len(poly)), *origin)
    return np.column_stack([lon, lat])


def _expected_enu(lonlat: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """The documented conversion: pymap3d.geodetic2enu of each vertex at the origin's altitude."""
    e, n, _ = pymap3d.geodetic2enu(lonlat[:, 1], lonlat[:, 0], np.full(len(lonlat), origin[2]), *origin)
    return np.column_stack([e, n])


def _exterior(region: Region) -> np.ndarray:
    return np.asarray(region.geometry.exterior.coords)[:-1]


# --------------------------------------------------------------------------------------------------
# Mission files: write, read back


@FILE_SETTINGS
@given(enu_waypoints(), origins, st.floats(0.1, 30.0), st.sampled_from(["path", "str", "dict", "text"]))
@example(np.array([[1000.0, -2000.0, 50.0], [0.0, 0.0, 0.0]]), (47.397742, 8.545594, 488.0), 5.0, "path")
def test_qgc_plan_round_trip(tmp_path, wp, origin, speed, how):
    _clear(tmp_path)
    path = tmp_path / "m.plan"
    out = call(tio.write_qgc_plan, path, wp, origin, cruise_speed=speed)
    if not out.ok:
        # Only waypoints beyond the pole or the antimeridian of the geodetic range may be refused.
        assert isinstance(out.error, tofly.InvalidInputError), out.error
        assert not any(tmp_path.iterdir()), "a refused write left a file"
        return
    assert json.loads(path.read_text(encoding="utf-8")) == out.value, "the file is not the plan returned"
    source = {"path": path, "str": str(path), "dict": out.value, "text": path.read_text(encoding="utf-8")}[
        how
    ]
    back, o = must(tio.read_qgc_plan, source)
    assert o == tuple(float(x) for x in origin)
    assert back.shape == wp.shape
    err = float(np.max(np.abs(back - wp)))
    assert err <= ROUND_TRIP_TOL, f"read back {err:.3e} m from what was written (origin {origin})"


@FILE_SETTINGS
@given(enu_waypoints(), origins, st.sampled_from(["path", "text"]))
def test_wpl_round_trip(tmp_path, wp, origin, how):
    _clear(tmp_path)
    path = tmp_path / "m.waypoints"
    out = call(tio.write_wpl, path, wp, origin)
    if not out.ok:
        assert isinstance(out.error, tofly.InvalidInputError), out.error
        assert not any(tmp_path.iterdir()), "a refused write left a file"
        return
    assert path.read_text(encoding="utf-8") == out.value
    back, o = must(tio.read_wpl, path if how == "path" else out.value)
    assert o == tuple(float(x) for x in origin)
    err = float(np.max(np.abs(back - wp)))
    assert err <= ROUND_TRIP_TOL, f"read back {err:.3e} m from what was written (origin {origin})"


@settings(NO_SHRINK, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(malformed_vectors())
def test_mission_writers_reject_malformed_input_and_write_nothing(tmp_path, bad_component):
    """Every fixed malformed value of every argument of both writers (each example checks them all)."""
    _clear(tmp_path)
    wp = np.array([[0.0, 0.0, 10.0], [5.0, 5.0, 10.0]])
    origin = (47.0, 8.0, 400.0)
    bad_waypoints = [
        None, "abc", [], np.zeros((0, 3)), np.zeros((2, 2)), np.zeros((2, 3, 1)), [[0, 0, np.nan]],
        [[0, 0, np.inf]],
        np.zeros((2, 3), dtype=complex) + 1j, np.zeros((2, 3), dtype=np.complex64), [[0, 0, 1j]],
        np.array([["0", "0", "0"]]), [[0, 0, 10**400]], [[1e300, 0, 0]], [[0, 2.1e7, 0]],
    ]  # fmt: skip
    bad_origins = MALFORMED_VECTORS + [
        bad_component,
        (91.0, 0.0, 0.0),
        (-90.5, 0.0, 0.0),
        (0.0, 181.0, 0.0),
        (0.0, -360.0, 0.0),
        (47.0, 8.0),
        (True, 8.0, 0.0),
        (47.0, 8.0, 10**400),
    ]
    plan_path, wpl_path = tmp_path / "m.plan", tmp_path / "m.waypoints"
    cases = []
    for w in bad_waypoints:
        cases += [
            (
                f"write_qgc_plan(waypoints={w!r:.50})",
                lambda w=w: tio.write_qgc_plan(plan_path, w, origin, cruise_speed=5.0),
            ),
            (f"write_wpl(waypoints={w!r:.50})", lambda w=w: tio.write_wpl(wpl_path, w, origin)),
        ]
    for o in bad_origins:
        cases += [
            (
                f"write_qgc_plan(origin={o!r:.50})",
                lambda o=o: tio.write_qgc_plan(plan_path, wp, o, cruise_speed=5.0),
            ),
            (f"write_wpl(origin={o!r:.50})", lambda o=o: tio.write_wpl(wpl_path, wp, o)),
        ]
    for v in NOT_A_NUMBER + NOT_POSITIVE:
        cases.append(
            (
                f"write_qgc_plan(cruise_speed={v!r})",
                lambda v=v: tio.write_qgc_plan(plan_path, wp, origin, cruise_speed=v),
            )
        )
        if v is not None:  # hover_speed=None is the documented default (the cruise speed)
            cases.append(
                (
                    f"write_qgc_plan(hover_speed={v!r})",
                    lambda v=v: tio.write_qgc_plan(
                        plan_path, wp, origin, cruise_speed=5.0, hover_speed=v
                    ),
                )
            )
    for v in ["survey", 1, {}, QX1]:
        cases.append(
            (
                f"write_qgc_plan(survey={v!r:.50})",
                lambda v=v: tio.write_qgc_plan(plan_path, wp, origin, cruise_speed=5.0, survey=v),
            )
        )
    found = []
    for label, thunk in cases:
        found += _breaches_and_leftovers(label, thunk, tmp_path)
    assert not found, "contract broken on malformed input (InvalidInputError, no file):\n  " + "\n  ".join(
        found
    )


@pytest.mark.parametrize("where", ["missing_dir", "is_dir", "empty"])
@pytest.mark.parametrize("fmt", ["plan", "wpl", "csv", "json"])
def test_writers_to_an_impossible_path_raise_a_typed_error_and_write_nothing(tmp_path, fmt, where):
    _clear(tmp_path)
    (tmp_path / "adir").mkdir()
    path: Any = {"missing_dir": tmp_path / "no" / "such" / "f.out", "is_dir": tmp_path / "adir", "empty": ""}[
        where
    ]
    wp = np.array([[0.0, 0.0, 10.0], [5.0, 5.0, 10.0]])
    sample = SimpleNamespace(time=np.array([0.0, 1.0]), position=wp, velocity=wp, acceleration=wp, thrust=wp)
    with no_new_files(tmp_path):
        out = call(
            {
                "plan": lambda: tio.write_qgc_plan(path, wp, (47.0, 8.0, 0.0), cruise_speed=5.0),
                "wpl": lambda: tio.write_wpl(path, wp, (47.0, 8.0, 0.0)),
                "csv": lambda: tio.write_trajectory_csv(path, sample, thrust=True),
                "json": lambda: tio.write_trajectory_json(path, sample),
            }[fmt]
        )
    assert not out.ok, f"writing to {path!r} succeeded"
    assert not any((tmp_path / "adir").iterdir())


# --------------------------------------------------------------------------------------------------
# Readers on hostile bytes


def _valid_plan_text() -> str:
    return json.dumps(
        tio.write_qgc_plan(
            None, [[0.0, 0.0, 10.0], [50.0, 20.0, 12.0]], (47.0, 8.0, 400.0), cruise_speed=5.0
        )
    )


def _valid_wpl_text() -> str:
    return tio.write_wpl(None, [[0.0, 0.0, 10.0], [50.0, 20.0, 12.0]], (47.0, 8.0, 400.0))


_GEOJSON = json.dumps(
    {
        "type": "Feature",
        "geometry": {
            "type": "Polygon",
            "coordinates": [[[8.0, 47.0], [8.001, 47.0], [8.001, 47.001], [8.0, 47.001], [8.0, 47.0]]],
        },
    }
)
_KML = (
    '<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><Polygon>'
    "<outerBoundaryIs><LinearRing><coordinates>8,47 8.001,47 8.001,47.001 8,47.001 8,47</coordinates>"
    "</LinearRing></outerBoundaryIs></Polygon></Placemark></kml>"
)


@st.composite
def hostile_bytes(draw: st.DrawFn, valid: str) -> bytes:
    """Garbage, or a valid file spoiled: truncated, a BOM, other encodings, huge or non-finite numbers,
    deep nesting, stray bytes, entity expansion."""
    kind = draw(
        st.sampled_from(
            [
                "random",
                "truncate",
                "bom",
                "utf16",
                "latin1",
                "huge_int",
                "non_finite",
                "deep",
                "splice",
                "entities",
                "empty",
                "nul",
            ]
        )
    )
    raw = valid.encode("utf-8")
    if kind == "random":
        return draw(st.binary(max_size=300))
    if kind == "truncate":
        return raw[: draw(st.integers(0, max(len(raw) - 1, 0)))]
    if kind == "bom":
        return b"\xef\xbb\xbf" + raw
    if kind == "utf16":
        return valid.encode("utf-16")
    if kind == "latin1":
        return raw.replace(b"0", b"\xe9", 1)
    if kind in ("huge_int", "non_finite"):
        new = (
            (b"1" + b"0" * draw(st.sampled_from([309, 400, 5000])))
            if kind == "huge_int"
            else draw(
                st.sampled_from([b"NaN", b"Infinity", b"-Infinity", b"1e999", b"nan", b"inf", b"-1e400"])
            )
        )
        digits = [i for i, c in enumerate(raw) if chr(c).isdigit()]
        i = draw(st.sampled_from(digits)) if digits else 0
        j = i
        while j < len(raw) and (chr(raw[j]).isdigit() or raw[j] in b".-eE"):
            j += 1
        return raw[:i] + new + raw[j:]
    if kind == "deep":
        depth = draw(st.sampled_from([1000, 100_000]))
        inner = b"[" * depth + b"]" * depth
        return raw.replace(b"[", inner + b", [", 1) if draw(st.booleans()) else inner
    if kind == "splice":
        i = draw(st.integers(0, len(raw)))
        return raw[:i] + draw(st.binary(min_size=1, max_size=20)) + raw[i:]
    if kind == "entities":
        bomb = (
            '<?xml version="1.0"?><!DOCTYPE k [<!ENTITY a "'
            + "x" * 100
            + '">'
            + "".join(
                f'<!ENTITY {n} "{("&" + p + ";") * 10}">' for p, n in zip("abcdefg", "bcdefgh", strict=True)
            )
            + "]><kml>&h;</kml>"
        )
        return bomb.encode()
    if kind == "nul":
        return raw.replace(b",", b"\x00", 1)
    return b""


def _check_waypoints_result(value: Any) -> None:
    wp, origin = value
    assert isinstance(wp, np.ndarray) and wp.ndim == 2 and wp.shape[1] == 3 and len(wp) >= 1
    assert np.all(np.isfinite(wp))
    assert len(origin) == 3 and all(np.isfinite(origin)) and abs(origin[0]) <= 90 and abs(origin[1]) <= 180


@FILE_SETTINGS
@given(st.data(), st.sampled_from(["plan", "wpl"]))
def test_mission_readers_on_hostile_bytes(tmp_path, data, fmt):
    _clear(tmp_path)
    raw = data.draw(hostile_bytes(_valid_plan_text() if fmt == "plan" else _valid_wpl_text()))
    path = tmp_path / ("m.plan" if fmt == "plan" else "m.waypoints")
    path.write_bytes(raw)
    reader = tio.read_qgc_plan if fmt == "plan" else tio.read_wpl
    sources: list[Any] = [path, str(path)]
    try:
        text = raw.decode("utf-8")
        if text.startswith("{" if fmt == "plan" else "QGC WPL"):
            sources.append(text)
        if fmt == "plan":
            sources.append(json.loads(text))  # the parsed object, when it parses
    except (UnicodeDecodeError, ValueError, RecursionError):
        pass
    for source in sources:
        out = call(reader, source)
        if out.ok:
            _check_waypoints_result(out.value)


@given(st.data(), st.sampled_from(["geojson", "kml", "plan"]))
def test_region_readers_on_hostile_text(data, fmt):
    valid = {"geojson": _GEOJSON, "kml": _KML, "plan": _qgc_survey_text()}[fmt]
    raw = data.draw(hostile_bytes(valid))
    text = raw.decode("utf-8", errors=data.draw(st.sampled_from(["replace", "surrogateescape", "ignore"])))
    reader = {"geojson": Region.from_geojson, "kml": Region.from_kml, "plan": Region.from_qgc_plan}[fmt]
    sources: list[Any] = [text]
    if fmt != "kml":
        try:
            sources.append(json.loads(text))
        except (ValueError, RecursionError):
            pass
    for source in sources:
        out = call(reader, source)
        if out.ok:
            assert out.value.area > 0


_MALFORMED_REGION_SOURCES: list[Any] = [
    None,
    1,
    1.5,
    b"{}",
    Path("field.kml"),
    Path("/nonexistent/field.geojson"),
    ["a"],
    (),
    object(),
    np.zeros(3),
    {"type": "Polygon"},
    {"type": "Polygon", "coordinates": 1},
    {"type": "Polygon", "coordinates": [[[8, 47], [8.1, 47]]]},
    {"type": "Polygon", "coordinates": [[]]},
    {"type": "Polygon", "coordinates": [[["8", "47"], ["8.1", "47"], ["8.1", "47.1"]]]},
    {"type": "Polygon", "coordinates": [[[8, 47], [8.1, 47], [8.1, 10**400]]]},
    {"type": "Polygon", "coordinates": [[[8, 47], [8.1, 47], [8.1, 1j]]]},
    {"type": "Polygon", "coordinates": [[[True, False], [True, True], [False, True]]]},
    {"type": "FeatureCollection", "features": [None, 1, {"geometry": []}]},
    {"type": "FeatureCollection"},
    {
        "mission": {
            "items": [{"complexItemType": "survey", "polygon": [[47, 8], [47.1, 8], [47.1, 8.1]]}],
            "plannedHomePosition": [47, 8, 10**400],
        }
    },
    {"mission": {"items": [{"complexItemType": "survey", "polygon": None}]}},
]


@pytest.mark.parametrize("bad", _MALFORMED_REGION_SOURCES)
@pytest.mark.parametrize("fmt", ["geojson", "kml", "plan"])
def test_region_readers_on_malformed_objects(fmt, bad):
    reader = {"geojson": Region.from_geojson, "kml": Region.from_kml, "plan": Region.from_qgc_plan}[fmt]
    out = call(reader, bad)
    if out.ok:
        assert out.value.area > 0


# --------------------------------------------------------------------------------------------------
# Regions: read what was written


def _qgc_survey_text(
    poly: np.ndarray | None = None, origin: tuple[float, float, float] = (47.0, 8.0, 400.0)
) -> str:
    poly = np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 40.0], [0.0, 40.0]]) if poly is None else poly
    spec = tio.SurveySpec(
        polygon_enu=poly,
        camera=QX1,
        distance_to_surface=50.0,
        front_overlap=70.0,
        side_overlap=70.0,
        angle_deg=0.0,
        entry_location=0,
    )
    return json.dumps(tio.write_qgc_plan(None, [[0.0, 0.0, 50.0]], origin, cruise_speed=5.0, survey=spec))


@given(
    star_polygons(),
    origins,
    st.booleans(),
    st.booleans(),
    st.sampled_from(["Polygon", "Feature", "Collection", "Multi"]),
)
def test_geojson_region_is_the_documented_conversion(poly, origin, closed, as_text, wrapper):
    lonlat = _to_lonlat(poly, origin)
    ring = lonlat.tolist() + ([lonlat[0].tolist()] if closed else [])
    geom: dict[str, Any] = {"type": "Polygon", "coordinates": [ring]}
    if wrapper == "Multi":
        geom = {"type": "MultiPolygon", "coordinates": [[ring]]}
    obj: dict[str, Any] = {
        "Polygon": geom,
        "Multi": geom,
        "Feature": {"type": "Feature", "geometry": geom},
        "Collection": {"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": geom}]},
    }[wrapper]
    region = must(Region.from_geojson, json.dumps(obj) if as_text else obj, origin=origin)
    assert region.origin == tuple(float(x) for x in origin)
    want = _expected_enu(lonlat, origin)
    # The same pymap3d call on the same numbers (JSON keeps floats exactly): rounding only; 1e-6 m.
    assert np.max(np.abs(_exterior(region) - want)) <= ROUND_TRIP_TOL


@given(
    star_polygons(),
    origins,
    st.sampled_from(["", "kml:", "default"]),
    st.sampled_from([" ", "\n", "\t ", "\r\n  "]),
    st.booleans(),
    st.booleans(),
    st.booleans(),
)
def test_kml_region_is_the_documented_conversion(poly, origin, ns, sep, with_alt, declaration, multi):
    lonlat = _to_lonlat(poly, origin)
    tuples = sep.join(f"{float(lo)!r},{float(la)!r}" + (",12.5" if with_alt else "") for lo, la in lonlat)
    p = "kml:" if ns == "kml:" else ""
    body = (
        f"<{p}Polygon><{p}outerBoundaryIs><{p}LinearRing><{p}coordinates>{sep}{tuples}{sep}</{p}coordinates>"
        f"</{p}LinearRing></{p}outerBoundaryIs></{p}Polygon>"
    )
    if multi:
        body = f"<{p}MultiGeometry>{body}</{p}MultiGeometry>"
    xmlns = {
        "": "",
        "kml:": ' xmlns:kml="http://www.opengis.net/kml/2.2"',
        "default": ' xmlns="http://www.opengis.net/kml/2.2"',
    }[ns]
    text = (
        '<?xml version="1.0" encoding="UTF-8"?>\n' if declaration else ""
    ) + f"<{p}kml{xmlns}><{p}Document><{p}Placemark>{body}</{p}Placemark></{p}Document></{p}kml>"
    region = must(Region.from_kml, text, origin=origin)
    want = _expected_enu(lonlat, origin)
    assert np.max(np.abs(_exterior(region) - want)) <= ROUND_TRIP_TOL


@given(star_polygons(), origins)
def test_qgc_plan_region_reads_the_written_survey_polygon(poly, origin):
    out = call(_qgc_survey_text, poly, origin)
    if not out.ok:
        assert isinstance(out.error, tofly.InvalidInputError)
        return
    region = must(Region.from_qgc_plan, out.value)
    # tofly.io.geodesy: "the survey polygon ... reads back with Region.from_qgc_plan to the same x, y".
    assert np.max(np.abs(_exterior(region) - poly)) <= ROUND_TRIP_TOL


# --------------------------------------------------------------------------------------------------
# Sampled trajectories


_FLOATS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1.7976931348623157e308]),
)


@st.composite
def samples(draw: st.DrawFn) -> SimpleNamespace:
    n = draw(st.integers(1, 12))

    def rows(k: int) -> np.ndarray:
        return np.array(draw(st.lists(_FLOATS, min_size=n * k, max_size=n * k))).reshape(n, k)

    return SimpleNamespace(
        time=rows(1)[:, 0], position=rows(3), velocity=rows(3), acceleration=rows(3), thrust=rows(3)
    )


@FILE_SETTINGS
@given(samples(), st.booleans())
def test_trajectory_csv_round_trips_exactly(tmp_path, s, thrust):
    _clear(tmp_path)
    path = tmp_path / "t.csv"
    must(tio.write_trajectory_csv, path, s, thrust=thrust)
    lines = path.read_text(encoding="utf-8").splitlines()
    cols = ["t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"] + (
        ["ux", "uy", "uz"] if thrust else []
    )
    assert lines[0] == ",".join(cols)
    table = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    want = np.column_stack([s.time, s.position, s.velocity, s.acceleration] + ([s.thrust] if thrust else []))
    # %.17g reads back exactly (tofly.io.samples): bitwise equality, signed zeros aside.
    assert table.shape == want.shape and np.array_equal(table, want)


@FILE_SETTINGS
@given(samples())
def test_trajectory_json_round_trips_exactly(tmp_path, s):
    _clear(tmp_path)
    path = tmp_path / "t.json"
    must(tio.write_trajectory_json, path, s)
    obj = json.loads(path.read_text(encoding="utf-8"))
    assert np.array_equal(np.array(obj["t"]), s.time)
    for name in ("position", "velocity", "acceleration", "thrust"):
        assert np.array_equal(np.array(obj[name]), getattr(s, name)), name


@settings(NO_SHRINK, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(samples(), st.data())
def test_trajectory_writers_reject_malformed_samples_and_write_nothing(tmp_path, s, data):
    """Each array of the sample spoiled in each way (NaN, inf, too short, complex, strings, one more axis,
    None, missing): InvalidInputError and no file, for both writers."""
    _clear(tmp_path)
    n = len(s.time)
    found = []
    for name in ("time", "position", "velocity", "acceleration", "thrust"):
        arr = np.array(getattr(s, name), dtype=float)
        k = data.draw(st.integers(0, arr.size - 1), label=f"{name} index")
        nan, inf = arr.copy(), arr.copy()
        nan.flat[k], inf.flat[k] = np.nan, -np.inf
        spoils: dict[str, Any] = {
            "nan": nan,
            "inf": inf,
            "short": arr[: n - 1],
            "complex": arr + 1j,
            "str": arr.astype(str),
            "3d": arr[..., None],
            "none": None,
            "missing": ...,
        }
        for how, value in spoils.items():
            spoiled = SimpleNamespace(**vars(s))
            if how == "missing":
                delattr(spoiled, name)
            else:
                setattr(spoiled, name, value)
            for fmt, write in (
                ("csv", lambda x: tio.write_trajectory_csv(tmp_path / "t.csv", x, thrust=True)),
                ("json", lambda x: tio.write_trajectory_json(tmp_path / "t.json", x)),
            ):
                label = f"write_trajectory_{fmt}(sample with {name} {how})"
                found += _breaches_and_leftovers(label, lambda w=write, x=spoiled: w(x), tmp_path)
    assert not found, "contract broken on malformed samples (InvalidInputError, no file):\n  " + "\n  ".join(
        found
    )
