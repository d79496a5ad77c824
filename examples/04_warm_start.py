"""A receding-horizon loop: re-plan every 0.1 s, warm-starting each solve from the previous one.

``tofly.steer(..., hint=previous)`` starts the solver from the previous segment's costates. The
result is the same certified minimum as a cold solve, usually in one iteration.

Two loops. In the first the goal is fixed, so Bellman's principle of optimality gives an independent
check: the remainder of a minimum-time trajectory is itself minimum-time, so after k steps of dt the
re-planned duration must be exactly T0 − k dt. In the second the goal drifts, and each warm solve
is compared with a cold one.
"""

import numpy as np
import tofly
from tofly.defaults import PAPER_DRONE

A = PAPER_DRONE.accel_max  # 10.5 m/s²
G = np.array(PAPER_DRONE.gravity)  # (0, 0, -9.8) m/s²
DT = 0.1  # re-planning period, s

# --- Fixed goal ----------------------------------------------------------------------------------------
goal_r, goal_v = np.array([30.0, 20.0, 5.0]), np.array([4.0, 0.0, 0.0])
seg = tofly.steer((0, 0, 0), (0, 0, 0), goal_r, goal_v, accel_max=A, gravity=G)
t0, steps, warm_iters, cold_iters, worst = seg.duration, 0, 0, 0, 0.0
while seg.duration > DT:
    now = seg.sample(DT)  # fly DT along the current plan, then re-plan from where the drone is
    r, v = now.position[0], now.velocity[0]
    seg = tofly.steer(r, v, goal_r, goal_v, accel_max=A, gravity=G, hint=seg)  # warm start
    cold = tofly.steer(r, v, goal_r, goal_v, accel_max=A, gravity=G)
    steps += 1
    warm_iters += seg.iterations
    cold_iters += cold.iterations
    # Bellman: T_k = T0 − k·DT. The state handed over is rounded to float64 (~1e-15 relative), and the
    # solver's root is exact to a few ulps; 1e-10 of T0 allows for both, accumulated over ~60 steps.
    worst = max(worst, abs(seg.duration - (t0 - steps * DT)), abs(seg.duration - cold.duration))
    assert worst <= 1e-10 * t0, (steps, seg.duration, t0 - steps * DT, cold.duration)
print(f"fixed goal: {steps} re-plans, T0 = {t0:.6f} s; |T_k − (T0 − k dt)| and |warm − cold| ≤ {worst:.1e} s")
print(f"  iterations: warm {warm_iters} ({warm_iters / steps:.2f} per solve), cold {cold_iters} "
      f"({cold_iters / steps:.2f} per solve)")
assert warm_iters < cold_iters

# --- Drifting goal: steer to a target moving east at 2 m/s, matching its velocity ------------------
r, v = np.zeros(3), np.zeros(3)
target_r, target_v = np.array([40.0, 0.0, 10.0]), np.array([2.0, 0.0, 0.0])
seg, warm_iters, cold_iters = None, 0, 0
for _ in range(30):
    seg_new = tofly.steer(r, v, target_r, target_v, accel_max=A, gravity=G, hint=seg)
    cold = tofly.steer(r, v, target_r, target_v, accel_max=A, gravity=G)
    # Same certified minimum whatever the start of the iteration: agreement to 1e-12 relative.
    assert abs(seg_new.duration - cold.duration) <= 1e-12 * cold.duration
    warm_iters += seg_new.iterations
    cold_iters += cold.iterations
    seg = seg_new
    now = seg.sample(DT)
    r, v = now.position[0], now.velocity[0]
    target_r = target_r + target_v * DT
print(f"drifting goal: 30 re-plans, last plan {seg.duration:.3f} s; iterations warm {warm_iters}, "
      f"cold {cold_iters}")
