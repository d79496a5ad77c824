"""``tofly survey``: from a region and a camera to a minimum-time survey flight and its exports.

The library half is :func:`tofly.survey.plan_survey`; this module parses the arguments, calls it and
writes the files (:data:`OUTPUTS`) through one staging directory.

``survey.plan`` and ``survey.waypoints`` carry the camera and speed items of
:mod:`tofly.survey.mission` (distance triggering per transect, DO_CHANGE_SPEED at the planned
speeds). ``summary.json`` gives tofly's flight time next to QGC's constant-speed estimate and to what
an autopilot takes for the same mission at its DO_CHANGE_SPEED values
(:func:`tofly.analysis.autopilot_mission_time`, PX4's defaults).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import show
from ..errors import InvalidInputError
from ..io.files import atomic_dir, check_not_inputs, check_out_dir
from ..io.qgc import SurveySpec, write_qgc_plan, write_wpl
from ..io.readers import read_region
from ..io.samples import write_trajectory_csv, write_trajectory_json
from ..plots import plot_survey, require_matplotlib
from ..report import build_report
from ..survey import CAMERAS, PATTERNS, Camera, Region, SurveyPlan, plan_survey
from ._common import Subparsers, add_limit_args, add_vehicle_args, gravity_of, ipopt_progress, limits_of

#: The files that ``tofly survey`` writes into ``--out`` (and ``report/`` with ``--report``).
OUTPUTS = ("survey.plan", "survey.waypoints", "trajectory.csv", "trajectory.json", "survey.png",
           "summary.json")
#: What ``summary.json``'s ``autopilot_time_s`` models (:func:`tofly.analysis.autopilot_mission_time`).
AUTOPILOT_MODEL = (
    "PX4 multicopter mission at the written DO_CHANGE_SPEED speeds: straight legs, MPC_ACC_HOR 3 m/s2, "
    "turn speed sqrt(MPC_XY_TRAJ_P 0.5 * MPC_ACC_HOR * NAV_ACC_RAD 10 m * tan(angle/2)), rest at both "
    "ends, no jerk limit"
)
#: Sample interval of ``trajectory.csv`` and ``trajectory.json``, s: 50 samples a second keeps the
#: exports of a long survey small (a 20-minute flight is 60,001 rows, ~17 MB of CSV), while a drone at
#: 20 m/s moves only 0.4 m between samples.
EXPORT_DT = 0.02


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly survey``."""
    p = sub.add_parser("survey", help="plan a minimum-time survey flight over a region")
    p.add_argument("region", help="GeoJSON (.geojson/.json), KML, QGC .plan, or a CSV of ENU x, y rows")
    p.add_argument("--camera", default="sony-ilce-qx1",
                   help=f"a name ({', '.join(CAMERAS)}) or SENSOR_W,SENSOR_H,IMAGE_W,IMAGE_H,FOCAL (mm, px)")
    h = p.add_mutually_exclusive_group(required=True)
    h.add_argument("--altitude", type=float, help="distance to surface, m")
    h.add_argument("--gsd", type=float, help="ground sampling distance, cm/px")
    p.add_argument("--overlap", type=float, nargs=2, default=(70.0, 70.0), metavar=("FRONT", "SIDE"),
                   help="frontal and side overlap, %% (default 70 70, QGC's)")
    p.add_argument("--pattern", choices=PATTERNS, default="lawnmower")
    p.add_argument("--center", type=float, nargs=2, metavar=("E", "N"), help="orbit: centre, m")
    p.add_argument("--radius", type=float, help="orbit: radius, m")
    p.add_argument("--layer-altitudes", type=float, nargs="+", help="layers: altitudes of the layers, m")
    p.add_argument("--wall", type=float, nargs=4, metavar=("E1", "N1", "E2", "N2"), help="facade: wall")
    p.add_argument("--heights", type=float, nargs=2, metavar=("MIN", "MAX"), help="facade: height range, m")
    p.add_argument("--angle", type=float, default=0.0, help="grid angle, degrees clockwise from north")
    p.add_argument("--entry", type=int, default=0, choices=range(4), help="entry corner 0..3")
    add_vehicle_args(p, scalar_gravity=True)
    add_limit_args(p)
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
    """``--camera``: a name of :data:`tofly.survey.CAMERAS`, or five numbers."""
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
    # Camera checks them all: sizes positive and finite, image sizes whole pixels. QGC's name of a camera
    # given by its numbers (CameraCalc::canonicalCustomCameraName).
    return Camera(sw, sh, iw, ih, f, name="Custom Camera")  # type: ignore[arg-type]


