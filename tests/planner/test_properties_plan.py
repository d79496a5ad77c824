"""Property tests of ``tofly.plan`` (methods optimal, pmp and, on a few small cases, nlp) and of the
``Trajectory`` it returns. The contract: a verified result or a typed error (``properties``).

A returned trajectory is checked independently: each segment's sampled thrust is integrated (adaptive
quadrature of the thrust moments) from the waypoint and the velocity the trajectory reports there; it must
reach the next waypoint (1e-6 m, the documented WAYPOINT_TOL) with the next reported velocity (continuity),
its thrust norm must stay within accel_max (1 + 1e-9, the documented THRUST_TOL) and its waypoint speeds
within their caps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import tofly
from hypothesis import example, given, settings
from hypothesis import strategies as st
from properties import (
    EPS,
    MALFORMED_VECTORS,
    NO_SHRINK,
    NOT_A_NUMBER,
    NOT_A_REAL,
    NOT_POSITIVE,
    assert_no_breaches,
    call,
    check_segment,
    expect_invalid,
    log_uniform,
    malformed_vectors,
    must,
    norm,
    scaled_vectors,
    thrust_moments,
    unit_vectors,
)

#: The documented verification of every plan (python/tofly/plan.py): waypoints to 1e-6 m (or 1e-12 of the
#: segment's length), thrust norm to 1e-9 relative, waypoint speeds to 1e-6 relative of their caps.
WAYPOINT_TOL = 1e-6
THRUST_TOL = 1e-9
CAP_RTOL = 1e-6


@st.composite
def plan_problems(draw: st.DrawFn, max_waypoints: int = 5) -> dict[str, Any]:
    """2 to ``max_waypoints`` waypoints 0.1 m to 300 m apart, thrust to spare, optional caps, velocities."""
    n = draw(st.integers(2, max_waypoints))
    start = draw(scaled_vectors(-2, 3))
    steps = [draw(st.builds(lambda u, s: u * s, unit_vectors(), log_uniform(-1, 2.5))) for _ in range(n - 1)]
    wp = np.vstack([start, start + np.cumsum(steps, axis=0)])
    kind = draw(st.sampled_from(["earth", "zero", "any"]))
    g = {"earth": np.array([0.0, 0.0, -9.8]), "zero": np.zeros(3)}.get(kind)
    if g is None:
        g = draw(unit_vectors()) * draw(st.floats(0.5, 20.0))
    gn = norm(g)
    a = gn * (1 + draw(log_uniform(-1.5, 1))) if gn > 0 else draw(log_uniform(-0.5, 1.5))
    v0 = draw(st.one_of(st.just(np.zeros(3)), scaled_vectors(-1, 1)))
    vf = draw(st.one_of(st.just(np.zeros(3)), scaled_vectors(-1, 1)))
    floor = max(norm(v0), norm(vf))
    cap_kind = draw(st.sampled_from(["none", "scalar", "array", "inf"]))
    if cap_kind == "none":
        cap: Any = None
    elif cap_kind == "inf":
        cap = np.inf
    elif cap_kind == "scalar":
        cap = floor * 1.01 + draw(log_uniform(-0.5, 1.5))
    else:
        cap = np.array([draw(st.one_of(st.just(0.0), log_uniform(-0.5, 1.5))) for _ in range(n)])
        cap[0] = max(cap[0], 1.01 * norm(v0))
        cap[-1] = max(cap[-1], 1.01 * norm(vf))
    return dict(
        waypoints=wp, accel_max=float(a), gravity=g, start_velocity=v0, end_velocity=vf, speed_cap=cap
    )


def _caps(p: dict[str, Any]) -> np.ndarray:
    n = len(p["waypoints"])
    cap = p["speed_cap"]
    return np.full(n, np.inf) if cap is None else np.broadcast_to(np.asarray(cap, dtype=float), (n,))


def check_trajectory(traj: tofly.Trajectory, p: dict[str, Any], method: str) -> None:
    """Independent verification of a plan (see the module docstring)."""
    wp = np.asarray(p["waypoints"], dtype=float)
    n = len(wp)
    a, g = p["accel_max"], np.asarray(p["gravity"], dtype=float)
    assert traj.method == method
    assert np.array_equal(traj.waypoints, wp)
    d = traj.segment_durations
    assert d.shape == (n - 1,) and np.all(np.isfinite(d)) and np.all(d > 0), d
    assert traj.duration == pytest.approx(float(np.sum(d)), rel=1e-15)
    assert np.allclose(traj.waypoint_times, np.concatenate([[0.0], np.cumsum(d)]), rtol=1e-15, atol=0)
    vel = traj.waypoint_velocities
    assert vel.shape == (n, 3) and np.all(np.isfinite(vel))
    # The imposed end velocities: exactly as given (optimal and pmp keep them; the NLP imposes them as
    # equality constraints, met to IPOPT's tolerance, 1e-9 with margin).
    assert np.allclose(vel[0], p["start_velocity"], rtol=0, atol=1e-9)
    assert np.allclose(vel[-1], p["end_velocity"], rtol=0, atol=1e-9)
    caps = _caps(p)
    speeds = norm(vel, axis=1)
    assert np.all(speeds <= caps * (1 + CAP_RTOL) + 1e-12), (speeds, caps)
    edges = traj.waypoint_times
    for i in range(n - 1):
        T = float(d[i])
        t0 = float(edges[i])

        def thrust(ts: np.ndarray, t0: float = t0, T: float = T) -> np.ndarray:
            # Strictly inside segment i: at its very end the sampler may hand over to segment i + 1.
            return traj.sample(np.clip(t0 + ts, t0, min(t0 + T * (1 - 1e-15), traj.duration))).thrust

        # The NLP's thrust jumps at the ends of its pieces (NlpResult.piece_durations).
        cuts = np.cumsum(traj.nlp.piece_durations[i])[:-1] if method == "nlp" else ()
        m = thrust_moments(thrust, T, breakpoints=cuts)
        assert m.umax <= a * (1 + THRUST_TOL), f"segment {i}: thrust {m.umax!r} above accel_max {a!r}"
        r_end = wp[i] + vel[i] * T + 0.5 * g * T * T + m.i1
        v_end = vel[i] + g * T + m.i0
        length = norm(wp[i + 1] - wp[i])
        vs = norm(vel[i]) + norm(vel[i + 1]) + (a + norm(g)) * T
        # WAYPOINT_TOL (or 1e-12 of the length) as documented, plus our quadrature's error estimate and
        # the rounding of the waypoint itself.
        tol_r = max(WAYPOINT_TOL, 1e-12 * length) + 2 * m.err1 + 4 * EPS * norm(wp[i + 1])
        miss = norm(r_end - wp[i + 1])
        assert miss <= tol_r, f"segment {i} ends {miss:.3e} m from waypoint {i + 1} (tolerance {tol_r:.3e})"
        # Continuity of the velocity: exact segments are verified to 1e-9 of their velocity scale, the
        # NLP's pieces to WAYPOINT_TOL in m/s (plan.py).
        tol_v = (WAYPOINT_TOL if method == "nlp" else 1e-9 * vs) + 1e-12 + 2 * m.err0
        jump = norm(v_end - vel[i + 1])
        assert jump <= tol_v, f"velocity jumps by {jump:.3e} m/s at waypoint {i + 1} (tolerance {tol_v:.3e})"
    # The sampler agrees with the waypoints at the waypoint times.
    s = must(traj.sample, edges)
    assert np.all(norm(s.position - wp, axis=1) <= WAYPOINT_TOL + 4 * EPS * norm(wp, axis=1))
    if method != "nlp":
        assert len(traj.segments) == n - 1
        for i, seg in enumerate(traj.segments):
            assert seg.duration == d[i]
            check_segment(seg, wp[i], vel[i], wp[i + 1], vel[i + 1], a, g)
    # Shapes of the diagnostics.
    assert traj.hamiltonians.shape == (n - 1,)
    assert traj.costate_jumps.shape == (max(n - 2, 0), 3)


def _plan(p: dict[str, Any], **kw: Any) -> Any:
    return call(
        tofly.plan,
        p["waypoints"],
        accel_max=p["accel_max"],
        gravity=p["gravity"],
        start_velocity=p["start_velocity"],
        end_velocity=p["end_velocity"],
        speed_cap=p["speed_cap"],
        **kw,
    )


def _stop_and_go(p: dict[str, Any]) -> float:
    """Total time when the drone stops at every interior waypoint: a feasible choice of velocities."""
    wp, n = np.asarray(p["waypoints"], dtype=float), len(p["waypoints"])
    vel = np.zeros((n, 3))
    vel[0], vel[-1] = p["start_velocity"], p["end_velocity"]
    return sum(
        must(
            tofly.steer, wp[i], vel[i], wp[i + 1], vel[i + 1], accel_max=p["accel_max"], gravity=p["gravity"]
        ).duration
        for i in range(n - 1)
    )


@given(plan_problems())
@example(
    dict(
        waypoints=np.array([[0, 0, 10], [10, 0, 10], [20, 0, 10], [20, 8, 10.0]]),
        accel_max=10.5,
        gravity=np.array([0, 0, -9.8]),
        start_velocity=np.zeros(3),
        end_velocity=np.zeros(3),
        speed_cap=None,
    )
)
def test_plan_optimal_is_verified_and_beats_stopping(p):
    out = _plan(p)
    assert out.ok, f"plan failed on a well-posed problem with a > |g|: {out.error!r}"
    traj = out.value
    check_trajectory(traj, p, "optimal")
    # Stopping at every interior waypoint is one feasible choice of waypoint velocities (a zero speed
    # meets every cap): the minimum over velocities is no slower. 1e-9: each two-point time is exact to
    # ~1e-12 relative; the optimiser stops at a costate jump of 1e-8, far below a first-order change.
    assert traj.duration <= _stop_and_go(p) * (1 + 1e-9)
    assert traj.optimizer is not None and traj.optimizer.stop in ("converged", "no_descent", "max_iterations")


@given(plan_problems(max_waypoints=4).filter(lambda p: len(p["waypoints"]) > 2), st.data())
def test_plan_optimal_costate_jumps_are_the_gradient(p, data):
    """Trajectory.costate_jumps[i] = ∂(T_i + T_{i+1})/∂v_i (plan.py), checked by central differences of
    independent two-point solves; at a converged plan without caps it is zero: no nearby choice of that
    waypoint's velocity is faster."""
    traj = must(
        tofly.plan,
        p["waypoints"],
        accel_max=p["accel_max"],
        gravity=p["gravity"],
        start_velocity=p["start_velocity"],
        end_velocity=p["end_velocity"],
    )
    wp, vel, a, g = traj.waypoints, traj.waypoint_velocities, p["accel_max"], p["gravity"]
    i = data.draw(st.integers(1, len(wp) - 2), label="interior waypoint")
    e = data.draw(unit_vectors(), label="direction")

    def pair_time(v: np.ndarray) -> float:
        t1 = must(tofly.steer, wp[i - 1], vel[i - 1], wp[i], v, accel_max=a, gravity=g).duration
        t2 = must(tofly.steer, wp[i], v, wp[i + 1], vel[i + 1], accel_max=a, gravity=g).duration
        return t1 + t2

    span = float(traj.segment_durations[i - 1] + traj.segment_durations[i])
    vs = norm(vel[i]) + a * span  # the velocity scale of the two segments
    unit = span / vs  # the natural size of ∂T/∂v, s²/m

    def fd(h: float) -> float:
        return (pair_time(vel[i] + h * e) - pair_time(vel[i] - h * e)) / (2 * h)

    # Step 1e-5 of the velocity scale: truncation ~1e-10 and rounding ~1e-11 of `unit`.
    d1, d2 = fd(1e-5 * vs), fd(2.5e-6 * vs)
    if abs(d1 - d2) > 1e-6 * unit:
        return  # not smooth here (a segment at the edge of reachability): the gradient is one-sided
    jump = traj.costate_jumps[i - 1] @ e
    assert abs(jump - d2) <= 1e-5 * unit, f"costate jump·e = {jump!r}, finite differences {d2!r}"
    if traj.optimizer is not None and traj.optimizer.converged:
        # Converged: accel_max ‖Δq‖ ≤ tolerance (1e-8), so |∂T/∂v·e| ≤ 1e-8 / accel_max, plus the
        # differences' own error (1e-5 of `unit`, as above).
        assert abs(d2) <= traj.optimizer.tolerance / a + 1e-5 * unit, (
            f"∂T/∂v_{i}·e = {d2!r} at a converged plan"
        )


