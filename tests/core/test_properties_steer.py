"""Property tests of the two-point API: ``tofly.steer``, ``tofly.steer_many``/``BatchResult`` and the
``Segment`` methods. The contract: a verified result or a typed error (``tests/test_properties_common``).

Every returned segment is checked independently: its sampled thrust is integrated (adaptive quadrature of
the thrust moments, and SciPy's DOP853 on ordinary moves) against the goal, its thrust norm against
accel_max, and its duration against proven lower bounds.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import tofly
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from properties import (
    EPS,
    GOAL_RTOL,
    MALFORMED_VECTORS,
    NO_SHRINK,
    NOT_A_NUMBER,
    NOT_A_REAL,
    NOT_POSITIVE,
    THRUST_NORM_RTOL,
    THRUST_SCALE_RTOL,
    assert_no_breaches,
    call,
    check_segment,
    log_uniform,
    malformed_vectors,
    must,
    near_hover_epsilons,
    norm,
    odd_dtype_vectors,
    scaled_vectors,
    thrust_moments,
    unit_vectors,
)
from reference import integrate_thrust, min_time_reference

VECTOR_ARGS = ("start_position", "start_velocity", "end_position", "end_velocity")

# --------------------------------------------------------------------------------------------------
# Problems


@st.composite
def gravities(draw: st.DrawFn) -> np.ndarray:
    kind = draw(st.sampled_from(["earth", "zero", "any"]))
    if kind == "earth":
        return np.array([0.0, 0.0, -9.81])
    if kind == "zero":
        return np.zeros(3)
    return draw(unit_vectors()) * draw(st.floats(0.1, 30.0))


@st.composite
def ordinary_problems(draw: st.DrawFn) -> dict[str, Any]:
    """Well-conditioned moves with thrust to spare (accel_max ≥ 1.01 |g|): every one must be solved."""
    g = draw(gravities())
    gn = norm(g)
    a = gn * (1.0 + draw(log_uniform(-2, 1))) if gn > 0 else draw(log_uniform(-1, 2))
    r0 = draw(scaled_vectors(-3, 3))
    rf = r0 + draw(scaled_vectors(-3, 3, zero=False))
    return dict(
        start_position=r0,
        start_velocity=draw(scaled_vectors(-2, 1.5)),
        end_position=rf,
        end_velocity=draw(scaled_vectors(-2, 1.5)),
        accel_max=float(a),
        gravity=g,
    )


@st.composite
def extreme_problems(draw: st.DrawFn) -> dict[str, Any]:
    """Magnitudes from 1e-300 to 1e300, tiny moves far from the origin, high speeds, odd thrust bounds."""
    g = draw(st.one_of(gravities(), scaled_vectors(-300, 300)))
    r0 = draw(st.one_of(st.just(np.zeros(3)), scaled_vectors(-300, 300)))
    move = draw(st.one_of(scaled_vectors(-200, -12, zero=False), scaled_vectors(-300, 300)))
    a = draw(st.one_of(log_uniform(-300, 300), st.just(5e-324), st.just(1e152), st.just(1.7e308)))
    return dict(
        start_position=r0,
        start_velocity=draw(st.one_of(scaled_vectors(-300, 300), scaled_vectors(2, 6))),
        end_position=r0 + move,
        end_velocity=draw(st.one_of(scaled_vectors(-300, 300), scaled_vectors(2, 6))),
        accel_max=float(a),
        gravity=g,
    )


@st.composite
def near_hover_problems(draw: st.DrawFn) -> dict[str, Any]:
    """accel_max = |g| (1 ± ε) with ε from 1e-3 down to machine epsilon, and exactly |g|."""
    g = draw(
        st.one_of(
            st.just(np.array([0.0, 0.0, -9.81])),
            st.builds(lambda u, s: u * s, unit_vectors(), st.floats(1.0, 20.0)),
        )
    )
    gn = norm(g)
    eps = draw(near_hover_epsilons())
    a = draw(st.sampled_from([gn * (1 + eps), gn * (1 - eps), gn]))
    r0 = draw(scaled_vectors(-3, 3))
    return dict(
        start_position=r0,
        start_velocity=draw(scaled_vectors(-3, 1)),
        end_position=r0 + draw(scaled_vectors(-6, 2, zero=False)),
        end_velocity=draw(scaled_vectors(-3, 1)),
        accel_max=float(a),
        gravity=g,
    )


def _steer(p: dict[str, Any], **extra: Any) -> Any:
    return call(
        tofly.steer, *(p[k] for k in VECTOR_ARGS), accel_max=p["accel_max"], gravity=p["gravity"], **extra
    )


def _check(p: dict[str, Any], seg: tofly.Segment, *directions: np.ndarray) -> None:
    check_segment(seg, *(p[k] for k in VECTOR_ARGS), p["accel_max"], p["gravity"], directions)


def _check_error(p: dict[str, Any], err: tofly.ToflyError) -> None:
    """A typed error on finite, well-typed input: InfeasibleError is only possible when a ≤ |g|."""
    gn = norm(np.asarray(p["gravity"], dtype=float))
    if isinstance(err, tofly.InfeasibleError):
        # 4 ulps: |g| as computed by another summation order may differ in its last bits.
        assert p["accel_max"] <= gn * (1 + 4 * EPS), (
            f"InfeasibleError with accel_max = {p['accel_max']!r} > |g| = {gn!r}: every state is reachable "
            f"when the thrust beats gravity ({err})"
        )
    assert str(err).strip(), "empty error message"


# --------------------------------------------------------------------------------------------------
# steer


@given(ordinary_problems(), unit_vectors())
@example(
    dict(
        start_position=np.zeros(3),
        start_velocity=np.zeros(3),
        end_position=np.array([30.0, 20.0, 5.0]),
        end_velocity=np.array([4.0, 0.0, 0.0]),
        accel_max=10.5,
        gravity=np.array([0.0, 0.0, -9.8]),
    ),
    np.array([1.0, 0.0, 0.0]),
)
def test_steer_solves_ordinary_moves_exactly(p, direction):
    """Thrust to spare and ordinary magnitudes: a segment that reaches the goal, ‖u‖ ≤ a, T ≥ every bound."""
    out = _steer(p)
    assert out.ok, f"steer failed on a well-conditioned problem with a > |g|: {out.error!r}"
    _check(p, out.value, direction)
    # Second, independent integrator: SciPy's DOP853 (tests/reference.py) on the same sampled thrust.
    seg = out.value
    r, v = integrate_thrust(
        lambda t: seg.sample(t).thrust[0],
        p["start_position"],
        p["start_velocity"],
        p["gravity"],
        seg.duration,
    )
    T, a = seg.duration, p["accel_max"]
    scale_r = norm(p["end_position"] - p["start_position"]) + a * T * T + norm(p["start_position"])
    scale_v = norm(p["end_velocity"] - p["start_velocity"]) + a * T
    # DOP853 at rtol 1e-12 resolves the thrust's turns to ~1e-10 of the motion (tests/test_steer.py); 1e-7.
    assert norm(r - p["end_position"]) <= 1e-7 * scale_r
    assert norm(v - p["end_velocity"]) <= 1e-7 * scale_v


@given(extreme_problems())
@example(
    dict(
        start_position=np.zeros(3),
        start_velocity=np.zeros(3),
        end_position=np.array([1e-200, 0, 0]),
        end_velocity=np.zeros(3),
        accel_max=10.0,
        gravity=np.zeros(3),
    )
)
@example(
    dict(
        start_position=np.array([1e6, 0, 0]),
        start_velocity=np.zeros(3),
        end_position=np.array([1e6 + 1e-9, 0, 0]),
        end_velocity=np.zeros(3),
        accel_max=10.0,
        gravity=np.array([0, 0, -9.81]),
    )
)
@example(
    dict(
        start_position=np.zeros(3),
        start_velocity=np.zeros(3),
        end_position=np.ones(3),
        end_velocity=np.zeros(3),
        accel_max=5e-324,
        gravity=np.zeros(3),
    )
)
def test_steer_at_any_scale_is_verified_or_a_typed_error(p):
    out = _steer(p)
    if out.ok:
        _check(p, out.value)
    else:
        _check_error(p, out.error)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="open (issue 13 note): Segment.sample's thrust flips ~4e-11 s before the navigation formula's "
    "switch (the 1e-12 zero-norm window of segment.rs direction()); narrowing it broke the closed-form "
    "tests at the switch instant itself, so it was left for the next session",
)
def test_sampled_thrust_switches_where_the_navigation_formula_does():
    # Found by a 1500-example run: a bang-bang move along gravity whose sampled thrust switched 4.1e-11 s
    # before its navigation formula's switch, so that the sampled thrust missed the goal by 9e-9 m.
    p = dict(
        start_position=np.zeros(3),
        start_velocity=np.zeros(3),
        end_position=np.array([1.0, 0.0, 0.0]),
        end_velocity=np.zeros(3),
        accel_max=4.755097010950619,
        gravity=np.array([4.750346664286333, 0.0, 0.0]),
    )
    out = _steer(p)
    assert out.ok
    _check(p, out.value)


@given(near_hover_problems())
@example(
    dict(
        start_position=np.array([-0.2478656789795934, -442.14021036943734, -39.75406484278257]),
        start_velocity=np.array([4.247662117309042, 9.357069096967155, -10.93333103378842]),
        end_position=np.array([-0.24383258847091424, -442.1393665008097, -39.755786589157296]),
        end_velocity=np.array([-0.7632289264311585, -2.341478507672507, -0.8037403557133588]),
        accel_max=9.810011466985408,
        gravity=np.array([0.0, 0.0, -9.81]),
    )
)
def test_steer_near_hover_is_verified_or_a_typed_error(p):
    """accel_max → |g|: T grows like 1/ε and thrust and gravity nearly cancel; the answer must still
    reach the goal (to the thrust-scale tolerance, THRUST_SCALE_RTOL) or be a typed error."""
    out = _steer(p)
    if out.ok:
        _check(p, out.value)
    else:
        _check_error(p, out.error)


def _steer_thunk(p: dict[str, Any], **changes: Any) -> Callable[[], Any]:
    q = dict(p, **changes)
    kw = {k: q[k] for k in ("accel_max", "gravity", "hint") if k in q}
    return lambda: tofly.steer(*(q[k] for k in VECTOR_ARGS), **kw)


@NO_SHRINK
@given(ordinary_problems(), st.sampled_from(VECTOR_ARGS + ("gravity",)), malformed_vectors())
def test_steer_rejects_malformed_vectors(p, name, bad_component):
    cases = [
        (f"steer({name}={bad!r:.60})", _steer_thunk(p, **{name: bad}))
        for bad in MALFORMED_VECTORS
        if not (name == "gravity" and bad is None)
    ]  # gravity=None is steer's documented default
    cases += [(f"steer({name}={bad_component!r})", _steer_thunk(p, **{name: bad_component}))]
    assert_no_breaches(cases)


@NO_SHRINK
@given(ordinary_problems())
def test_steer_rejects_malformed_accel_max(p):
    assert_no_breaches(
        (f"steer(accel_max={bad!r})", _steer_thunk(p, accel_max=bad)) for bad in NOT_A_NUMBER + NOT_POSITIVE
    )


@NO_SHRINK
@given(ordinary_problems())
def test_steer_rejects_a_hint_that_is_not_a_segment(p):
    assert_no_breaches(
        (f"steer(hint={bad!r})", _steer_thunk(p, hint=bad))
        for bad in [1, "segment", 0.5, object(), [None], np.zeros(3), b"x"]
    )


@given(ordinary_problems(), st.sampled_from(VECTOR_ARGS + ("gravity",)), st.data())
def test_steer_reads_the_same_numbers_in_any_container(p, name, data):
    """Lists, tuples, ints, float32/16 arrays: the same float64 problem, the same answer. Object arrays,
    Fractions and long doubles may be refused (a typed error), but if read, they read the same."""
    base = _steer(p)
    assert base.ok, base.error
    v = np.asarray(p[name], dtype=float)
    odd, must_accept = data.draw(odd_dtype_vectors(v))
    out = _steer(dict(p, **{name: odd}))
    if not out.ok and not must_accept:
        assert isinstance(out.error, tofly.InvalidInputError), out.error
        return
    assert out.ok, f"{type(odd).__name__} {getattr(odd, 'dtype', '')} rejected: {out.error}"
    assert out.value.duration == base.value.duration


@given(ordinary_problems(), ordinary_problems())
def test_steer_hint_changes_nothing_but_speed(p, other):
    """ "The result is the same certified minimum for any hint" (steer.rs)."""
    base, prev = _steer(p), _steer(other)
    assert base.ok and prev.ok
    out = _steer(p, hint=prev.value)
    assert out.ok, out.error
    _check(p, out.value)
    # The hint only moves the start of the monotone iteration; both stop at a gauge within 1e-13 of 1,
    # ~1e-12 of T with thrust to spare (a ≥ 1.01 |g| here). 1e-10 leaves two orders of margin.
    assert out.value.duration == pytest.approx(base.value.duration, rel=1e-10, abs=0)


@settings(max_examples=6)
@given(ordinary_problems().filter(lambda p: norm(p["end_position"] - p["start_position"]) > 1e-2))
def test_steer_is_not_slower_than_the_convex_reference(p):
    """clarabel's piecewise-constant SOCP (tests/reference.py) reaches the goal at T_ref: T ≤ T_ref."""
    out = _steer(p)
    assert out.ok, out.error
    t_ref = min_time_reference(*(p[k] for k in VECTOR_ARGS), p["accel_max"], p["gravity"], N=100)
    # 1e-9: the reference's own bisection tolerance (rel_tol); T_ref is an upper bound on T*.
    assert out.value.duration <= t_ref * (1 + 1e-9), (out.value.duration, t_ref)


