"""A batch of two-point solves with `tofly.steer_many`, bad rows included.

10,000 random goals are solved in parallel in Rust, without a Python loop, together with three
special rows: a goal with a NaN (invalid input), a drone too weak to hover (infeasible) and a
vertical rest-to-rest climb, whose minimum time has a closed form. A bad row never spoils the
others: each row has its own status and message.

Checks: the closed form of the climb; for every solved row, two necessary conditions that any
trajectory with ‖u‖ ≤ accel_max satisfies (so no duration can be too short); the end state of a
few sampled segments; and that a batch row equals the single solve `tofly.steer` of the same row.
"""

import time

import numpy as np
import tofly
from tofly.defaults import PAPER_DRONE

A = PAPER_DRONE.accel_max  # 10.5 m/s²
G = np.array(PAPER_DRONE.gravity)  # (0, 0, -9.8) m/s²
B = 10_000

rng = np.random.default_rng(7)
r0 = np.zeros((B, 3))
v0 = rng.uniform(-3.0, 3.0, (B, 3))
rf = rng.uniform(-50.0, 50.0, (B, 3))
vf = rng.uniform(-3.0, 3.0, (B, 3))
accel_max = np.full(B, A)  # a scalar works too; an array gives each row its own drone

BAD, WEAK, CLIMB, HEIGHT = 0, 1, 2, 50.0
rf[BAD] = (np.nan, 0.0, 0.0)  # invalid input
accel_max[WEAK] = 5.0  # below |g| = 9.8: this drone cannot even hover
v0[WEAK] = vf[WEAK] = 0.0
rf[WEAK] = (10.0, 0.0, 0.0)
v0[CLIMB] = vf[CLIMB] = 0.0  # rest to rest, straight up
rf[CLIMB] = (0.0, 0.0, HEIGHT)

t0 = time.perf_counter()
res = tofly.steer_many(r0, v0, rf, vf, accel_max=accel_max, gravity=G)
elapsed = time.perf_counter() - t0
status = [tofly.BatchStatus(code) for code in res.status]  # the per-row outcome
solved = res.status == tofly.BatchStatus.SOLVED
print(f"{len(res)} problems in {elapsed * 1e3:.0f} ms: {np.count_nonzero(solved)} solved")
for i in (BAD, WEAK, CLIMB):
    print(f"  row {i}: {status[i].name:<13} {res.message(i) or f'T = {res.duration[i]:.6f} s'}")
assert status[BAD] is tofly.BatchStatus.INVALID_INPUT and res.segment(BAD) is None
assert status[WEAK] is tofly.BatchStatus.INFEASIBLE and np.isnan(res.duration[WEAK])
assert np.all(solved[3:]), "every random row is reachable for the paper's drone"
assert np.all(np.isnan(res.duration) == ~solved)

# --- The climb: full thrust up, then full thrust down (bang-bang) -------------------------------
# Accelerate at A − g, brake at A + g: peak speed v = sqrt(h (A² − g²) / A), time T = 2 A v / (A² − g²).
g = np.linalg.norm(G)
v_peak = np.sqrt(HEIGHT * (A**2 - g**2) / A)
t_climb = 2.0 * A * v_peak / (A**2 - g**2)
print(f"  climb of {HEIGHT} m: closed form {t_climb:.12f} s, tofly {res.duration[CLIMB]:.12f} s")
# Both are computed in float64 from the same data; 1e-10 relative allows for the solver's root
# tolerance and the ~30 roundings of each computation.
assert abs(res.duration[CLIMB] - t_climb) <= 1e-10 * t_climb

# --- Necessary conditions for every solved row ---------------------------------------------------
# Whatever the thrust, r(T) − (r0 + v0 T + g T²/2) = ∫∫u and v(T) − (v0 + g T) = ∫u, so
# ‖Δr_ballistic‖ ≤ A T²/2 and ‖Δv_ballistic‖ ≤ A T. A duration below the minimum would break one.
T = res.duration[solved]
dr = rf[solved] - r0[solved] - v0[solved] * T[:, None] - 0.5 * G * T[:, None] ** 2
dv = vf[solved] - v0[solved] - G * T[:, None]
amax = accel_max[solved]
# 1e-9 relative: the end-state tolerance of tofly's verification, relative to the problem's data.
assert np.all(np.linalg.norm(dr, axis=1) <= 0.5 * amax * T**2 * (1 + 1e-9))
assert np.all(np.linalg.norm(dv, axis=1) <= amax * T * (1 + 1e-9))
print(f"  durations {T.min():.3f} .. {T.max():.3f} s, each consistent with ‖u‖ ≤ accel_max")

# --- A few rows in detail --------------------------------------------------------------------------
for i in (CLIMB, 3, B - 1):
    seg = res.segment(i)
    end = seg.sample(seg.duration)
    # End state to 1e-9 of the problem's length (~100 m) and speed: the guarantee of every solve.
    assert np.allclose(end.position[0], rf[i], rtol=0.0, atol=1e-9 * 200.0)
    assert np.allclose(end.velocity[0], vf[i], rtol=0.0, atol=1e-9 * 50.0)
    single = tofly.steer(r0[i], v0[i], rf[i], vf[i], accel_max=accel_max[i], gravity=G)
    # The batch runs the same solver on the same data, so the durations agree to a few ulps.
    assert abs(single.duration - res.duration[i]) <= 1e-13 * single.duration
print("  batch rows equal single solves; end states reach the goals")
