"""Two-point steering: the README's example, checked.

One minimum-time solve between two states with the paper's drone (‖u‖ ≤ 10.5 m/s², g = 9.8 m/s²
along −z): its duration, a sampled trajectory, the costates, the Hamiltonian and the exact
sensitivities of the minimum time. Each printed quantity is checked independently:

- the thrust is integrated with SciPy's ODE solver from the navigation formula u ∝ η − ξ t, and the
  end state is compared with the goal;
- the costates obey the adjoint equations (p constant, q̇ = −p) and give H = 0 when H is recomputed
  here from the sampled state;
- the sensitivities agree with central finite differences of re-solved durations.
"""

import numpy as np
import tofly
from scipy.integrate import solve_ivp
from tofly.defaults import PAPER_DRONE

A = PAPER_DRONE.accel_max  # 10.5 m/s²
G = np.array(PAPER_DRONE.gravity)  # (0, 0, -9.8) m/s²

r0, v0 = np.zeros(3), np.zeros(3)  # start at rest at the origin
rf, vf = np.array([30.0, 20.0, 5.0]), np.array([4.0, 0.0, 0.0])  # arrive there at 4 m/s east

seg = tofly.steer(r0, v0, rf, vf, accel_max=A, gravity=G)
T = seg.duration
print(f"minimum time {T:.6f} s ({seg.iterations} outer iterations)")

# --- Sampling: (N, 3) arrays, acceleration = thrust + gravity ------------------------------------
t = np.linspace(0.0, T, 100)
s = seg.sample(t)
print(f"end state sampled: r = {np.round(s.position[-1], 9) + 0.0}, v = {np.round(s.velocity[-1], 9) + 0.0}")
assert np.allclose(s.acceleration, s.thrust + G, rtol=0.0, atol=1e-12)
# On a minimum-time arc the thrust is saturated: ‖u‖ = accel_max. Relative 1e-9 is the bound that
# tofly.plan verifies; the norm of a float64 vector is exact to a few ulps, far below it.
norms = np.linalg.norm(s.thrust, axis=1)
assert np.all(np.abs(norms - A) <= 1e-9 * A), norms

# --- Independent check: integrate the navigation formula with SciPy -----------------------------
eta, xi = seg.navigation_vectors  # thrust direction ∝ η − ξ t (the paper's formula), ‖η‖ = 1


def thrust(time: float) -> np.ndarray:
    d = eta - xi * time
    return A * d / np.linalg.norm(d)


assert np.allclose(s.thrust, np.array([thrust(x) for x in t]), rtol=0.0, atol=1e-9 * A)
ode = solve_ivp(lambda _t, x: np.concatenate([x[3:], thrust(_t) + G]), (0.0, T), np.concatenate([r0, v0]),
                method="DOP853", rtol=1e-12, atol=1e-12)
miss = ode.y[:, -1] - np.concatenate([rf, vf])
print(f"SciPy DOP853 end state minus goal: {np.max(np.abs(miss)):.1e} (m, m/s)")
# DOP853 at rtol = atol = 1e-12 over ~6 s on a smooth right-hand side: its global error is ~1e-12 of
# the ~40 m / ~20 m/s state (measured 1e-12); 1e-8 leaves four orders of margin and would still catch
# any wrong duration or thrust direction (a 1e-6 s error in T moves the end by ~1e-5 m).
assert ode.success and np.max(np.abs(miss)) < 1e-8, miss

# --- Costates, scaled so that H = 0 --------------------------------------------------------------
p, q = seg.costates(t)  # p (3,) is constant; q (N, 3) is the velocity costate at each time
assert np.allclose(q, q[0] - np.outer(t, p), rtol=0.0, atol=1e-12)  # adjoint equation q̇ = −p
h_here = 1.0 + s.velocity @ p + np.sum(q * s.acceleration, axis=1)  # H = 1 + p·v + q·(u + g)
h_core = seg.hamiltonian(t)
print(f"max |H| along the arc: {np.max(np.abs(h_here)):.1e} (recomputed here), "
      f"{np.max(np.abs(h_core)):.1e} (Segment.hamiltonian)")
# H is a sum of O(1) terms (1, p·v, q·(u+g)); float64 rounding leaves ~1e-15, and 1e-9 is the
# relative accuracy tofly guarantees for the end state, a loose but meaningful bound here.
assert np.max(np.abs(h_here)) < 1e-9 and np.max(np.abs(h_core)) < 1e-9

# --- Sensitivities: exact gradients of T, against central differences ----------------------------
sens = seg.sensitivities
print(f"dT/dv0 = {np.round(sens.start_velocity, 6)} s²/m, dT/daccel_max = {sens.accel_max:.6f} s³/m")
# The envelope theorem: ∂T/∂v0 = q(0) and ∂T/∂rf = −p, the costates themselves.
assert np.array_equal(sens.start_velocity, q[0]) and np.array_equal(sens.end_position, -p)
# Step h: truncation error h² T'''/6 (measured at most 3e-8, for accel_max) plus the rounding of the
# re-solved durations divided by h (~1e-15 T / 1e-4 ~ 1e-10).
h = 1e-4


def duration(**change: np.ndarray | float) -> float:
    args = {"start_velocity": v0, "end_position": rf, "accel_max": A} | change
    return tofly.steer(r0, args["start_velocity"], args["end_position"], vf, accel_max=args["accel_max"],
                       gravity=G).duration


fd_v0 = np.array([(duration(start_velocity=v0 + h * e) - duration(start_velocity=v0 - h * e)) / (2 * h)
                  for e in np.eye(3)])
fd_rf = np.array([(duration(end_position=rf + h * e) - duration(end_position=rf - h * e)) / (2 * h)
                  for e in np.eye(3)])
fd_a = (duration(accel_max=A + h) - duration(accel_max=A - h)) / (2 * h)
# 1e-6 absolute on gradients of order 0.1-2.4: thirty times the finite-difference error above.
assert np.allclose(fd_v0, sens.start_velocity, rtol=0.0, atol=1e-6), fd_v0 - sens.start_velocity
assert np.allclose(fd_rf, sens.end_position, rtol=0.0, atol=1e-6), fd_rf - sens.end_position
assert abs(fd_a - sens.accel_max) < 1e-6, fd_a - sens.accel_max
print("sensitivities agree with finite differences to 1e-6")