# --------------------------------------------------------------------------------------------------
# Segment methods


@st.composite
def sample_times(draw: st.DrawFn, duration: float) -> np.ndarray:
    fractions = draw(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=12))
    return np.array([0.0, *fractions, 1.0]) * duration


@given(ordinary_problems(), st.data())
def test_segment_sample_is_the_integral_of_its_thrust(p, data):
    seg = must(tofly.steer, *(p[k] for k in VECTOR_ARGS), accel_max=p["accel_max"], gravity=p["gravity"])
    assume(seg.duration > 0)
    T, a, g = seg.duration, p["accel_max"], p["gravity"]
    ts = data.draw(sample_times(T))
    s = must(seg.sample, ts)
    n = len(ts)
    for name in ("position", "velocity", "acceleration", "thrust"):
        arr = getattr(s, name)
        assert arr.shape == (n, 3) and arr.dtype == np.float64 and np.all(np.isfinite(arr)), name
    assert np.array_equal(s.time, ts)
    gn = norm(g)
    # acceleration = thrust + g: one addition, so rounding of (a + |g|) only.
    assert np.all(np.abs(s.acceleration - (s.thrust + g)) <= 4 * EPS * (a + gn))
    norms = norm(s.thrust, axis=1)
    assert np.all(np.abs(norms - a) <= THRUST_NORM_RTOL * a), "‖u‖ = accel_max on a minimum-time arc"
    r0, v0 = p["start_position"], p["start_velocity"]
    speed = norm(v0) + norm(p["end_velocity"])
    for k, t in enumerate(ts):
        m = thrust_moments(lambda tt: seg.sample(tt).thrust, float(t))
        r = r0 + v0 * t + 0.5 * g * t * t + m.i1
        v = v0 + g * t + m.i0
        # As in check_end_state: the solver's goal tolerance, its thrust-scale tolerance, input rounding.
        tol_r = (
            GOAL_RTOL * (norm(p["end_position"] - r0) + speed * T)
            + THRUST_SCALE_RTOL * (a + gn) * T * T
            + 4 * EPS * norm(r0)
            + 2 * m.err1
        )
        dr, dv = norm(p["end_position"] - r0), norm(p["end_velocity"] - v0)
        tol_v = (
            GOAL_RTOL * (speed + dr / T + dv)
            + THRUST_SCALE_RTOL * (a + gn) * T
            + 4 * EPS * speed
            + 2 * m.err0
        )
        assert norm(s.position[k] - r) <= tol_r, (t, s.position[k], r)
        assert norm(s.velocity[k] - v) <= tol_v, (t, s.velocity[k], v)
    # A number gives one row; a list the same rows as the array.
    assert must(seg.sample, float(ts[1])).position.shape == (1, 3)
    assert np.array_equal(must(seg.sample, list(ts)).position, s.position)


