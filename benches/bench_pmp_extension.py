"""Time the PMP extension (exact two-point segments with the NLP's waypoint velocities).

    .venv/bin/python benches/bench_pmp_extension.py

Solves the K = 1 NLP once on a 100-waypoint zig-zag survey (10 lines of 10 points, 20 m apart,
paper drone), then times the PMP extension alone, ``steer_many`` over the 99 segments plus
building and verifying the trajectory, over many repetitions. Prints median and worst.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import tofly
from tofly.defaults import NLP_MARGIN, PAPER_DRONE
from tofly.trajectory import ExactTrajectory
from tofly.verify import verify


def zigzag(nx: int, ny: int, d: float, z: float = 10.0) -> np.ndarray:
    pts = []
    for j in range(ny):
        xs = np.arange(nx) * d
        pts += [(x, j * d, z) for x in (xs if j % 2 == 0 else xs[::-1])]
    return np.array(pts)


def main() -> None:
    amax, g = PAPER_DRONE.accel_max, np.array(PAPER_DRONE.gravity)
    wp = zigzag(10, 10, 20.0)
    res = tofly.nlp.solve_waypoint_nlp(wp, accel_max=amax * (1 - NLP_MARGIN), gravity=g)
    vel = res.waypoint_velocities
    solve, full = [], []
    for _ in range(300):
        t0 = time.perf_counter()
        batch = tofly.steer_many(wp[:-1], vel[:-1], wp[1:], vel[1:], accel_max=amax, gravity=g)
        t1 = time.perf_counter()
        segs = tuple(batch.segment(i) for i in range(len(wp) - 1))
        traj = ExactTrajectory(
            method="pmp", waypoints=wp, segment_durations=batch.duration.copy(), waypoint_velocities=vel,
            accel_max=amax, gravity=g, nlp=res, segments=segs,
        )
        verify(traj, np.full(len(wp), np.inf))
        t2 = time.perf_counter()
        solve.append((t1 - t0) * 1e3)
        full.append((t2 - t0) * 1e3)
    assert np.all(batch.status == 0)
    n = len(wp) - 1
    print(f"PMP extension, {n} segments: flight time {traj.duration:.6f} s (NLP {res.total_time:.6f} s)")
    print(f"  steer_many only        median {statistics.median(solve):.3f} ms, worst {max(solve):.3f} ms")
    print(f"  with verification      median {statistics.median(full):.3f} ms, worst {max(full):.3f} ms")


if __name__ == "__main__":
    main()
