"""``tofly survey``: from a region and a camera to a minimum-time survey flight and its exports."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from . import formats
from ._validate import show
from .errors import InvalidInputError
from .planner import plan
from .survey import Camera, Region, blur_speed_cap, facade, lawnmower, layers, orbit, spiral
from .survey.quality import survey_quality

#: Cameras known by name (QGC's figures for the same models).
CAMERAS = {
    "sony-ilce-qx1": Camera(23.2, 15.4, 5456, 3632, 16.0, name="Sony ILCE-QX1"),
}

#: The files that ``tofly survey`` writes into ``--out`` (and ``report/`` with ``--report``).
OUTPUTS = ("survey.plan", "survey.waypoints", "trajectory.csv", "trajectory.json", "survey.png",
           "summary.json")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``tofly survey`` on the CLI's subparsers."""
    p = sub.add_parser("survey", help="plan a minimum-time survey flight over a region")
    p.add_argument("region", help="GeoJSON (.geojson/.json), KML, QGC .plan, or a CSV of ENU x, y rows")
    p.add_argument("--camera", default="sony-ilce-qx1",
                   help=f"a name ({', '.join(CAMERAS)}) or SENSOR_W,SENSOR_H,IMAGE_W,IMAGE_H,FOCAL (mm, px)")
    h = p.add_mutually_exclusive_group(required=True)
    h.add_argument("--altitude", type=float, help="distance to surface, m")
    h.add_argument("--gsd", type=float, help="ground sampling distance, cm/px")
    p.add_argument("--overlap", type=float, nargs=2, default=(70.0, 70.0), metavar=("FRONT", "SIDE"),
                   help="frontal and side overlap, %% (default 70 70, QGC's)")
    patterns = ("lawnmower", "spiral", "orbit", "layers", "facade")
    p.add_argument("--pattern", choices=patterns, default="lawnmower")
    p.add_argument("--center", type=float, nargs=2, metavar=("E", "N"), help="orbit: centre, m")
    p.add_argument("--radius", type=float, help="orbit: radius, m")
    p.add_argument("--layer-altitudes", type=float, nargs="+", help="layers: altitudes of the layers, m")
    p.add_argument("--wall", type=float, nargs=4, metavar=("E1", "N1", "E2", "N2"), help="facade: wall")
    p.add_argument("--heights", type=float, nargs=2, metavar=("MIN", "MAX"), help="facade: height range, m")
    p.add_argument("--angle", type=float, default=0.0, help="grid angle, degrees clockwise from north")
    p.add_argument("--entry", type=int, default=0, choices=range(4), help="entry corner 0..3")
    p.add_argument("--accel-max", type=float, default=10.5, help="thrust bound, m/s² (default 10.5)")
    p.add_argument("--gravity", type=float, default=9.8, help="gravity, m/s² (default 9.8)")
    p.add_argument("--cruise-speed", type=float, default=5.0, help="QGC cruise speed for its time estimate")
    p.add_argument("--exposure", type=float, default=None, help="exposure time, s (sets a blur speed cap)")
    p.add_argument("--blur-px", type=float, default=1.0, help="allowed motion blur, px (default 1)")
    p.add_argument("--origin", type=float, nargs=3, default=None, metavar=("LAT", "LON", "ALT"),
                   help="geodetic origin for ENU input (default: the region's own, or 0 0 0)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.add_argument("--method", choices=("optimal", "pmp", "nlp"), default="optimal",
                   help="waypoint-velocity method of tofly.plan (default optimal)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--report", action="store_true",
                   help="also write `tofly report`'s comparison (minimum snap, NLP, PMP, optimal) for these "
                        "capture points into OUT/report/")
    p.set_defaults(func=run)


def _camera(spec: str) -> Camera:
    if spec in CAMERAS:
        return CAMERAS[spec]
    parts = spec.split(",")
    if len(parts) != 5:
        raise InvalidInputError(
            f"unknown camera {spec!r}: give one of {', '.join(CAMERAS)} "
            "or SENSOR_W,SENSOR_H,IMAGE_W,IMAGE_H,FOCAL"
        )
    try:
        sw, sh, iw, ih, f = (float(x) for x in parts)
    except ValueError:
        raise InvalidInputError(f"camera {show(spec)}: five numbers expected") from None
    # Camera checks them all: sizes positive and finite, image sizes whole pixels.
    return Camera(sw, sh, iw, ih, f, name="custom")  # type: ignore[arg-type]


