"""Through waypoints with `tofly.plan`: the README's example with its three methods.

The paper's drone flies a small zig-zag of six waypoints at 10 m, from rest to rest, without
stopping at the waypoints. ``method="optimal"`` chooses the waypoint velocities that minimise the
total time; ``"pmp"`` flies exact segments with the paper's NLP's velocities; ``"nlp"`` is the
paper's NLP (CasADi/IPOPT) with piecewise-constant thrust.

Checks, independent of tofly's own verification: the thrust bound on a dense sample; the order
optimal ≤ pmp ≤ nlp; the optimal plan's sampled thrust integrated with SciPy passes through every
waypoint; the NLP's constant-thrust pieces integrated in closed form do too; and at the optimum the
velocity costate is continuous through every waypoint.
"""

import numpy as np
import tofly
from scipy.integrate import solve_ivp
from tofly.defaults import PAPER_DRONE

A = PAPER_DRONE.accel_max  # 10.5 m/s²
G = np.array(PAPER_DRONE.gravity)  # (0, 0, -9.8) m/s²
wp = np.array([(0, 0, 10), (10, 0, 10), (20, 0, 10), (20, 8, 10), (10, 8, 10), (0, 8, 10)], float)

plans = {m: tofly.plan(wp, accel_max=A, gravity=G, speed_cap=None, method=m)
         for m in ("optimal", "pmp", "nlp")}
for m, traj in plans.items():
    print(f"{m:<8} {traj.duration:.6f} s  segments {np.round(traj.segment_durations, 3)}")
    # Thrust bound on 2,000 samples; 1e-9 relative is the bound tofly.plan verifies (float64 norms
    # are exact to a few ulps, and the NLP's pieces sit at accel_max (1 − 1e-7)).
    s = traj.sample(np.linspace(0.0, traj.duration, 2000))
    assert np.all(np.linalg.norm(s.thrust, axis=1) <= A * (1 + 1e-9))
    # Every plan passes the waypoints: 1e-6 m is the waypoint tolerance tofly.plan guarantees.
    assert np.allclose(traj.sample(traj.waypoint_times).position, wp, rtol=0.0, atol=1e-6)

opt, pmp, nlp = plans["optimal"], plans["pmp"], plans["nlp"]
report = opt.optimizer
print(f"optimizer: {report.iterations} Newton iterations from the {report.init} start, stop = "
      f"{report.stop.value}, largest costate jump {report.projected_gradient:.1e} "
      f"(tolerance {report.tolerance})")
assert report.converged and report.stop is tofly.StopReason.CONVERGED
print(f"waypoint speeds (optimal), m/s: {np.round(np.linalg.norm(opt.waypoint_velocities, axis=1), 3)}")
print(f"Hamiltonian per segment (paper normalisation): {np.round(opt.hamiltonians, 3)}")

# The optimal velocities can only do better than the NLP's on exact segments, and the exact segments
# better than the NLP's own thrust (up to 1e-6 relative: the NLP runs 1e-7 below accel_max and
# IPOPT's tolerance is ~1e-8).
assert opt.duration <= pmp.duration * (1 + 1e-9) and pmp.duration <= nlp.duration * (1 + 1e-6)

# At the optimum the velocity costate, and so the thrust direction, is continuous through every
# waypoint (no speed cap here): accel_max ‖Δq‖ is the optimizer's stopping measure.
jumps = A * np.linalg.norm(opt.costate_jumps, axis=1)
print(f"costate jumps accel_max‖Δq‖: optimal {jumps.max():.1e}, pmp "
      f"{A * np.linalg.norm(pmp.costate_jumps, axis=1).max():.1e}")
assert jumps.max() <= report.tolerance

# --- Independent: integrate the optimal plan's sampled thrust with SciPy --------------------------
# Integrated segment by segment (the thrust direction may turn sharply at a waypoint), restarting
# each segment from the integrated state, so errors would accumulate along the whole path.
x = np.concatenate([wp[0], np.zeros(3)])
worst = 0.0
for i, (ta, tb) in enumerate(zip(opt.waypoint_times[:-1], opt.waypoint_times[1:], strict=True)):

    def rhs(t: float, y: np.ndarray, ta: float = ta, tb: float = tb) -> np.ndarray:
        # Clipped into segment i: at tb itself sample() already flies the next segment.
        u = opt.sample(min(max(t, ta), np.nextafter(tb, ta))).thrust[0]
        return np.concatenate([y[3:], u + G])

    x = solve_ivp(rhs, (ta, tb), x, method="DOP853", rtol=1e-11, atol=1e-11).y[:, -1]
    worst = max(worst, np.max(np.abs(x[:3] - wp[i + 1])))
print(f"SciPy integration of the optimal thrust: largest waypoint miss {worst:.1e} m")
# DOP853 at 1e-11 over 10 s: ~1e-10 m; the thrust switches direction smoothly inside a segment.
# 1e-6 m is the waypoint tolerance of tofly.plan.
assert worst < 1e-6 and np.allclose(x[3:], 0.0, atol=1e-6)

# --- Independent: the NLP's constant-thrust pieces, integrated in closed form ----------------------
r, v, t = wp[0].copy(), np.zeros(3), 0.0
knots = [r.copy()]
# piece_durations is (N-1, K+1) and piece_thrust (N-1, K+1, 3): flatten to the flight's pieces in order.
for dt, u in zip(nlp.piece_durations.ravel(), nlp.piece_thrust.reshape(-1, 3), strict=True):
    r, v, t = r + v * dt + 0.5 * (u + G) * dt**2, v + (u + G) * dt, t + dt
    knots.append(r.copy())
# With K = 1 switching point, each segment is 2 pieces: every second knot is a waypoint.
miss = np.max(np.abs(np.array(knots)[::2] - wp))
print(f"closed-form integration of the NLP's {nlp.piece_durations.size} thrust pieces over the whole flight: "
      f"waypoint miss {miss:.1e} m")
assert miss < 1e-6 and abs(t - nlp.duration) < 1e-9 * nlp.duration