@settings(max_examples=8)
@given(plan_problems(max_waypoints=4))
def test_plan_pmp_is_verified(p):
    out = _plan(p, method="pmp")
    if out.ok:
        check_trajectory(out.value, p, "pmp")
        assert out.value.nlp is not None
        # Each PMP segment is the exact minimum for the NLP's boundary velocities, which the NLP's pieces
        # reach with 1e-7 less thrust (NLP_MARGIN): no slower than the NLP, to 1e-7 relative (plan.py).
        assert out.value.duration <= out.value.nlp.total_time * (1 + 1e-7) + 1e-12
    else:
        # Only IPOPT may fail here (a typed SolverError carrying its message); the input is well posed.
        assert isinstance(out.error, tofly.SolverError), out.error


@settings(max_examples=3)
@given(plan_problems(max_waypoints=3), st.sampled_from([1, 2]))
def test_plan_nlp_is_verified(p, k):
    out = _plan(p, method="nlp", switching_points=k)
    if out.ok:
        check_trajectory(out.value, p, "nlp")
    else:
        assert isinstance(out.error, tofly.SolverError), out.error


_MALFORMED_WAYPOINTS: list[Any] = [
    None,
    "abc",
    [],
    [[0.0, 0.0, 0.0]],
    np.zeros((3, 2)),
    np.zeros((2, 3, 1)),
    np.zeros(6),
    [[0, 0, 0], [1, 1]],
    [[0, 0, 0], [1, 1, 1]] + [[np.nan, 0, 0]],
    [[0, 0, 0], [np.inf, 1, 1]],
    [[0, 0, 0], [1, 1, 1], [1, 1, 1]],
    np.array([[0, 0, 0], [1, 1, 1 + 1j]]),
    np.array([[0, 0, 0], [1, 1, 1]], dtype=np.complex128),
    [[0, 0, 0], [1, 1, 1j]],
    np.array([["0", "0", "0"], ["1", "1", "1"]]),
    np.zeros((2, 3), dtype="m8[s]"),
    np.array([[0, 0, 0], [1, None, 1]], dtype=object),
    [[0, 0, 0], [1, "a", 1]],
    {(0, 0, 0), (1, 1, 1)},
    [[0, 0, 0], [10**400, 0, 0]],
]