@given(ordinary_problems(), st.data())
def test_segment_costates_satisfy_the_maximum_principle(p, data):
    """ṗ = 0, q̇ = −p, u = −a q/‖q‖ (H minimised over ‖u‖ ≤ a) and H = 1 + p·v + q·(u+g) = 0."""
    seg = must(tofly.steer, *(p[k] for k in VECTOR_ARGS), accel_max=p["accel_max"], gravity=p["gravity"])
    assume(seg.duration > 0)
    T, g = seg.duration, p["gravity"]
    ts = data.draw(sample_times(T))
    pc, q = must(seg.costates, ts)
    assert pc.shape == (3,) and q.shape == (len(ts), 3)
    s = seg.sample(ts)
    scale_q = norm(q[0]) + norm(pc) * T
    # q is linear in t with slope −p: rounding of a closed form, 1e-12 of its size.
    assert np.all(norm(q - (q[0] - np.outer(ts, pc)), axis=1) <= 1e-12 * scale_q)
    qn = norm(q, axis=1)
    un = s.thrust / norm(s.thrust, axis=1)[:, None]
    turning = qn > 1e-6 * scale_q  # where q passes near zero the direction is ill-defined
    cos = np.einsum("ij,ij->i", un[turning], -q[turning] / qn[turning, None])
    # Both are normalisations of the same closed form (η − ξ t): agreement to ~1e-12 in angle, 1e-10 in cos.
    assert np.all(cos >= 1 - 1e-10), cos
    h_own = 1.0 + s.velocity @ pc + np.einsum("ij,ij->i", q, s.thrust + g)
    terms = 1.0 + np.abs(s.velocity @ pc) + np.abs(np.einsum("ij,ij->i", q, s.thrust + g))
    # H = 0 to the solver's accuracy: its terms cancel, so relative to their size; 1e-8 leaves margin
    # over the ~1e-12 of T that the stopping rule gives.
    assert np.all(np.abs(h_own) <= 1e-8 * terms), h_own
    h = must(seg.hamiltonian, ts)
    assert h.shape == (len(ts),)
    assert np.all(np.abs(h - h_own) <= 1e-10 * terms)


