"""Lawnmower grids: the multiple-shooting polish finds and certifies their optimum (issue 17).

On a survey grid the legs of each row are flown within a hair of one constant full thrust, where the
total time of the exact segments is an ill-conditioned, cliff-edged function of the waypoint
velocities: Newton on the velocities stops without descent there, and the plan used to fall back to
the NLP (and still stop uncertified). The optimiser now solves the minimum principle through every
waypoint by multiple shooting in the costates (``crates/tofly-core/src/waypoints/shooting.rs``) and
re-solves every segment with the certified solver. These tests check the result against things the
optimiser does not compute: the NLP with five switching points, the PMP extension, one-sided finite
differences of the total of afresh-certified segments, and an ODE integration of the plan.
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from cases import PMM, assert_no_slower_than_nlp_and_pmp, grid, steepest_one_sided_decrease, total_time
from reference import integrate_thrust


@pytest.mark.parametrize("cap", [None, 90.0 / np.sqrt(3.0)])
@pytest.mark.parametrize("n", [22, 102, 402])
def test_a_grid_converges_from_the_cheap_start(n, cap):
    traj = tofly.plan(grid(n), speed_cap=cap, **PMM)
    o = traj.optimizer
    # No NLP fallback: the cheap start, Newton, and the polish (with the caps held where they bind).
    assert o is not None and o.converged and o.init == "heuristic", o
    assert o.stationarity <= 1e-8


def test_the_grid_is_no_slower_than_the_fine_nlp_and_the_pmp_extension():
    # Before the polish the plan took 7.32875 s, above the PMP extension's 7.32826 s.
    assert_no_slower_than_nlp_and_pmp(grid(22), PMM)


def test_no_direction_descends_at_the_polished_grid():
    wp = grid(22)
    traj = tofly.plan(wp, **PMM)
    assert traj.optimizer is not None and traj.optimizer.converged
    v = traj.waypoint_velocities
    assert total_time(wp, v, **PMM) == pytest.approx(traj.duration, rel=1e-12)
    worst = steepest_one_sided_decrease(wp, v, PMM, seed=22)
    # One-sided difference quotients of a stationary point are non-negative up to the curvature, h·|T''|,
    # and rounding: the segment times are certified to ~1e-13 relative, 7.3 s × 1e-13 / h ≈ 7e-7 s per
    # (m/s), and near the tips of the reachable sets T'' is large. In the measure's units (accel_max ×
    # rate) 1e-4 separates that from the stalled plan's 0.4 (the measure before the polish).
    assert worst * PMM["accel_max"] <= 1e-4, worst


def test_the_polished_grid_flies_through_its_waypoints():
    wp = grid(22)
    traj = tofly.plan(wp, **PMM)
    g = np.asarray(PMM["gravity"])
    times = np.concatenate([[0.0], np.cumsum(traj.segment_durations)])
    r, v = np.asarray(wp[0], dtype=float), np.zeros(3)
    for k, seg in enumerate(traj.segments):

        def thrust(t: float, seg: tofly.Segment = seg) -> np.ndarray:
            return seg.sample(t).thrust[0]

        r, v = integrate_thrust(thrust, r, v, g, seg.duration)
        # DOP853 at rtol 1e-12 across 21 segments, each ending within the plan's 1e-9 of its scales:
        # 1e-6 m and 1e-6 m/s leave room for the integration's own error over 7 s.
        assert np.linalg.norm(r - wp[k + 1]) <= 1e-6, (k, times[k + 1])
        assert np.linalg.norm(v - traj.waypoint_velocities[k + 1]) <= 1e-6


def test_a_capped_grid_converges_with_its_caps_active_and_kkt_signs():
    # The harness's "grid 22 cap": the speed capped at 90/√3 m/s at every waypoint, where the rows' legs
    # would fly faster. The polish holds the waypoints on their caps with a multiplier each; it used to
    # stop uncertified at 7.35614 s.
    cap = 90.0 / np.sqrt(3.0)
    wp = grid(22)
    traj = tofly.plan(wp, speed_cap=cap, **PMM)
    o = traj.optimizer
    assert o is not None and o.converged and o.stationarity <= 1e-8, o
    speeds = np.linalg.norm(traj.waypoint_velocities, axis=1)
    # On the cap to rounding (1e-12: the multiple-shooting system's tolerance on ‖v‖ = c).
    assert np.all(speeds <= cap * (1 + 1e-12))
    active = speeds[1:-1] >= cap * (1 - 1e-9)
    assert np.any(active)
    for k, grad in enumerate(traj.costate_jumps):
        if active[k]:
            u = traj.waypoint_velocities[k + 1] / speeds[k + 1]
            # KKT on the sphere: more speed would save time (the gradient points inwards), and no
            # tangential part beyond the optimiser's tolerance.
            assert grad @ u <= 0.0
            assert traj.accel_max * np.linalg.norm(grad - (grad @ u) * u) <= 1e-8
    pmp = tofly.plan(wp, speed_cap=cap, method="pmp", **PMM)
    nlp = tofly.plan(wp, speed_cap=cap, method="nlp", switching_points=5, **PMM)
    assert traj.duration <= pmp.duration * (1 + 1e-12)
    assert traj.duration <= nlp.duration * (1 + 1e-12)