@NO_SHRINK
@given(plan_problems(max_waypoints=3), malformed_vectors())
def test_plan_rejects_malformed_input(p, bad_component):
    n = len(p["waypoints"])
    base = dict(
        accel_max=p["accel_max"],
        gravity=p["gravity"],
        start_velocity=p["start_velocity"],
        end_velocity=p["end_velocity"],
        speed_cap=p["speed_cap"],
    )
    bad: dict[str, list[Any]] = {
        "accel_max": NOT_A_NUMBER + NOT_POSITIVE,
        "gravity": MALFORMED_VECTORS + [bad_component],
        "start_velocity": MALFORMED_VECTORS + [bad_component],
        "end_velocity": MALFORMED_VECTORS + [bad_component],
        "speed_cap": [-1.0, np.nan, -np.inf, "5", True, 5 + 0j, np.complex128(5), np.full(n + 1, 5.0),
                      np.full((n, 1), 5.0), np.full(n, -1.0), np.full(n, 5.0, dtype=np.complex128),
                      [5.0] * (n - 1) + [np.nan], np.full(n, "5"), object()],
        "method": ["OPTIMAL", "", " nlp", None, 1, b"optimal", ["optimal"]],
        "init": ["NLP", "", None, 0],
        "switching_points": [0, -1, 1.5, True, "1", None, 10**6, 10**30, np.float64(1.0)],
        "tolerance": NOT_A_REAL + NOT_POSITIVE + [np.nan, np.inf],
        "max_iterations": [-1, 1.5, True, "200", None, 10**7, 10**30, np.float64(10)],
        "progress": [1, "x", object()],
    }  # fmt: skip
    cases = [(f"plan(waypoints={w!r:.60})", lambda w=w: tofly.plan(w, **base)) for w in _MALFORMED_WAYPOINTS]
    cases += [
        (f"plan({k}={v!r:.60})", lambda k=k, v=v: tofly.plan(p["waypoints"], **dict(base, **{k: v})))
        for k, values in bad.items()
        for v in values
    ]
    assert_no_breaches(cases)