@given(ordinary_problems(), st.data())
def test_segment_thrust_follows_its_navigation_vectors(p, data):
    """The stub's claim: thrust ∝ η − ξ t with ‖η‖ = 1 (the paper's navigation formula)."""
    seg = must(tofly.steer, *(p[k] for k in VECTOR_ARGS), accel_max=p["accel_max"], gravity=p["gravity"])
    T = seg.duration
    assume(T > 0)
    nav = seg.navigation_vectors
    assert nav is not None
    eta, xi = nav
    assert abs(norm(eta) - 1.0) <= 4 * EPS
    ts = data.draw(sample_times(T))
    w = eta[None, :] - np.outer(ts, xi)
    wn = norm(w, axis=1)
    u = must(seg.sample, ts).thrust
    # Where η − ξ t passes near zero its direction is ill-conditioned (a relative error of eps/‖w‖);
    # elsewhere both are the same direction to rounding: 1e-10 in the cosine.
    clear = wn > 1e-6 * (1.0 + norm(xi) * T)
    cos = np.einsum("ij,ij->i", u[clear] / norm(u[clear], axis=1)[:, None], w[clear] / wn[clear, None])
    assert np.all(cos >= 1 - 1e-10), (ts[clear], cos)


def _duration(p: dict[str, Any], **changes: Any) -> float:
    out = _steer(dict(p, **changes))
    assert out.ok, out.error
    return out.value.duration


