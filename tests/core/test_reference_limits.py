"""Tests of the limited-problem reference (tests/reference_limits.py) itself, not of tofly.

The reference is an oracle for tofly's tests with limits (speed, climb, descent, tilt, thrust rate,
hover ends), so it is checked here against textbook closed forms, against the unlimited reference
(tests/reference.py, a separate SOCP), against an independent ODE integration of its own control,
and for the structure its search relies on.

Sizes of tolerances, in one place:
- ``min_time_limited`` bisects to ``rel_tol = 1e-9`` (relative); its SOCP value ``m_N`` is accurate
  to about 1e-10 (a few 1e-8 in the worst, thrust-rate cases), which is also the relative accuracy
  in T near a crossing (``dm/dT ~ 1/T``). ``reference.min_time_reference`` bisects to 5e-10.
- Discretisation: both references are upper bounds on the continuous minimum time. For a straight
  accelerate-cruise-brake move with piecewise-constant thrust the excess is at most
  ``(a1 + a2) h^2 / (8 V)`` with ``h = T/N`` (derived in ``_acb_excess_bound`` below).
- ODE integration: DOP853 at ``rtol = 1e-12`` on each piece (no step straddles a kink of the
  control), so its error is ~1e-12 of the move's scale.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference as ref
import reference_limits as rl
from scipy.integrate import solve_ivp

ZERO = np.zeros(3)
G = np.array([0.0, 0.0, -9.81])
G_MAG = 9.81
UP = np.array([0.0, 0.0, 1.0])
A_MAX = 15.0

# min_time_limited's bisection (1e-9) plus the solver's accuracy in m (1e-10 typical): two results
# for the same discrete problem agree to ~2e-9; 1e-8 leaves room without hiding a wrong crossing
# (those are off by far more). The worst-case solver accuracy (a few 1e-8, thrust-rate problems)
# is covered by TOL_T_RATE.
TOL_T = 1e-8
TOL_T_RATE = 2e-7


def _rel(x: float, exact: float) -> float:
    return (x - exact) / exact


def _acb_excess_bound(T: float, N: int, a1: float, a2: float, v_cruise: float) -> float:
    """Upper bound on ``T_N - T*`` for an accelerate-cruise-brake move (piecewise-constant thrust).

    Build a discrete control for the horizon ``T* + delta``: full acceleration on whole pieces, then
    one partial piece so that the speed reaches ``V`` exactly at a node; cruise; braking mirrored at
    the end. On the partial piece the discrete speed is the chord of the ideal (concave, kinked)
    profile; with the kink at ``tau`` into the piece the area lost is ``a tau (h - tau) / 2 <= a h^2/8``.
    So the two phases lose at most ``(a1 + a2) h^2 / 8`` of distance, which cruising ``delta`` longer
    at ``V`` recovers once ``V delta >= (a1 + a2) h^2 / 8`` (then lowering the cruise speed a little
    lands exactly). Hence ``T_N <= T* + (a1 + a2) h^2 / (8 V)``; ``h`` is taken at the found ``T_N``
    (the bound at ``T*`` is smaller by a relative ``2 delta / T``, negligible).
    """
    h = T / N
    return (a1 + a2) * h * h / (8.0 * v_cruise)


# --------------------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------------------


def test_acb_without_a_binding_speed_limit_is_the_bang_bang_time() -> None:
    # A speed limit above the triangular peak changes nothing: T = 2 sqrt(D / a). Rounding only.
    t = rl.accelerate_cruise_brake_time(20.0, accel=A_MAX, max_speed=1e3)
    assert t == pytest.approx(ref.closed_form_rest_to_rest_1d(20.0, A_MAX), rel=1e-14)
    t_v = rl.vertical_cruise_time(10.0, accel_max=A_MAX, g=G_MAG)
    assert t_v == pytest.approx(ref.closed_form_rest_to_rest_vertical(10.0, A_MAX, G_MAG), rel=1e-14)


def test_acb_cruise_formula_by_hand() -> None:
    # D = 20, a = 15, V = 5: 1/3 s up to speed (5/6 m), the same to stop, 18.333 m at 5 m/s.
    t = rl.accelerate_cruise_brake_time(20.0, accel=15.0, max_speed=5.0)
    assert t == pytest.approx(2.0 / 3.0 + (20.0 - 5.0 / 3.0) / 5.0, rel=1e-14)
    # Both branches agree where the triangular peak equals V (D = V^2 / a): continuity.
    v = 5.0
    d = v * v / 15.0
    t_tri = rl.accelerate_cruise_brake_time(d, accel=15.0, max_speed=v * (1 + 1e-12))
    t_cru = rl.accelerate_cruise_brake_time(d, accel=15.0, max_speed=v * (1 - 1e-12))
    assert t_tri == pytest.approx(t_cru, rel=1e-9)
    # Asymmetric phases and end speeds: v0 = 1 -> V = 4 at a = 3 (1 s, 2.5 m), V -> vf = 2 at b = 6
    # (1/3 s, 1 m), cruise 6.5 m at 4 m/s.
    t = rl.accelerate_cruise_brake_time(10.0, accel=3.0, brake=6.0, max_speed=4.0, v0=1.0, vf=2.0)
    assert t == pytest.approx(1.0 + 1.0 / 3.0 + 6.5 / 4.0, rel=1e-14)


def test_acb_rejects_what_is_not_its_regime() -> None:
    with pytest.raises(ValueError):
        rl.accelerate_cruise_brake_time(1.0, accel=1.0, max_speed=5.0, v0=0.0, vf=4.0)  # needs 8 m
    with pytest.raises(ValueError):
        rl.accelerate_cruise_brake_time(1.0, accel=1.0, max_speed=3.0, v0=4.0)  # v0 above the limit
    with pytest.raises(ValueError):
        rl.vertical_cruise_time(1.0, accel_max=9.0, g=9.81)  # cannot hover


# --------------------------------------------------------------------------------------------
# (1) Without limits it is the unlimited reference
# --------------------------------------------------------------------------------------------


def _random_case(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return tuple(rng.normal(size=3) * s for s in (5.0, 3.0, 5.0, 3.0))  # type: ignore[return-value]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_without_limits_equals_the_unlimited_reference(seed: int) -> None:
    # Same discrete problem (piecewise-constant thrust on N pieces, least peak <= 1), formulated and
    # searched independently (reference.py: thrust-only SOCP, its own certified scan). Measured
    # differences <= 1.1e-9 relative; TOL_T = 1e-8.
    r0, v0, rf, vf = _random_case(seed)
    t_ref = ref.min_time_reference(r0, v0, rf, vf, A_MAX, G, N=300)
    res = rl.min_time_limited(r0, v0, rf, vf, accel_max=A_MAX, N=300)
    assert res.kind == "constant"
    assert abs(_rel(res.T, t_ref)) <= TOL_T
    # Limits that never bind (speeds, climb and descent far above anything this move reaches) leave
    # the time unchanged: same tolerance.
    loose = rl.min_time_limited(
        r0, v0, rf, vf, accel_max=A_MAX, N=300, max_speed=1e3, max_climb=1e3, max_descent=1e3
    )
    assert abs(_rel(loose.T, t_ref)) <= TOL_T


def test_piecewise_linear_without_limits_is_close_to_the_unlimited_reference() -> None:
    # A huge thrust-rate limit switches to piecewise-linear thrust: a different restriction of the
    # same continuous problem. Both are upper bounds within a few 1e-5 of the true optimum at
    # N = 300 (reference.py's measured range), so they agree to 1e-4. Measured 2.2e-6.
    rf = np.array([10.0, 3.0, 2.0])
    t_ref = ref.min_time_reference(ZERO, ZERO, rf, ZERO, A_MAX, G, N=300)
    res = rl.min_time_limited(ZERO, ZERO, rf, ZERO, accel_max=A_MAX, max_thrust_rate=1e6, N=300)
    assert res.kind == "linear"
    assert abs(_rel(res.T, t_ref)) <= 1e-4


# --------------------------------------------------------------------------------------------
# (2) Straight moves with a speed limit against accelerate-cruise-brake
# --------------------------------------------------------------------------------------------

A_H = math.sqrt(A_MAX**2 - G_MAG**2)  # horizontal acceleration while holding altitude

# (name, v0, rf, vf, keyword arguments, exact time, a1, a2, cruise speed)
ACB_CASES = [
    (
        "horizontal_zero_g",
        ZERO,
        [20.0, 0.0, 0.0],
        ZERO,
        dict(gravity=ZERO, max_speed=5.0),
        rl.accelerate_cruise_brake_time(20.0, accel=A_MAX, max_speed=5.0),
        A_MAX,
        A_MAX,
        5.0,
    ),
    (
        "horizontal_altitude_held",
        ZERO,
        [20.0, 0.0, 0.0],
        ZERO,
        dict(max_speed=5.0, max_climb=0.0, max_descent=0.0),
        rl.accelerate_cruise_brake_time(20.0, accel=A_H, max_speed=5.0),
        A_H,
        A_H,
        5.0,
    ),
    (
        "vertical_up_climb_limit",
        ZERO,
        [0.0, 0.0, 20.0],
        ZERO,
        dict(max_climb=3.0),
        rl.vertical_cruise_time(20.0, accel_max=A_MAX, g=G_MAG, max_climb=3.0),
        A_MAX - G_MAG,
        A_MAX + G_MAG,
        3.0,
    ),
    (
        "vertical_down_descent_and_speed",
        ZERO,
        [0.0, 0.0, -20.0],
        ZERO,
        dict(max_descent=2.0, max_speed=4.0),
        rl.vertical_cruise_time(-20.0, accel_max=A_MAX, g=G_MAG, max_descent=2.0, max_speed=4.0),
        A_MAX + G_MAG,
        A_MAX - G_MAG,
        2.0,
    ),
    (
        "flying_zero_g_end_speeds",
        np.array([20.0, 0.0, 0.0]),
        [10.0, 0.0, 0.0],
        np.array([20.0, 0.0, 0.0]),
        dict(gravity=ZERO, max_speed=21.0),
        rl.accelerate_cruise_brake_time(10.0, accel=A_MAX, max_speed=21.0, v0=20.0, vf=20.0),
        A_MAX,
        A_MAX,
        21.0,
    ),
]


@pytest.mark.parametrize(
    ("name", "v0", "rf", "vf", "kw", "t_exact", "a1", "a2", "vc"), ACB_CASES, ids=[c[0] for c in ACB_CASES]
)
def test_speed_limited_straight_move_matches_the_closed_form(
    name: str,
    v0: np.ndarray,
    rf: list,
    vf: np.ndarray,
    kw: dict,
    t_exact: float,
    a1: float,
    a2: float,
    vc: float,
) -> None:
    # 0 <= T_N - T* <= (a1 + a2) h^2 / (8 V) (see _acb_excess_bound), each side widened by TOL_T for
    # the bisection and the solver. Measured at N = 300: 1.0e-5 (bound 3.6e-5), 2.0e-5 (2.8e-5),
    # 5.9e-5 (9.7e-5), 1.9e-4 (2.1e-4), 7.6e-7 (9.5e-7) relative. The lower side fails if a limit is
    # violated (T below the true optimum), the upper side if the discretisation is not what is
    # claimed or a limit is imposed too tightly.
    N = 300
    res = rl.min_time_limited(ZERO, v0, rf, vf, accel_max=A_MAX, N=N, **kw)
    bound = _acb_excess_bound(res.T, N, a1, a2, vc) / t_exact
    err = _rel(res.T, t_exact)
    assert -TOL_T <= err <= bound + TOL_T, (err, bound)


def test_horizontal_move_with_free_altitude_is_between_the_two_1d_models() -> None:
    # Trading height lets the 3D optimum beat the altitude-held time (a_h = sqrt(A^2 - g^2)), but no
    # horizontal acceleration exceeds A. Measured 4.357 s between 4.333 and 4.441; the slack on each
    # side (1e-8 below; the discretisation bound above) is as in the closed-form test.
    N = 300
    res = rl.min_time_limited(ZERO, ZERO, [20.0, 0.0, 0.0], ZERO, accel_max=A_MAX, max_speed=5.0, N=N)
    lower = rl.accelerate_cruise_brake_time(20.0, accel=A_MAX, max_speed=5.0)
    upper = rl.accelerate_cruise_brake_time(20.0, accel=A_H, max_speed=5.0)
    assert lower * (1 - TOL_T) <= res.T <= upper + _acb_excess_bound(res.T, N, A_H, A_H, 5.0)
    assert res.T < upper * (1 - 1e-3)  # it does use the altitude (by 1.9 %)


# --------------------------------------------------------------------------------------------
# (3) The control, integrated independently, reaches the goal within every limit
# --------------------------------------------------------------------------------------------

# (name, v0, rf, keyword arguments, limits expected to be active)
CONTROL_CASES = [
    (
        "constant_pieces_all_state_limits",
        np.array([0.0, 0.0, -1.0]),
        [15.0, 4.0, -3.0],
        dict(max_speed=6.0, max_descent=1.5, max_climb=0.5, max_tilt=35.0),
        ("accel", "speed", "climb", "descent", "tilt"),
    ),
    (
        "linear_pieces_rate_and_hover",
        ZERO,
        [15.0, 4.0, 3.0],
        dict(max_speed=6.0, max_climb=1.5, max_tilt=35.0, max_thrust_rate=40.0, hover_ends=True),
        ("accel", "speed", "climb", "tilt", "rate"),
    ),
]


def _integrate_pieces(res: rl.LimitedReference, per_piece: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """DOP853 piece by piece on the returned thrust; returns sample times, positions, velocities."""
    h = res.T / res.N
    y = np.concatenate([res.r0, res.v0])
    s_r = max(float(np.abs(res.rf - res.r0).max()), A_MAX * res.T**2)
    s_v = max(float(np.abs(res.v0).max()), A_MAX * res.T)
    atol = np.array([1e-12 * s_r] * 3 + [1e-12 * s_v] * 3)
    ts, ys = [], []
    for k in range(res.N):
        t_a = k * h
        if res.kind == "linear":
            u0, u1 = res.thrust[k], res.thrust[k + 1]

            def rhs(
                t: float, y: np.ndarray, u0: np.ndarray = u0, u1: np.ndarray = u1, t_a: float = t_a
            ) -> np.ndarray:
                s = (t - t_a) / h
                return np.concatenate([y[3:], (1 - s) * u0 + s * u1 + G])

        else:
            u = res.thrust[k]

            def rhs(t: float, y: np.ndarray, u: np.ndarray = u) -> np.ndarray:
                return np.concatenate([y[3:], u + G])

        sol = solve_ivp(rhs, (t_a, t_a + h), y, method="DOP853", rtol=1e-12, atol=atol, dense_output=True)
        assert sol.success
        tt = np.linspace(t_a, t_a + h, per_piece, endpoint=False)
        ts.append(tt)
        ys.append(sol.sol(tt).T)
        y = sol.y[:, -1]
    ts.append(np.array([res.T]))
    ys.append(y[None, :])
    yy = np.vstack(ys)
    return np.concatenate(ts), yy[:, :3], yy[:, 3:]


@pytest.mark.parametrize(
    ("name", "v0", "rf", "kw", "active"), CONTROL_CASES, ids=[c[0] for c in CONTROL_CASES]
)
def test_control_integrated_by_solve_ivp_reaches_the_goal_within_the_limits(
    name: str, v0: np.ndarray, rf: list, kw: dict, active: tuple
) -> None:
    res = rl.min_time_limited(ZERO, v0, rf, ZERO, accel_max=A_MAX, N=300, **kw)
    assert res.peak <= 1.0
    t, r, v = _integrate_pieces(res, per_piece=9)
    # Goal: the SOCP's end-state residual is <= 1e-9 of (A T, A T^2) (measured ~1e-13) plus the
    # integration's ~1e-12; 1e-8 of the move's scale covers both.
    assert np.allclose(r[-1], rf, rtol=0.0, atol=1e-8 * A_MAX * res.T**2)
    assert np.allclose(v[-1], ZERO, rtol=0.0, atol=1e-8 * A_MAX * res.T)
    # The closed-form states of the reference agree with the ODE solution (integration error only).
    r_s, v_s = res.sample(t)
    assert np.abs(r_s - r).max() <= 1e-9 * A_MAX * res.T**2
    assert np.abs(v_s - v).max() <= 1e-9 * A_MAX * res.T
    # Limits on ~2700 dense samples. The exact trajectory satisfies them by construction (node and
    # control-point constraints and convexity); the samples differ from it only by the integration
    # error, so a relative 1e-8 of each limit is ample. The thrust is sampled without integration:
    # rounding only (1e-12).
    u = res.thrust_at(np.minimum(t, res.T))
    un = np.linalg.norm(u, axis=1)
    seen = {"accel": un.max() / A_MAX}
    assert un.max() <= A_MAX * (1 + 1e-12)
    if "max_speed" in kw:
        sp = np.linalg.norm(v, axis=1).max()
        seen["speed"] = sp / kw["max_speed"]
        assert sp <= kw["max_speed"] * (1 + 1e-8)
    if "max_climb" in kw:
        seen["climb"] = (v @ UP).max() / kw["max_climb"]
        assert (v @ UP).max() <= kw["max_climb"] + 1e-8 * kw.get("max_speed", A_MAX * res.T)
    if "max_descent" in kw:
        seen["descent"] = (-v @ UP).max() / kw["max_descent"]
        assert (-v @ UP).max() <= kw["max_descent"] + 1e-8 * kw.get("max_speed", A_MAX * res.T)
    if "max_tilt" in kw:
        cos_t = math.cos(math.radians(kw["max_tilt"]))
        assert np.all(u @ UP >= un * cos_t - 1e-12 * A_MAX)
        seen["tilt"] = float(np.max(np.degrees(np.arccos(np.clip((u @ UP) / un, -1, 1))))) / kw["max_tilt"]
    if "max_thrust_rate" in kw:
        # Piecewise linear: the rate is constant on each piece; also by finite differences of the
        # dense samples (inside pieces, so exact up to rounding).
        rate = np.linalg.norm(np.diff(res.thrust, axis=0), axis=1) / (res.T / res.N)
        fd = np.linalg.norm(np.diff(u, axis=0), axis=1) / np.diff(t)
        seen["rate"] = rate.max() / kw["max_thrust_rate"]
        assert rate.max() <= kw["max_thrust_rate"] * (1 + 1e-12)
        assert fd.max() <= kw["max_thrust_rate"] * (1 + 1e-9)
    if kw.get("hover_ends"):
        assert np.array_equal(res.thrust_at(0.0), -G) and np.array_equal(res.thrust_at(res.T), -G)
    # Each listed limit is active (within 1 %; measured >= 0.99995 for all), so the checks above are
    # not vacuous: the optimum presses on every one of them.
    for key in active:
        assert seen[key] >= 0.99, (key, seen)


# --------------------------------------------------------------------------------------------
# (4) Tightening a limit never shortens the time
# --------------------------------------------------------------------------------------------

UP_MOVE = [12.0, 4.0, 3.0]
DOWN_MOVE = [12.0, 4.0, -3.0]
# (name, goal, common keyword arguments, limit, loose value, tight value, binds when tight)
TIGHTEN = [
    ("accel", UP_MOVE, {}, "accel_max", 15.0, 12.0, True),
    ("speed", UP_MOVE, {}, "max_speed", 8.0, 5.0, True),
    ("speed_not_binding", UP_MOVE, {}, "max_speed", 100.0, 50.0, False),
    ("climb", UP_MOVE, {}, "max_climb", 3.0, 1.0, True),
    ("descent", DOWN_MOVE, {}, "max_descent", 3.0, 1.0, True),
    ("tilt", UP_MOVE, {}, "max_tilt", 60.0, 25.0, True),
    ("thrust_rate", UP_MOVE, {}, "max_thrust_rate", 300.0, 15.0, True),
    ("thrust_rate_not_binding", UP_MOVE, {}, "max_thrust_rate", 300.0, 100.0, False),
    ("hover_ends", UP_MOVE, {"max_thrust_rate": 100.0}, "hover_ends", False, True, True),
]


@pytest.mark.parametrize(
    ("name", "goal", "common", "key", "loose", "tight", "binds"), TIGHTEN, ids=[c[0] for c in TIGHTEN]
)
def test_tightening_a_limit_does_not_shorten_the_time(
    name: str, goal: list, common: dict, key: str, loose: object, tight: object, binds: bool
) -> None:
    # At each T the tight discrete problem is a subset of the loose one (same N, same kind of
    # pieces), so its first feasible T is not earlier; both are found to rel_tol plus the solver's
    # accuracy: TOL_T_RATE (the thrust-rate cases are the least accurate). N = 60 keeps it quick:
    # the nesting holds for every N.
    kw = {"accel_max": A_MAX, "N": 60, **common}
    t_loose = rl.min_time_limited(ZERO, ZERO, goal, ZERO, **{**kw, key: loose}).T
    t_tight = rl.min_time_limited(ZERO, ZERO, goal, ZERO, **{**kw, key: tight}).T
    assert t_tight >= t_loose * (1 - TOL_T_RATE)
    if binds:
        assert t_tight >= t_loose * (1 + 1e-3)  # each tight limit costs at least 0.1 % here
    else:
        assert t_tight <= t_loose * (1 + TOL_T_RATE)


# --------------------------------------------------------------------------------------------
# (5) A feasible set of T that is not an interval
# --------------------------------------------------------------------------------------------

# Zero gravity, flying at 20 m/s along x, goal 10 m ahead with the same velocity, A = 15. It is the
# 1D problem (thrust along x): reachable at T iff 20 |0.5 - T| <= A T^2 / 4 (best is bang-bang with
# its switch at T/2, on a node for even N, so the discrete problem is exact). That holds on
# [T1, T2] and [T3, inf) with T1 = (-20 + sqrt(550))/7.5 = 0.4603, T2 = (20 - sqrt(250))/7.5 = 0.5585,
# T3 = (20 + sqrt(250))/7.5 = 4.7749.
V_FLY = np.array([20.0, 0.0, 0.0])
R_FLY = np.array([10.0, 0.0, 0.0])
T1 = (-20.0 + math.sqrt(550.0)) / 7.5
T2 = (20.0 - math.sqrt(250.0)) / 7.5
T3 = (20.0 + math.sqrt(250.0)) / 7.5


def _plain_bisection(kw: dict, lo: float, hi: float) -> float:
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if rl.least_peak_limited(ZERO, V_FLY, R_FLY, V_FLY, mid, **kw) <= 1.0:
            hi = mid
        else:
            lo = mid
    return hi


def test_the_scan_finds_the_first_window_where_bisection_finds_the_last() -> None:
    kw = dict(accel_max=A_MAX, gravity=ZERO, N=60)
    res = rl.min_time_limited(ZERO, V_FLY, R_FLY, V_FLY, **kw)
    # Exact discrete problem: only bisection and solver (TOL_T). Measured 4.9e-10.
    assert abs(_rel(res.T, T1)) <= TOL_T
    # Not an interval: feasible in the first window and late, not in between (m at the probes is
    # 0.0, 2.67 and 0.96: far from 1).
    m = [rl.least_peak_limited(ZERO, V_FLY, R_FLY, V_FLY, T, **kw) for T in (0.5, 1.0, 5.0)]
    assert m[0] <= 1.0 < m[1] and m[2] <= 1.0
    # Plain bisection on a wide bracket converges to the start of the last window.
    assert abs(_rel(_plain_bisection(kw, 0.1, 10.0), T3)) <= 1e-9


def test_a_scan_started_inside_the_gap_crosses_it_by_certified_steps() -> None:
    # From t_lo = 0.6 (inside the gap (T2, T3)) the next feasible T is T3. The necessary windows only
    # rule out (0.667, 2.0), so (2.0, T3) is crossed by the dual steps alone.
    kw = dict(accel_max=A_MAX, gravity=ZERO, N=60)
    res = rl.min_time_limited(ZERO, V_FLY, R_FLY, V_FLY, t_lo=0.6, **kw)
    assert abs(_rel(res.T, T3)) <= TOL_T
    assert res.certified and res.n_solves <= 40  # measured 11
    # Nothing before it was feasible: a grid through the gap (m_N > 1 by at least 1e-3 there, except
    # at the ends, which are left out by 1 %).
    for T in np.linspace(0.6, 0.99 * T3, 25):
        assert rl.least_peak_limited(ZERO, V_FLY, R_FLY, V_FLY, float(T), **kw) > 1.0


def test_dual_bound_from_one_horizon_stays_below_m_at_others() -> None:
    # The certificate behind the scan: duals of the solve at T = 1.0 bound m_N(T') from below at every
    # T' where phi > 0 (weak duality), here with a speed limit as well. 1e-7 allows for the dual gap.
    lim = rl._make_limits(A_MAX, ZERO, 21.0, None, None, None, None, False)
    prob = rl._Problem(ZERO, V_FLY, R_FLY, V_FLY, lim, 60)
    s = prob.solve(1.0)
    assert s.peak > 1.0 and s.z is not None
    assert prob.dual_lower_bound(s.z, 1.0) == pytest.approx(s.peak, rel=1e-7)
    checked = 0
    for T in (0.3, 0.5, 0.7, 1.5, 2.5, 4.0, 6.0):
        lb = prob.dual_lower_bound(s.z, T)
        if math.isfinite(lb):
            checked += 1
            assert lb <= prob.solve(T).peak + 1e-7
    assert checked >= 5


def test_first_window_with_gravity_and_a_speed_limit() -> None:
    # In gravity the same flight has the same structure (unlimited: the scan agrees with
    # reference.py, TOL_T; plain bisection lands past 5.9 s). With max_speed = 21 the first window
    # starts later (an exact accelerate-cruise-brake time without gravity, 0.4794 s) and plain
    # bisection still finds the late window.
    kw = dict(accel_max=A_MAX, N=60)
    res = rl.min_time_limited(ZERO, V_FLY, R_FLY, V_FLY, **kw)
    t_ref = ref.min_time_reference(ZERO, V_FLY, R_FLY, V_FLY, A_MAX, G, N=60)
    assert abs(_rel(res.T, t_ref)) <= TOL_T
    assert _plain_bisection(kw, 0.1, 10.0) > 5.0
    kw0 = dict(accel_max=A_MAX, gravity=ZERO, N=60, max_speed=21.0)
    res0 = rl.min_time_limited(ZERO, V_FLY, R_FLY, V_FLY, **kw0)
    t_acb = rl.accelerate_cruise_brake_time(10.0, accel=A_MAX, max_speed=21.0, v0=20.0, vf=20.0)
    assert -TOL_T <= _rel(res0.T, t_acb) <= _acb_excess_bound(res0.T, 60, A_MAX, A_MAX, 21.0) / t_acb + TOL_T
    assert _plain_bisection(kw0, 0.1, 10.0) > 4.0


# --------------------------------------------------------------------------------------------
# Input checks and lower bounds
# --------------------------------------------------------------------------------------------


def test_bad_inputs_are_rejected() -> None:
    with pytest.raises(ValueError):  # the start already exceeds the speed limit
        rl.min_time_limited(ZERO, [5.0, 0.0, 0.0], [10.0, 0.0, 0.0], ZERO, accel_max=A_MAX, max_speed=4.0)
    with pytest.raises(ValueError):  # tilt out of range
        rl.min_time_limited(ZERO, ZERO, [10.0, 0.0, 0.0], ZERO, accel_max=A_MAX, max_tilt=120.0)
    with pytest.raises(ValueError):  # a t_lo that is already feasible is not a lower bound
        rl.min_time_limited(ZERO, ZERO, [10.0, 0.0, 0.0], ZERO, accel_max=A_MAX, N=30, t_lo=5.0)
    with pytest.raises(RuntimeError):  # climbing with max_climb = 0
        rl.min_time_limited(ZERO, ZERO, [0.0, 0.0, 5.0], ZERO, accel_max=A_MAX, max_climb=0.0)


def test_lower_bound_is_below_every_result() -> None:
    # The necessary windows are a relaxation: their first left end is below the continuous optimum,
    # hence below every discrete result (cases from the tests above; strict, by construction).
    for v0, rf, kw in [
        (ZERO, [20.0, 0.0, 0.0], dict(max_speed=5.0)),
        (ZERO, [0.0, 0.0, 20.0], dict(max_climb=3.0)),
        (ZERO, [15.0, 4.0, 3.0], dict(max_tilt=25.0)),
    ]:
        lb = rl.lower_bound_limited(ZERO, v0, rf, ZERO, accel_max=A_MAX, **kw)
        res = rl.min_time_limited(ZERO, v0, rf, ZERO, accel_max=A_MAX, N=60, **kw)
        assert 0.0 < lb <= res.T