@given(plan_problems(max_waypoints=3))
def test_plan_rejects_a_start_or_end_speed_above_its_cap(p):
    cap = 1.0
    v = np.array([2.0, 0.0, 0.0])
    expect_invalid(
        tofly.plan,
        p["waypoints"],
        accel_max=p["accel_max"],
        gravity=p["gravity"],
        speed_cap=cap,
        start_velocity=v,
    )
    expect_invalid(
        tofly.plan,
        p["waypoints"],
        accel_max=p["accel_max"],
        gravity=p["gravity"],
        speed_cap=cap,
        end_velocity=v,
    )


@given(plan_problems(max_waypoints=3), st.data())
def test_trajectory_sample_is_consistent(p, data):
    traj = _plan(p).value
    assert traj is not None
    T = traj.duration
    ts = np.array([0.0, *data.draw(st.lists(st.floats(0.0, 1.0), max_size=10)), 1.0]) * T
    s = must(traj.sample, ts)
    for name in ("position", "velocity", "acceleration", "thrust"):
        arr = getattr(s, name)
        assert arr.shape == (len(ts), 3) and np.all(np.isfinite(arr)), name
    assert np.array_equal(s.time, ts)
    g = np.asarray(p["gravity"], dtype=float)
    assert np.all(np.abs(s.acceleration - (s.thrust + g)) <= 4 * EPS * (p["accel_max"] + norm(g)))
    # Position and velocity are continuous through every waypoint: just before and after t_i they agree
    # to the motion over the 2e-12 t_i between the two samples, plus what the verification allows at a
    # waypoint (each side within WAYPOINT_TOL of it; velocities within 1e-9 of their scale).
    an = p["accel_max"] + norm(g)
    for t in traj.waypoint_times[1:-1]:
        pair = must(traj.sample, [t * (1 - 1e-12), t * (1 + 1e-12)])
        vmax = float(np.max(norm(pair.velocity, axis=1)))
        gap = 2e-12 * t
        assert norm(pair.position[1] - pair.position[0]) <= 2 * WAYPOINT_TOL + 2 * vmax * gap
        assert norm(pair.velocity[1] - pair.velocity[0]) <= 1e-9 * (vmax + an * T) + 2 * an * gap


@NO_SHRINK
@given(plan_problems(max_waypoints=3))
def test_trajectory_sample_rejects_malformed_times(p):
    traj = must(
        tofly.plan,
        p["waypoints"],
        accel_max=p["accel_max"],
        gravity=p["gravity"],
        start_velocity=p["start_velocity"],
        end_velocity=p["end_velocity"],
        speed_cap=p["speed_cap"],
    )
    T = traj.duration
    bad_times = [
        np.nan, [0.0, np.inf], None, "0", np.array(["0"]), True, np.bool_(False), 1j, np.complex128(0.0),
        np.zeros(2, dtype=np.complex128), np.array([0.0 + 0.5j]), [[0.0]], {0.0}, b"\x00", -1e-3 * T - 1e-300,
        T * (1 + 1e-6) + 1e-300, np.array([0], dtype="m8[s]"), 10**400, -(10**400), object(),
    ]  # fmt: skip
    assert_no_breaches((f"Trajectory.sample({b!r:.60})", lambda b=b: traj.sample(b)) for b in bad_times)
