"""What a quadrotor can fly: the README's tofly.Limits example, checked.

The paper's drone steered from rest to rest 30 m east, 20 m north and 5 m up within a top speed,
climb and descent rates, a tilt cone, a thrust-rate limit and hover at both ends; then the same
limits through waypoints. Checked independently of the direct method:

- a vertical climb with only a speed limit against the textbook accelerate-cruise-brake time (the
  ramps are a restriction, so the answer is never below it, and within 1e-3 of it);
- every limit on 20,001 samples of each returned trajectory;
- the returned thrust integrated with SciPy's ODE solver reaches the goal.
"""

import math

import numpy as np
import tofly
from scipy.integrate import solve_ivp
from tofly.defaults import PAPER_DRONE

A = PAPER_DRONE.accel_max  # 10.5 m/s²
G = np.array(PAPER_DRONE.gravity)  # (0, 0, -9.8) m/s²
Z = np.zeros(3)

lim = tofly.Limits(
    accel_max=A, max_speed=5, max_climb=2, max_descent=1.5, max_tilt=35, max_thrust_rate=20, hover_ends=True
)
goal = np.array([30.0, 20.0, 5.0])
traj = tofly.steer(Z, Z, goal, Z, limits=lim, gravity=G)
free = tofly.steer(Z, Z, goal, Z, accel_max=A, gravity=G)
cert = traj.certificate
print(f"within the limits {traj.duration:.4f} s ({traj.method}); without them {free.duration:.4f} s")
print(f"proven: no trajectory takes {cert.infeasible_at:.4f} s, none is faster than {cert.lower_bound:.4f} s")


def check(tr: tofly.Trajectory) -> None:
    """Every limit on dense samples. Slack 1e-7 relative (the verifier's own); the tilt as the verifier
    reads it, u·e ≥ ‖u‖ (cos θ − 1e-7) − 1e-7 A, where a coasting thrust of rounding size may point
    anywhere."""
    s = tr.sample(np.linspace(0.0, tr.duration, 20001))
    up = -G / np.linalg.norm(G)
    u, v = s.thrust, s.velocity
    assert np.max(np.linalg.norm(u, axis=1)) <= A * (1 + 1e-7)
    assert np.max(np.linalg.norm(v, axis=1)) <= lim.max_speed * (1 + 1e-7)
    assert np.max(v @ up) <= lim.max_climb * (1 + 1e-7) and np.max(-(v @ up)) <= lim.max_descent * (1 + 1e-7)
    cos_t = math.cos(math.radians(lim.max_tilt))
    assert np.min(u @ up - np.linalg.norm(u, axis=1) * (cos_t - 1e-7)) >= -1e-7 * A
    # The rate from differences of the samples (a ramp is linear: exact up to rounding).
    rate = np.linalg.norm(np.diff(u, axis=0), axis=1) / np.diff(s.time)
    assert np.max(rate) <= lim.max_thrust_rate * (1 + 1e-6)
    assert np.allclose(u[[0, -1]], -G, atol=1e-6)  # hover at both ends


check(traj)
# SciPy integration of the returned thrust, the ramps' kinks as steps (rtol 1e-10: misses ~1e-8 m).
knots = traj.node_times
r, v = Z.copy(), Z.copy()
for a, b in zip(knots[:-1], knots[1:], strict=True):
    sol = solve_ivp(
        lambda t, y: np.concatenate([y[3:], traj.sample(min(t, traj.duration)).thrust[0] + G]),
        (a, b),
        np.concatenate([r, v]),
        rtol=1e-10,
        atol=1e-12,
    )
    r, v = sol.y[:3, -1], sol.y[3:, -1]
assert np.linalg.norm(r - goal) <= 1e-6 and np.linalg.norm(v) <= 1e-6
print(f"integrated end state: {np.linalg.norm(r - goal):.1e} m and {np.linalg.norm(v):.1e} m/s from the goal")

# A vertical climb with a speed limit: accelerate at A − g, cruise at V, brake at A + g (the ball lets
# the thrust point down), the textbook time.
V, H = 3.0, 20.0
climb = tofly.steer(Z, Z, [0, 0, H], Z, limits=tofly.Limits(accel_max=A, max_speed=V), gravity=G)
a_up, a_down = A - 9.8, A + 9.8
textbook = V / a_up + V / a_down + (H - V**2 / (2 * a_up) - V**2 / (2 * a_down)) / V
assert textbook * (1 - 1e-9) <= climb.duration <= textbook * (1 + 1e-3)
print(f"vertical climb {climb.duration:.5f} s, textbook {textbook:.5f} s")

wp = [(0, 0, 10), (10, 0, 10), (20, 0, 10), (20, 8, 10), (10, 8, 10), (0, 8, 10)]
plan = tofly.plan(wp, limits=lim, gravity=G)
check(plan)
stop = plan.optimizer.stop.value
print(f"through {len(wp)} waypoints within the limits {plan.duration:.3f} s ({plan.method}, {stop})")