def run(args: argparse.Namespace) -> int:
    """Plan the survey, write the exports into ``--out`` and print a summary.

    Everything is checked and computed before anything is written; the files are built in a staging
    directory and moved into ``--out`` only when all of them are made (:func:`tofly.io.files.atomic_dir`).
    """
    require_matplotlib("tofly survey")  # its plot; checked before any work
    out = Path(args.out)
    # Fail fast on what the staged write would refuse at the end: a clash or an input overwritten.
    check_out_dir(out, files=OUTPUTS, dirs=["report"] if args.report else [])
    check_not_inputs([out / name for name in OUTPUTS], [args.region])
    camera = _camera(args.camera)
    origin = tuple(args.origin) if args.origin else None
    region = read_region(args.region, origin)
    geo_origin = region.origin or origin
    if geo_origin is None:
        geo_origin = (0.0, 0.0, 0.0)
        print("tofly: warning: an ENU region without --origin is placed at lat 0, lon 0 in the exports",
              file=sys.stderr)
    elif origin is None and region.origin is not None and region.origin[2] == 0.0 \
            and Path(args.region).suffix.lower() == ".kml":
        # KML gives an AMSL altitude only with <altitudeMode>absolute</altitudeMode> (Region.from_kml).
        print(f"tofly: warning: {args.region} gives no altitude above sea level: plannedHomePosition is "
              "written at 0 m AMSL (the mission's altitudes are relative to home and fly the same); pass "
              "--origin LAT LON ALT for the true home altitude", file=sys.stderr)
    gravity = gravity_of(args)
    with ipopt_progress(not args.quiet and args.method != "optimal") as progress:
        sp = plan_survey(
            region, camera, accel_max=args.accel_max, gravity=gravity, altitude=args.altitude, gsd=args.gsd,
            overlap=tuple(args.overlap), pattern=args.pattern, angle_deg=args.angle, entry=args.entry,
            center=args.center, radius=args.radius, layer_altitudes=args.layer_altitudes, wall=args.wall,
            heights=args.heights, cruise_speed=args.cruise_speed, exposure=args.exposure,
            blur_px=args.blur_px, method=args.method, progress=progress, limits=limits_of(args),
        )
    spec = SurveySpec(
        polygon_enu=np.asarray(_exterior(region)), camera=camera, distance_to_surface=sp.distance_to_surface,
        front_overlap=args.overlap[0], side_overlap=args.overlap[1], angle_deg=args.angle,
        entry_location=args.entry, value_set_is_distance=args.gsd is None,
    )
    traj = sp.trajectory
    sample = traj.sample(np.append(np.arange(0.0, traj.duration, EXPORT_DT), traj.duration))
    points = sp.capture_points
    with atomic_dir(out, inputs=[args.region]) as d:
        # Only a lawnmower is what QGC's Survey item describes; other patterns go as plain waypoints.
        write_qgc_plan(d / "survey.plan", points, geo_origin, cruise_speed=args.cruise_speed,
                       survey=spec if args.pattern == "lawnmower" else None, actions=sp.mission)
        write_wpl(d / "survey.waypoints", points, geo_origin, actions=sp.mission)
        write_trajectory_csv(d / "trajectory.csv", sample, thrust=True)
        write_trajectory_json(d / "trajectory.json", sample, flight=traj, origin=geo_origin)
        plot_survey(region, points, sample, d / "survey.png")
        if args.report:
            build_report(points, accel_max=args.accel_max, gravity=gravity, speed_cap=sp.planned_speed_cap,
                         out=d / "report")
        summary = _summary(sp)
        (d / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print(sp, args.cruise_speed, out)
    return 0


def _summary(sp: SurveyPlan) -> dict[str, Any]:
    q = sp.quality
    return {
        "capture_points": len(sp.capture_points),
        "distance_to_surface_m": sp.distance_to_surface,
        "gsd_cm_per_px": sp.gsd_cm_per_px,
        "lane_spacing_m": sp.lane_spacing,
        "trigger_distance_m": sp.trigger_distance,
        "speed_cap_m_s": sp.planned_speed_cap,
        "flight_time_s": q.flight_time,
        "constant_speed_estimate_s": q.constant_speed_time,
        "autopilot_time_s": sp.autopilot_time,
        "autopilot_model": AUTOPILOT_MODEL,
        "speed_items": len(sp.mission.speeds),
        "camera_items": len(sp.mission.camera_items),
        "camera_shots": sp.mission.shots,
        "max_outside_region_m": q.max_outside_region,
        "max_off_transect_m": q.max_off_transect,
        "max_capture_speed_m_s": float(np.max(q.capture_speeds)),
        "caps_respected": q.caps_respected,
        "method": sp.trajectory.method,
        "limits": None if sp.trajectory.limits is None else sp.trajectory.limits.as_dict(),
    }


def _print(sp: SurveyPlan, cruise_speed: float, out: Path) -> None:
    q = sp.quality
    print(f"tofly survey: {len(sp.capture_points)} capture points, lanes {sp.lane_spacing:.2f} m apart, "
          f"shots every {sp.trigger_distance:.2f} m")
    print(f"  flight time              {q.flight_time:.3f} s ({sp.trajectory.method})")
    if sp.trajectory.limits is not None:
        print(f"  limits                   {sp.trajectory.limits.describe()}")
    print(f"  constant-speed estimate  {q.constant_speed_time:.3f} s at {cruise_speed} m/s (QGC style)")
    print(f"  autopilot at the mission's speeds {sp.autopilot_time:.3f} s ({len(sp.mission.speeds)} speed "
          "items; PX4 model)")
    print(f"  outside the region       {q.max_outside_region:.2f} m at most")
    print(f"  off the transects        {q.max_off_transect:.2f} m at most")
    fastest = np.max(q.capture_speeds)
    print(f"  capture speed            {fastest:.2f} m/s at most (cap {sp.speed_cap:.3g} m/s)")
    print(f"  written to               {out}/")


def _exterior(region: Region) -> list[tuple[float, float]]:
    """The exterior ring of the region's largest polygon (what a QGC Survey item holds), clockwise as
    QGC keeps a survey polygon (``QGCMapPolygon::verifyClockwiseWinding``)."""
    geom = region.geometry
    poly = max(geom.geoms, key=lambda g: g.area) if hasattr(geom, "geoms") else geom
    ring = list(poly.exterior.coords)[:-1]
    return ring[::-1] if poly.exterior.is_ccw else ring