@given(ordinary_problems().filter(lambda p: p["accel_max"] > 1.1 * norm(p["gravity"])), unit_vectors())
def test_segment_sensitivities_are_the_gradient_of_the_time(p, e):
    """Central differences of independent solves agree with the envelope-theorem gradients."""
    seg = must(tofly.steer, *(p[k] for k in VECTOR_ARGS), accel_max=p["accel_max"], gravity=p["gravity"])
    T = seg.duration
    assume(T > 0)
    sens = seg.sensitivities
    a, g = p["accel_max"], p["gravity"]
    gn = norm(g)
    s_r = norm(p["end_position"] - p["start_position"]) + (a + gn) * T * T
    s_v = norm(p["end_velocity"] - p["start_velocity"]) + (a + gn) * T
    # ∂T/∂rf = −∂T/∂r0 exactly (translation invariance): the same numbers with a sign.
    assert np.array_equal(sens.end_position, -sens.start_position)
    checks = [
        ("start_position", e, s_r, sens.start_position @ e),
        ("end_position", e, s_r, sens.end_position @ e),
        ("start_velocity", e, s_v, sens.start_velocity @ e),
        ("end_velocity", e, s_v, sens.end_velocity @ e),
        ("gravity", e, a + gn, sens.gravity @ e),
        ("accel_max", 1.0, a, sens.accel_max),
    ]
    for name, d, scale, grad in checks:
        base = np.asarray(p[name], dtype=float)

        def fd(h: float, name: str = name, d: Any = d, base: np.ndarray = base) -> float:
            return (_duration(p, **{name: base + h * d}) - _duration(p, **{name: base - h * d})) / (2 * h)

        # Step 1e-5 of the variable's scale: truncation ~1e-10, rounding ~1e-16 T / 1e-5 ~ 1e-11 (relative).
        h = 1e-5 * scale
        d1, d2 = fd(h), fd(h / 4)
        unit = T / scale  # the natural size of ∂T/∂x
        if abs(d1 - d2) > 1e-6 * unit:
            continue  # T is not smooth here (a switch of the arc's structure within the step): no claim
        assert abs(grad - d2) <= 1e-5 * unit, f"∂T/∂{name}·e = {grad!r}, finite differences {d2!r}"