def _read_region(path: str, origin: tuple[float, float, float] | None) -> Region:
    from .cli import _read_rows

    suffix = Path(path).suffix.lower()
    if suffix in (".csv", ".txt"):
        return Region.from_enu(_read_rows(path, ("x", "y")))
    readers = {".geojson": Region.from_geojson, ".json": Region.from_geojson, ".kml": Region.from_kml,
               ".plan": Region.from_qgc_plan}
    if suffix not in readers:
        raise InvalidInputError(
            f"{path}: unknown region format {show(suffix)} (use .geojson, .kml, .plan or .csv)"
        )
    return readers[suffix](formats._read_text(path, "region"), origin=origin)


def run(args: argparse.Namespace) -> int:
    """Plan the survey, write the exports into ``--out`` and print a summary.

    Everything is checked and computed before anything is written; the files are built in a staging
    directory and moved into ``--out`` only when all of them are made (``formats._staged_output``).
    """
    from .report import _require_matplotlib

    _require_matplotlib("tofly survey")  # its plot; checked before any work
    out = Path(args.out)
    # Fail fast on what the staged write would refuse at the end: a clash or an input overwritten.
    formats._check_out_dir(out, files=OUTPUTS, dirs=["report"] if args.report else [])
    formats._check_not_inputs([out / name for name in OUTPUTS], [args.region])
    camera = _camera(args.camera)
    origin = tuple(args.origin) if args.origin else None
    region = _read_region(args.region, origin)
    geo_origin = region.origin or origin
    if geo_origin is None:
        geo_origin = (0.0, 0.0, 0.0)
        print("tofly: warning: an ENU region without --origin is placed at lat 0, lon 0 in the exports",
              file=sys.stderr)
    distance = args.altitude if args.altitude is not None else camera.distance_for_gsd(args.gsd)
    if not (np.isfinite(distance) and distance > 0):
        raise InvalidInputError(f"the altitude must be positive, got {show(distance)}")
    gsd = camera.gsd_cm_per_px(distance)
    front, side = args.overlap
    lane = camera.lane_spacing(distance, side)
    trigger = camera.trigger_distance(distance, front)
    if not lane * trigger > 0.0:  # underflow, e.g. --altitude 1e-300
        raise InvalidInputError(
            f"lane spacing {show(lane)} m and trigger distance {show(trigger)} m are too small (altitude "
            f"{show(distance)} m)"
        )
    points = _pattern(args, region, lane, trigger, distance)
    cap = camera.trigger_speed_cap(trigger)
    if args.exposure is not None:
        cap = min(cap, blur_speed_cap(gsd, args.exposure, args.blur_px))
    speed_cap = None if not np.isfinite(cap) else cap
    from .cli import _ipopt_progress

    progress = None if args.quiet or args.method == "optimal" else _ipopt_progress
    try:
        traj = plan(points, accel_max=args.accel_max, gravity=(0.0, 0.0, -args.gravity),
                    speed_cap=speed_cap, method=args.method, progress=progress)
    finally:
        if progress is not None:
            sys.stderr.write("\n")
    grid = args.angle if args.pattern in ("lawnmower", "layers") else None
    q = survey_quality(traj, region, cruise_speed=args.cruise_speed, trigger_distance=trigger,
                       speed_caps=cap, transect_angle_deg=grid)
    spec = formats.SurveySpec(
        polygon_enu=np.asarray(_exterior(region)), camera=camera, distance_to_surface=distance,
        front_overlap=front, side_overlap=side, angle_deg=args.angle, entry_location=args.entry,
    )
    t = np.append(np.arange(0.0, traj.duration, 0.02), traj.duration)
    sample = traj.sample(t)
    # Everything is written into a staging directory first, and moved only when complete.
    with formats._staged_output(out, inputs=[args.region]) as d:
        # Only a lawnmower is what QGC's Survey item describes; other patterns go as plain waypoints.
        formats.write_qgc_plan(d / "survey.plan", points, geo_origin, cruise_speed=args.cruise_speed,
                               survey=spec if args.pattern == "lawnmower" else None)
        formats.write_wpl(d / "survey.waypoints", points, geo_origin)
        formats.write_trajectory_csv(d / "trajectory.csv", sample, thrust=True)
        formats.write_trajectory_json(d / "trajectory.json", sample)
        _plot(region, points, sample, d / "survey.png")
        if args.report:
            from .report import build_report

            build_report(points, accel_max=args.accel_max, gravity=(0.0, 0.0, -args.gravity),
                         speed_cap=speed_cap, out=d / "report")
        summary = {
            "capture_points": len(points),
            "distance_to_surface_m": distance,
            "gsd_cm_per_px": gsd,
            "lane_spacing_m": lane,
            "trigger_distance_m": trigger,
            "speed_cap_m_s": cap if np.isfinite(cap) else None,
            "flight_time_s": q.flight_time,
            "constant_speed_estimate_s": q.constant_speed_time,
            "max_outside_region_m": q.max_outside_region,
            "max_off_transect_m": q.max_off_transect,
            "max_capture_speed_m_s": float(np.max(q.capture_speeds)),
            "caps_respected": q.caps_respected,
        }
        (d / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        n = len(points)
        print(f"tofly survey: {n} capture points, lanes {lane:.2f} m apart, shots every {trigger:.2f} m")
        print(f"  flight time              {q.flight_time:.3f} s")
        qgc = q.constant_speed_time
        print(f"  constant-speed estimate  {qgc:.3f} s at {args.cruise_speed} m/s (QGC style)")
        print(f"  outside the region       {q.max_outside_region:.2f} m at most")
        print(f"  off the transects        {q.max_off_transect:.2f} m at most")
        print(f"  capture speed            {np.max(q.capture_speeds):.2f} m/s at most (cap {cap:.3g} m/s)")
        print(f"  written to               {out}/")
    return 0


def _pattern(
    args: argparse.Namespace, region: Region, lane: float, trigger: float, distance: float
) -> np.ndarray:
    """The capture points of the chosen pattern; ``distance`` is the altitude (or the facade standoff)."""

    def need(name: str, value: object) -> object:
        if value is None:
            raise InvalidInputError(f"--pattern {args.pattern} needs --{name}")
        return value

    if args.pattern == "spiral":
        return spiral(region, lane, trigger, distance)
    if args.pattern == "orbit":
        center, radius = need("center", args.center), need("radius", args.radius)
        return orbit(center, radius, distance, trigger_distance=trigger)
    if args.pattern == "layers":
        alts = need("layer-altitudes", args.layer_altitudes)
        return layers(region, lane, trigger, alts, angle_deg=args.angle)
    if args.pattern == "facade":
        w = need("wall", args.wall)
        hmin, hmax = need("heights", args.heights)
        return facade(w[:2], w[2:], hmin, hmax, lane, trigger, standoff=distance)
    return lawnmower(region, lane, trigger, distance, angle_deg=args.angle, entry=args.entry)


def _exterior(region: Region) -> list[tuple[float, float]]:
    geom = region.geometry
    poly = max(geom.geoms, key=lambda g: g.area) if hasattr(geom, "geoms") else geom
    return list(poly.exterior.coords)[:-1]


def _plot(region: Region, points: np.ndarray, sample: object, png: Path) -> None:
    from .report import _figure

    fig = _figure((12, 5))
    ax = fig.add_subplot(1, 2, 1)
    geoms = region.geometry.geoms if hasattr(region.geometry, "geoms") else [region.geometry]
    for g in geoms:
        x, y = g.exterior.xy
        ax.fill(x, y, alpha=0.15, color="tab:green", label="region")
        for hole in g.interiors:
            hx, hy = hole.xy
            ax.fill(hx, hy, color="white")
    ax.plot(points[:, 0], points[:, 1], "o", ms=3, color="tab:red", label="capture points")
    ax.plot(sample.position[:, 0], sample.position[:, 1], lw=1, color="tab:blue", label="minimum-time path")
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title("survey, top down")
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(dict(zip(labels, handles, strict=True)).values(), dict.fromkeys(labels), loc="best", fontsize=8)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    speed = np.linalg.norm(sample.velocity, axis=1)
    sc = ax3.scatter(*sample.position.T, c=speed, s=2, cmap="viridis")
    ax3.set_xlabel("east (m)")
    ax3.set_ylabel("north (m)")
    ax3.set_zlabel("up (m)")
    ax3.set_title("path coloured by speed")
    # Metres on every axis alike, so that height changes are not exaggerated.
    span = float(np.ptp(sample.position[:, :2], axis=0).max())
    zmid = float(np.mean(sample.position[:, 2]))
    ax3.set_zlim(zmid - 0.25 * span, zmid + 0.25 * span)
    fig.colorbar(sc, ax=ax3, label="speed (m/s)", shrink=0.7, pad=0.12)
    fig.savefig(png, dpi=110)
