"""tofly.plan(limits=Limits(accel_max, max_speed)) beside pmm_uav_planner at pmm's own velocity limit.

    .venv/bin/python benches/bench_limits_pmm.py [--runs 3] [--pmm-inner 5] [--skip-402] [--quick]
        [--harness ../shared/benchmarks/pmm] [--json OUT]

The side-by-side harness of the unlimited case, ../shared/benchmarks/pmm/run_side_by_side.py, is
imported (not copied): its pmm build (build_pmm.sh, which needs cmake, g++, Eigen and yaml-cpp;
PMM_INSTALL_DEPS=1 apt-gets them), its pmm_runner call, its track/config writers and its cases. pmm is
run as a separate program; none of its code is in tofly.

The problem. pmm's ``maximum_velocity`` V is a bound on the velocity per axis that pmm derives from V,
not a bound on the speed norm: the waypoint velocities of its gradient descent are clamped to
``|v_i| ≤ V/√3`` on each axis, and inside a segment each axis is limited to ``|v_i| ≤ b_i`` with ``b`` =
V times the unit direction of the segment's per-axis peak velocities (first ``b_i = V/√3``), widened to
the segment's end-point velocities where those are larger (src/pmm_trajectory3d.cpp). ``‖b‖ = V``, so
the box lies inside the ball ``‖v‖ ≤ V`` and pmm's problem is a restriction of tofly's
``Limits(max_speed=V)``, ``‖v(t)‖ ≤ V`` at every instant (the end-point widening is the one way
pmm's speed can pass V). tofly's proven lower bound is a bound for both.

Cases (each at rest at both ends; the harness's definitions):
- the five pmm tracks and the grids of 10, 22, 102 and 402 waypoints, at pmm's recommended config
  (34.32 m/s², g 9.8066, V = 90 m/s): tofly gets ``Limits(accel_max=34.32, max_speed=90)``;
- "lines N", N = 10, 22, 102, 402: N/2 lines of 200 m, 10 m apart, at thrust 19.6 m/s², g 9.81,
  V = 15 m/s (the limit binds along every line): ``Limits(accel_max=19.6, max_speed=15)``.
``--skip-402`` leaves out the two 402-waypoint cases (tofly's direct method takes tens of seconds
there); ``--quick`` runs the tracks and grid 10 only, one run each.

Timing, interleaved: per case, ``--runs`` rounds of [pmm, tofly]. A pmm round is one pmm_runner
process (an untimed warm-up, then ``--pmm-inner`` timed plannings of the C++ constructor,
steady_clock). A tofly round is one ``tofly.plan`` end to end (input checks, the plan without limits,
the direct method where that plan breaks a limit, and the verification; perf_counter). tofly warms up
once per case (untimed) when the case has at most 30 waypoints; bigger cases take seconds a plan, and
a warm-up of a small direct plan at the start has loaded CasADi and Clarabel. The table gives the
median and the worst of all the timed plannings of each.

Speeds: tofly's largest speed is sampled every 2 ms (and at the end) and must be ≤ V (1 + 1e-7);
pmm's is the harness's, exact from its pieces. "LB" is tofly's certificate lower bound on the flight
time (direct method only: the larger of the two-point minimum and the path length over V).

Measured 2026-12-23 (2-core machine, load 3–6.6): V binds only on grid 402 and the lines. On the
tracks and grids 10–102 neither planner reaches 90 m/s (pmm's flight is the same with V = 1000: its
speed there is set by its gradient descent's iteration budget), so tofly returns its plan without
limits. On the lines pmm's box holds |v_x| ≤ 12.2 m/s along every line (b = (12.2, 8.66), 8.66 = V/√3
being its waypoint y-velocity), tofly's ball lets it cruise at 15 m/s: tofly flies 16 % shorter.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import tofly

DEFAULT_HARNESS = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "pmm"
SPEED_TOL = 1e-7
SAMPLE_DT = 2e-3
SAMPLE_CHUNK = 200_000
WARMUP_MAX_WAYPOINTS = 30


def harness(folder: Path):  # noqa: ANN201
    """The side-by-side harness module, imported from its folder."""
    if not (folder / "run_side_by_side.py").is_file():
        sys.exit(f"no run_side_by_side.py in {folder} (give --harness)")
    sys.path.insert(0, str(folder))
    return importlib.import_module("run_side_by_side")


def max_sampled_speed(traj: tofly.Trajectory) -> float:
    """Largest speed at t = 0, 2 ms, 4 ms, ... and at the end, sampled in chunks."""
    t_all = np.append(np.arange(0.0, traj.duration, SAMPLE_DT), traj.duration)
    best = 0.0
    for i in range(0, len(t_all), SAMPLE_CHUNK):
        v = traj.sample(t_all[i : i + SAMPLE_CHUNK]).velocity
        best = max(best, float(np.max(np.linalg.norm(v, axis=1))))
    return best


def plan_tofly(wp: np.ndarray, v0: np.ndarray, vf: np.ndarray, s: dict) -> tuple[float, tofly.Trajectory]:
    lim = tofly.Limits(accel_max=s["accel_max"], max_speed=s["v_max"])
    t0 = time.perf_counter()
    traj = tofly.plan(wp, limits=lim, gravity=(0.0, 0.0, -s["g"]), start_velocity=v0, end_velocity=vf)
    return (time.perf_counter() - t0) * 1e3, traj


def fmt_ms(xs: list[float]) -> str:
    med = statistics.median(xs)
    digits = 3 if med < 1 else (2 if med < 100 else 0)
    return f"{med:.{digits}f} / {max(xs):.{digits}f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="interleaved rounds [pmm, tofly] per case")
    ap.add_argument("--pmm-inner", type=int, default=5, help="timed pmm plannings per pmm round")
    ap.add_argument("--skip-402", action="store_true", help="leave out grid 402 and lines 402")
    ap.add_argument("--quick", action="store_true", help="the tracks and grid 10, one run each")
    ap.add_argument("--harness", type=Path, default=DEFAULT_HARNESS, help="folder of run_side_by_side.py")
    ap.add_argument("--json", help="write every measurement here")
    args = ap.parse_args()
    if args.quick:
        args.runs = 1
    if args.runs < 1 or args.pmm_inner < 1:
        sys.exit("--runs and --pmm-inner must be at least 1")

    h = harness(args.harness.resolve())
    build = subprocess.run(
        [str(h.HERE / "build_pmm.sh")], capture_output=True, text=True, env=os.environ.copy()
    )
    if build.returncode != 0:
        sys.exit(f"build_pmm.sh failed:\n{build.stderr}")
    runner = build.stdout.strip().splitlines()[-1]
    (h.CACHE / "tracks").mkdir(parents=True, exist_ok=True)
    base_cfg = h.CACHE / "config" / "planner_config.yaml"  # pmm's own, copied by build_pmm.sh
    cfg_default = h.CACHE / "config" / "limits_default.yaml"
    cfg_lines = h.CACHE / "config" / "limits_lines.yaml"
    h.write_config(cfg_default, base_cfg, h.DEFAULT)
    h.write_config(cfg_lines, base_cfg, h.LINES)

    cases = [(name, h.TRACKS / f"{name}.yaml", cfg_default, h.DEFAULT) for name in h.TRACK_NAMES]
    sizes = (10,) if args.quick else tuple(n for n in h.SIZES if not (args.skip_402 and n > 200))
    families = [("grid", h.grid, cfg_default, h.DEFAULT)]
    if not args.quick:
        families.append(("lines", h.lines, cfg_lines, h.LINES))
    for fam, make, cfg, s in families:
        for n in sizes:
            path = h.CACHE / "tracks" / f"limits_{fam}_{n}.yaml"
            h.write_track(path, make(n))
            cases.append((f"{fam} {n}", path, cfg, s))

    # Warm-up of the process: an exact plan and a small direct one (loads CasADi, IPOPT, Clarabel).
    wp_w = h.lines(4)
    plan_tofly(wp_w, np.zeros(3), np.zeros(3), h.LINES)

    print(f"date: {time.strftime('%Y-%m-%d %H:%M:%S %Z')}")
    print(f"load before: {h.load()}")
    print(f"tofly {getattr(tofly, '__version__', '?')} ({Path(tofly.__file__).parent}); pmm_runner {runner}")
    print(
        f"{args.runs} interleaved rounds [pmm ({args.pmm_inner} timed plannings in one process), "
        f"tofly (1 plan)] per case; plan times median / worst of all timed plannings"
    )
    print()
    print(
        "| case | wp | V (m/s) | pmm flight (s) | tofly flight (s) | flight tofly/pmm | tofly LB (s) | "
        "pmm plan (ms) | tofly plan (ms) | plan tofly/pmm (medians) | tofly method | tofly stop "
        "(its, proj. grad.) | tofly v max | pmm v max | pmm ok |"
    )
    print("|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|---|--:|--:|---|")
    record = []
    for label, path, cfg, s in cases:
        wp, v0, vf = h.load_track(path)
        if len(wp) <= WARMUP_MAX_WAYPOINTS:
            plan_tofly(wp, v0, vf, s)
        pmm_ms, tofly_ms, pmm, traj = [], [], None, None
        for _ in range(args.runs):
            pmm = h.run_pmm(runner, cfg, path, args.pmm_inner)
            pmm_ms += pmm["plan_ms"]
            ms, traj = plan_tofly(wp, v0, vf, s)
            tofly_ms.append(ms)
        same = np.array_equal(np.array(pmm["waypoints"]), wp) and pmm["n_waypoints"] == len(wp)
        same &= np.array_equal(np.array(pmm["waypoint_velocities"][0]), v0)
        same &= np.array_equal(np.array(pmm["waypoint_velocities"][-1]), vf)
        same &= pmm["max_velocity"] == s["v_max"] and pmm["accel_max"] == s["accel_max"]
        if not same:
            sys.exit(f"{label}: pmm's waypoints, end velocities or limits differ from tofly's")
        v_max = s["v_max"]
        t_v = max_sampled_speed(traj)
        t_ok = t_v <= v_max * (1 + SPEED_TOL)
        pf, tf = pmm["flight_time_s"], traj.duration
        pp, tp = statistics.median(pmm_ms), statistics.median(tofly_ms)
        cert = traj.certificate
        lb = cert.lower_bound if cert is not None else None
        opt = traj.optimizer
        ok = (
            pmm["check_trajectory"]
            and pmm["max_pos_err"] < 1e-6
            and pmm["max_thrust"] <= s["accel_max"] * (1 + 1e-3)
        )
        ok_s = "yes" if ok else f"NO (thrust {pmm['max_thrust']:.3f}, pos err {pmm['max_pos_err']:.1e})"
        if pmm["max_speed"] > v_max * (1 + SPEED_TOL):
            ok_s += f"; speed over V by {pmm['max_speed'] / v_max - 1:.1e}"
        if pmm["messages"]:
            ok_s += f" [{len(pmm['messages'])} msg]"
        lb_s = f"{lb:.3f}" if lb is not None else "–"
        print(
            f"| {label} | {len(wp)} | {v_max:g} | {pf:.3f} | {tf:.3f} | {tf / pf:.4f} | {lb_s} | "
            f"{fmt_ms(pmm_ms)} | {fmt_ms(tofly_ms)} | {tp / pp:.1f} | {traj.method} | "
            f"{opt.stop.value} ({opt.iterations}, {opt.projected_gradient:.0e}) | "
            f"{t_v:.4f}{'' if t_ok else ' OVER'} | {pmm['max_speed']:.4f} | {ok_s} |",
            flush=True,
        )
        record.append(
            {
                "case": label,
                "n_waypoints": len(wp),
                "v_max": v_max,
                "accel_max": s["accel_max"],
                "g": s["g"],
                "pmm_flight_s": pf,
                "tofly_flight_s": tf,
                "tofly_lower_bound_s": lb,
                "pmm_plan_ms": pmm_ms,
                "tofly_plan_ms": tofly_ms,
                "tofly_method": traj.method,
                "tofly_optimizer": str(opt),
                "tofly_max_speed_sampled": t_v,
                "tofly_speed_ok": t_ok,
                "pmm_max_speed": pmm["max_speed"],
                "pmm_max_thrust": pmm["max_thrust"],
                "pmm_messages": pmm["messages"],
                "pmm_segment_durations": pmm["segment_durations"],
            }
        )
    print()
    print(f"load after: {h.load()}")
    if args.json:
        Path(args.json).write_text(json.dumps(record, indent=1))
    if not all(r["tofly_speed_ok"] for r in record):
        sys.exit("tofly's sampled speed passed V (1 + 1e-7) somewhere (OVER above)")


if __name__ == "__main__":
    main()