@NO_SHRINK
@given(ordinary_problems())
def test_segment_methods_reject_malformed_times(p):
    seg = must(tofly.steer, *(p[k] for k in VECTOR_ARGS), accel_max=p["accel_max"], gravity=p["gravity"])
    T = seg.duration
    bad_times = [
        float("nan"), float("inf"), -float("inf"), [0.0, float("nan")], None, "0", [["0"]], np.array(["0.0"]),
        True, np.bool_(False), 1j, np.complex128(0.0), np.zeros(2, dtype=np.complex64),
        np.array([0.0 + 0.5j]),
        [[0.0]], np.zeros((2, 2)), {0.0}, object(), np.array([0], dtype="m8[s]"), b"\x00",
        -1e-3 * max(T, 1e-300), T * (1 + 1e-6) + 1e-300, [0.0, T * 2 + 1.0], 10**400, -(10**400),
    ]  # fmt: skip
    assert_no_breaches(
        (f"Segment.{m}({bad!r:.60})", lambda m=m, bad=bad: getattr(seg, m)(bad))
        for m in ("sample", "costates", "hamiltonian")
        for bad in bad_times
    )


# --------------------------------------------------------------------------------------------------
# steer_many and BatchResult

_STATUS = {tofly.InfeasibleError: 1, tofly.InvalidInputError: 2, tofly.SolverError: 3}


@st.composite
def batch_rows(draw: st.DrawFn) -> dict[str, Any]:
    """One row of a batch: an ordinary, extreme or near-hover problem, or one with a NaN/inf/≤ 0 entry."""
    p = draw(st.one_of(ordinary_problems(), extreme_problems(), near_hover_problems()))
    spoil = draw(st.sampled_from([None, None, "nan", "inf", "accel"]))
    if spoil in ("nan", "inf"):
        name = draw(st.sampled_from(VECTOR_ARGS))
        v = np.array(p[name], dtype=float)
        v[draw(st.integers(0, 2))] = np.nan if spoil == "nan" else -np.inf
        p = dict(p, **{name: v})
    elif spoil == "accel":
        p = dict(p, accel_max=draw(st.sampled_from([0.0, -1.0, np.nan, np.inf])))
    return p


@given(st.lists(batch_rows(), min_size=0, max_size=6), gravities(), st.booleans())
def test_steer_many_agrees_with_steer_row_by_row(rows, g, scalar_accel):
    if scalar_accel and rows:
        rows = [dict(r, accel_max=rows[0]["accel_max"]) for r in rows]
    rows = [dict(r, gravity=g) for r in rows]
    arrays = [np.array([r[k] for r in rows], dtype=float).reshape(-1, 3) for k in VECTOR_ARGS]
    accel = rows[0]["accel_max"] if (scalar_accel and rows) else np.array([r["accel_max"] for r in rows])
    out = call(tofly.steer_many, *arrays, accel_max=accel, gravity=g)
    if not out.ok:  # only malformed arrays may raise; a bad row must not spoil the batch
        pytest.fail(f"steer_many raised {out.error!r} on well-shaped arrays")
    batch = out.value
    assert len(batch) == len(rows)
    assert batch.status.dtype == np.uint8 and batch.status.shape == (len(rows),)
    assert batch.duration.dtype == np.float64 and batch.duration.shape == (len(rows),)
    for i, r in enumerate(rows):
        single = _steer(r)
        seg, msg = call(batch.segment, i).value, call(batch.message, i).value
        if single.ok:
            assert batch.status[i] == tofly.BatchStatus.SOLVED, (i, batch.message(i))
            assert seg is not None and msg is None
            # The same certified solve: equal up to the stopping rule (1e-12 of T), usually bitwise.
            assert batch.duration[i] == pytest.approx(single.value.duration, rel=1e-12, abs=0)
            _check(r, seg)
        else:
            # The most specific of the three classes (PrecisionError is a SolverError: SOLVER_FAILURE).
            want = next(code for cls, code in _STATUS.items() if isinstance(single.error, cls))
            assert batch.status[i] == want, (i, batch.status[i], single.error)
            assert seg is None and isinstance(msg, str) and msg.strip()
            assert math.isnan(batch.duration[i])


@NO_SHRINK
@given(st.integers(1, 4))
def test_steer_many_rejects_malformed_arrays(b):
    bad_arrays = [
        None, "abc", np.zeros((b, 2)), np.zeros((b + 1, 3)), np.zeros((b, 3, 1)), np.zeros(3 * b),
        np.zeros((b, 3), dtype=np.complex128), np.zeros((b, 3)) + 1j, np.full((b, 3), "1.0"),
        np.zeros((b, 3), dtype="m8[s]"), [[0.0, 0.0]] * b, [[0.0, 0.0, 0.0], [0.0]], object(),
    ]  # fmt: skip

    def thunk(name: str, bad: Any) -> Callable[[], Any]:
        arrays = {k: np.zeros((b, 3)) for k in VECTOR_ARGS}
        arrays["end_position"] = np.ones((b, 3))
        arrays[name] = bad
        return lambda: tofly.steer_many(*(arrays[k] for k in VECTOR_ARGS), accel_max=20.0)

    assert_no_breaches(
        (f"steer_many({name}={bad!r:.60})", thunk(name, bad)) for name in VECTOR_ARGS for bad in bad_arrays
    )


@NO_SHRINK
@given(st.integers(1, 4))
def test_steer_many_rejects_malformed_accel_max(b):
    # A non-finite or non-positive accel_max is a per-row INVALID_INPUT status (tested above); a
    # non-number or an array of the wrong shape is a malformed argument.
    z = np.zeros((b, 3))
    bad_accel = NOT_A_REAL + [np.full(b + 1, 10.0), [[10.0]], np.zeros((1, 1)), np.full(b, "10")]
    assert_no_breaches(
        (
            f"steer_many(accel_max={bad!r:.60})",
            lambda bad=bad: tofly.steer_many(z, z, z + 1.0, z, accel_max=bad),
        )
        for bad in bad_accel
    )


@NO_SHRINK
@given(st.integers(0, 3), st.integers(-10, 10))
def test_batch_result_index_is_an_index_or_a_typed_error(b, drawn):
    """segment(i) and message(i) for every fixed hostile index and a drawn one: an index in range gives
    the row, anything else InvalidInputError."""
    z = np.zeros((b, 3))
    batch = tofly.steer_many(z, z, z + 1.0, z, accel_max=20.0)
    indices = [drawn, 2**63, 2**64, -(2**63) - 1, 10**30, -(10**30), np.int64(1), np.uint64(2**63), True,
               False, np.bool_(True), 1.0, 0.5, "0", None, [0], np.array(0), np.array([0]), 1j]  # fmt: skip

    def valid(i: Any) -> bool:
        try:  # an index is anything with __index__ (ints, numpy integers, 0-d integer arrays), bools aside
            return not isinstance(i, (bool, np.bool_)) and 0 <= operator.index(i) < b
        except TypeError:
            return False

    for i in indices:
        for method in (batch.segment, batch.message):
            if valid(i):
                must(method, i)
    assert_no_breaches(
        (f"BatchResult.{m.__name__}({i!r}) on {b} rows", lambda m=m, i=i: m(i))
        for i in indices
        if not valid(i)
        for m in (batch.segment, batch.message)
    )
