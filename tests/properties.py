"""Shared pieces of the property suite (``tests/test_properties_*.py``); it holds no test itself.

The contract every public entry point is held to: it returns a *verified* result or raises a typed
error, a subclass of :class:`tofly.ToflyError` (``InvalidInputError``, ``InfeasibleError``,
``SolverError``); no other exception type, and no partial files.

"Verified" is checked independently of tofly's own sampling and verification: the returned thrust
is integrated here (an adaptive Gauss–Lobatto quadrature of the thrust moments, below, or SciPy's
DOP853 in ``tests/reference.py``) and compared with the goal, and the time is compared with lower
bounds proven here: the necessary conditions of ``tests/reference.py``'s windows, evaluated at the
returned time, and a one-dimensional bang-bang relaxation in 100-digit decimal arithmetic.
"""

from __future__ import annotations

import decimal
import math
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction
from typing import Any

import numpy as np
import tofly
from hypothesis import Phase, settings
from hypothesis import strategies as st

EPS = float(np.finfo(float).eps)


def norm(x: Any, axis: int | None = None) -> Any:
    """Euclidean norm that neither underflows (1e-200 vectors) nor overflows (1e200 vectors).

    ``np.linalg.norm`` squares its input: a vector of size 1e-170 has norm 0 and one of 1e170 has norm
    inf, which would make a tolerance (or a miss) vanish or blow up. Here the largest component scales.
    """
    a = np.asarray(x, dtype=float)
    m = np.max(np.abs(a), axis=axis, keepdims=True) if a.size else np.zeros((1,) * max(a.ndim, 1))
    safe = np.where(m > 0, m, 1.0)
    out = np.sqrt(np.sum((a / safe) ** 2, axis=axis, keepdims=True)) * m
    out = np.squeeze(out, axis=axis) if axis is not None else out.reshape(())
    return float(out) if np.ndim(out) == 0 else out


# --------------------------------------------------------------------------------------------------
# The contract


@dataclass
class Outcome:
    """What a call did: its value, or the typed error it raised (exactly one is set)."""

    value: Any = None
    error: tofly.ToflyError | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def call(fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Outcome:
    """Run ``fn``; a typed error is returned, any other exception fails the test (the contract)."""
    try:
        with warnings.catch_warnings():
            # A numpy ComplexWarning means an imaginary part was silently dropped: that is a wrong
            # answer hidden behind a warning, so it counts as an escape from the contract.
            warnings.simplefilter("error", np.exceptions.ComplexWarning)
            return Outcome(value=fn(*args, **kwargs))
    except tofly.ToflyError as e:
        return Outcome(error=e)
    except Exception as e:  # noqa: BLE001 - the point is to catch every other type
        name = getattr(fn, "__qualname__", repr(fn))
        raise AssertionError(
            f"contract broken: {name} raised {type(e).__module__}.{type(e).__qualname__}: {e!s:.300} "
            f"(only a tofly.ToflyError subclass is allowed)"
        ) from e


def must(fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
    """Run ``fn`` on input it must accept; return its value."""
    out = call(fn, *args, **kwargs)
    name = getattr(fn, "__qualname__", repr(fn))
    assert out.ok, f"{name} failed on valid input: {type(out.error).__name__}: {out.error}"
    return out.value


def expect_invalid(fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> tofly.InvalidInputError:
    """Run ``fn`` on malformed input: it must raise InvalidInputError (a result is a contract breach)."""
    out = call(fn, *args, **kwargs)
    name = getattr(fn, "__qualname__", repr(fn))
    if out.ok:
        raise AssertionError(
            f"contract broken: {name} accepted malformed input and returned {out.value!r:.200}"
        )
    assert isinstance(out.error, tofly.InvalidInputError), (
        f"{name} on malformed input raised {type(out.error).__name__} ({out.error}), not InvalidInputError"
    )
    assert str(out.error).strip(), "the error message is empty"
    return out.error


@contextmanager
def no_new_files(directory: Any) -> Iterator[None]:
    """Asserts that the block leaves ``directory``'s listing exactly as it found it."""
    before = sorted(p.name for p in directory.iterdir())
    yield
    after = sorted(p.name for p in directory.iterdir())
    assert after == before, f"files left behind: {sorted(set(after) - set(before))}"


# --------------------------------------------------------------------------------------------------
# Independent integration of a thrust history


def _lobatto(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Lobatto–Legendre nodes and weights on [−1, 1]: both ends and the roots of P'_{n−1}."""
    p = np.polynomial.legendre.Legendre.basis(n - 1)
    x = np.concatenate([[-1.0], np.sort(p.deriv().roots().real), [1.0]])
    return x, 2.0 / (n * (n - 1) * p(x) ** 2)


#: 8-point Gauss–Lobatto (exact to degree 13). Lobatto rather than Gauss: its nodes include the panel's
#: ends, so a panel with a jump of the thrust always has samples on both sides of it. With Gauss nodes a
#: jump between a panel's end and its first node is seen by neither the panel nor its halves, which then
#: agree exactly on a wrong value (it happened on an NLP plan, missing 8e-5 m/s).
_GL_X, _GL_W = _lobatto(8)

#: Per-panel accuracy asked of the quadrature below, relative to max‖u‖ times the panel width. Smooth
#: stretches of thrust converge to this after a few splits.
QUAD_TOL = 1e-14
#: Where the thrust turns fast (η − ξ t passing near zero) the sampled thrust carries relative noise
#: eps / ‖η − ξ t‖ (1e-8 measured on a 1e-9-wide turn) and no split brings a panel below QUAD_TOL. A panel
#: is also accepted once its disagreement is below ABS_TOL of max‖u‖ times the whole interval: such
#: panels are few (a turn 1e-9 wide takes a handful), so they add ~1e-16 of the integral's scale at most.
ABS_TOL = 1e-17
#: Every accepted panel's disagreement (an overestimate of the error of the finer estimate, which is
#: kept) is summed and returned; the checks add twice that sum to their tolerances.


@dataclass
class Moments:
    """The thrust moments over ``[0, t]``, normalised: ``j0 = ∫₀¹ u(s t) ds``, ``j1 = ∫₀¹ (1 − s) u(s t) ds``
    (so ``∫₀ᵗ u = t j0`` and ``∫₀ᵗ (t − τ) u(τ) dτ = t² j1``), their error estimates, the largest ‖u‖ seen."""

    t: float
    j0: np.ndarray
    j1: np.ndarray
    err0: float
    err1: float
    umax: float

    @property
    def i0(self) -> np.ndarray:
        return self.t * self.j0

    @property
    def i1(self) -> np.ndarray:
        return self.t * self.t * self.j1


def thrust_moments(
    thrust: Callable[[np.ndarray], np.ndarray],
    t_end: float,
    *,
    breakpoints: Sequence[float] = (),
    max_points: int = 4_000_000,
) -> Moments:
    """The thrust moments over ``[0, t_end]`` from sampled thrust only.

    ``thrust(times)`` returns an ``(n, 3)`` array; ``breakpoints`` are times in ``(0, t_end)`` where it
    is known to jump (the ends of an NLP's pieces), made panel ends from the start, so that even a
    piece too short to hold a node is integrated. Adaptive composite 8-point Gauss–Lobatto in the
    normalised time ``s = t / t_end``: a panel is accepted when its estimate agrees with the sum over
    its two halves to ``QUAD_TOL`` (relative to max‖u‖ and the panel width) or to ``ABS_TOL`` (relative to
    max‖u‖ and the interval), or unconditionally once narrower than 1e-15 (a jump of the thrust is
    localised to 2e-15 of the interval then); the disagreement of every accepted panel is summed as the
    error estimate. With the moments, ``v(t) = v0 + g t + t j0`` and ``r(t) = r0 + v0 t + g t²/2 + t² j1``.
    """
    if t_end == 0.0:
        return Moments(0.0, np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0)
    used = 0
    umax = 0.0

    def panels(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nonlocal used, umax
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        s = mid[:, None] + half[:, None] * _GL_X[None, :]
        u = np.asarray(thrust(np.clip(s.ravel() * t_end, 0.0, t_end)), dtype=float)
        u = u.reshape(len(lo), len(_GL_X), 3)
        umax = max(umax, float(np.max(norm(u, axis=2), initial=0.0)))
        used += u.shape[0] * u.shape[1]
        w = half[:, None] * _GL_W[None, :]
        return np.einsum("pk,pkc->pc", w, u), np.einsum("pk,pkc->pc", w * (1.0 - s), u)

    cuts = [b / t_end for b in breakpoints if 0.0 < b < t_end]
    edges = np.unique(np.concatenate([np.linspace(0.0, 1.0, 33), cuts]))
    lo, hi = edges[:-1], edges[1:]
    c0, c1 = panels(lo, hi)
    total0, total1 = np.zeros(3), np.zeros(3)
    err0 = err1 = 0.0
    while len(lo):
        mid = 0.5 * (lo + hi)
        a0, a1 = panels(lo, mid)
        b0, b1 = panels(mid, hi)
        f0, f1 = a0 + b0, a1 + b1
        d0, d1 = np.abs(f0 - c0).max(axis=1), np.abs(f1 - c1).max(axis=1)
        h, d, scale = hi - lo, np.maximum(d0, d1), max(umax, 1e-300)
        ok = (d <= QUAD_TOL * scale * h) | (d <= ABS_TOL * scale) | (h < 1e-15)
        total0 += f0[ok].sum(axis=0)
        total1 += f1[ok].sum(axis=0)
        err0 += float(d0[ok].sum())
        err1 += float(d1[ok].sum())
        if used > max_points:
            raise RuntimeError("the test's quadrature did not converge (thrust not piecewise smooth?)")
        bad = ~ok
        lo, hi = np.concatenate([lo[bad], mid[bad]]), np.concatenate([mid[bad], hi[bad]])
        c0, c1 = np.concatenate([a0[bad], b0[bad]]), np.concatenate([a1[bad], b1[bad]])
    return Moments(float(t_end), total0, total1, err0, err1, umax)


# --------------------------------------------------------------------------------------------------
# A proven lower bound: the 1D relaxation along a direction, in exact-enough decimal arithmetic

_CTX = decimal.Context(prec=100)


def _dec(x: float) -> Decimal:
    return Decimal(float(x))  # exact: every binary float is a finite decimal


def bang_bang_1d_time(x: Decimal, u0: Decimal, uf: Decimal, lo: Decimal, hi: Decimal) -> Decimal | None:
    """Least time of ``ẍ = w``, ``w ∈ [lo, hi]`` (``lo < hi``, neither 0), from ``(0, u0)`` to ``(x, uf)``.

    The time-optimal control of a double integrator with constant bounds is bang-bang with at most one
    switch (the switching function is linear in t), so the minimum is over the two orders
    ``(A1, A2) ∈ {(hi, lo), (lo, hi)}``: with ``v1`` the speed at the switch,
    ``x = (v1² − u0²) / (2 A1) + (uf² − v1²) / (2 A2)``, ``t1 = (v1 − u0) / A1 ≥ 0``,
    ``t2 = (uf − v1) / A2 ≥ 0``. None when no such profile exists (unreachable in 1D).
    """
    best: Decimal | None = None
    with decimal.localcontext(_CTX):
        for a1, a2 in ((hi, lo), (lo, hi)):
            den = 1 / (2 * a1) - 1 / (2 * a2)
            v1sq = (x + u0 * u0 / (2 * a1) - uf * uf / (2 * a2)) / den
            if v1sq < 0:
                continue
            root = v1sq.sqrt()
            for v1 in (root, -root):
                t1, t2 = (v1 - u0) / a1, (uf - v1) / a2
                if t1 >= 0 and t2 >= 0 and (best is None or t1 + t2 < best):
                    best = t1 + t2
    return best


def relaxation_lower_bound(
    e: np.ndarray, r0: np.ndarray, v0: np.ndarray, rf: np.ndarray, vf: np.ndarray, a: float, g: np.ndarray
) -> float:
    """A proven lower bound on the minimum time: the 1D problem of the coordinate ``e · r``.

    ``e · r`` obeys ``(e·r)'' = e·u + e·g`` with ``|e·u| ≤ a ‖e‖``, so any 3D trajectory gives a 1D one
    of the same duration. ``e`` need not be a unit vector (its norm is taken in decimal arithmetic),
    so the bound's only rounding is that of 100-digit arithmetic. 0.0 when the 1D bounds degenerate
    (an end of the acceleration interval at zero) or the 1D goal is unreachable (then the 3D goal is
    unreachable too, and the end-state check catches a returned trajectory).
    """
    with decimal.localcontext(_CTX):
        ed = [_dec(c) for c in e]
        norm = sum(c * c for c in ed).sqrt()
        if norm == 0:
            return 0.0

        def dot(v: np.ndarray) -> Decimal:
            return sum(c * _dec(x) for c, x in zip(ed, v, strict=True))

        x = dot(rf) - dot(r0)
        u0, uf, ge = dot(v0), dot(vf), dot(g)
        lo, hi = ge - _dec(a) * norm, ge + _dec(a) * norm
        if lo == 0 or hi == 0:
            return 0.0
        t = bang_bang_1d_time(x, u0, uf, lo, hi)
    return 0.0 if t is None else float(t)


# --------------------------------------------------------------------------------------------------
# Verification of a two-point segment

#: Relative tolerance on T against a proven lower bound. The solver approaches T* from below (every
#: iterate proven unreachable) and stops at a gauge within 1e-13 of one, ~1e-12 of T with thrust to
#: spare and ~1e-9 at accel_max = 1.0001 |g| (steer.rs); 1e-9 is the documented near-hover figure.
LOWER_BOUND_RTOL = 1e-9
#: Goal-relative tolerance of the end state: the solver verifies itself to 1e-9 of its scale, and
#: reaches ~6e-12 of |Δr| + (|v0| + |vf|) T on ordinary moves (measured here over 300 random cases).
GOAL_RTOL = 1e-9
#: Tolerance relative to the flight's thrust scale, (a + |g|) T² for position and (a + |g|) T for
#: velocity. The solver stops at a gauge of 1 ± 1e-13: the thrust it would need differs from accel_max
#: by 1e-13 relative, which moves the end state by at most that fraction of these scales. We allow 10×
#: that stopping error (4500 ulps, far above rounding), so a correct solver passes and a wrong arc fails
#: even near hover, where these scales dwarf the move itself.
THRUST_SCALE_RTOL = 1e-12
#: ‖u‖ ≤ accel_max (1 + THRUST_NORM_RTOL): the thrust is accel_max times a normalised vector, whose norm
#: is 1 to a few ulps; 1e-12 is ~4500 ulps.
THRUST_NORM_RTOL = 1e-12


def segment_problem(seg: tofly.Segment) -> tuple[np.ndarray, ...]:
    return seg.start_position, seg.start_velocity, seg.end_position, seg.end_velocity


def check_end_state(
    thrust: Callable[[np.ndarray], np.ndarray],
    duration: float,
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    a: float,
    g: np.ndarray,
    what: str = "segment",
) -> None:
    """Integrate ``thrust`` over ``[0, duration]`` from ``(r0, v0)`` and compare with ``(rf, vf)``."""
    T = duration
    m = thrust_moments(thrust, T)
    assert m.umax <= a * (1 + THRUST_NORM_RTOL), f"{what}: thrust norm {m.umax!r} exceeds accel_max {a!r}"
    gn = norm(g)
    # Positions are compared in units of T² and velocities in units of T when T > 1, so that nothing
    # overflows for long flights (T up to 1e152) nor underflows for short ones; differences first, so
    # that a tiny move far from the origin keeps its digits.
    cr, cv = (T * T, T) if T > 1 else (1.0, 1.0)
    miss_v = (v0 - vf) / cv + g * (T / cv) + m.j0 * (T / cv)
    miss_r = (r0 - rf) / cr + v0 * (T / cr) + 0.5 * g * (T * T / cr) + m.j1 * (T * T / cr)
    speed = norm(v0) + norm(vf)
    dr = norm(rf - r0)
    tol_r = (
        GOAL_RTOL * (dr / cr + speed * (T / cr))
        + THRUST_SCALE_RTOL * (a + gn) * (T * T / cr)
        + 4 * EPS * (norm(r0) + norm(rf)) / cr  # the inputs' own rounding
        + 2 * m.err1 * (T * T / cr)  # the quadrature's own error estimate, with a factor 2 of safety
    )
    tol_v = (
        GOAL_RTOL * (speed + (dr / T if T > 0 else 0.0) + norm(vf - v0)) / cv
        + THRUST_SCALE_RTOL * (a + gn) * (T / cv)
        + 4 * EPS * speed / cv
        + 2 * m.err0 * (T / cv)
    )
    er, ev = norm(miss_r), norm(miss_v)
    assert np.isfinite(tol_r) and np.isfinite(tol_v), f"{what}: T = {T!r} cannot be checked in float64"
    assert er <= tol_r and ev <= tol_v, (
        f"{what}: integrating the returned thrust over T = {T!r} s misses the goal position by "
        f"{er * cr:.3e} m (tolerance {tol_r * cr:.3e}) and the goal velocity by {ev * cv:.3e} m/s "
        f"(tolerance {tol_v * cv:.3e})"
    )
    check_necessary_conditions(T, r0, v0, rf, vf, a, g, tol_r, tol_v, what)


def check_necessary_conditions(
    T: float,
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    a: float,
    g: np.ndarray,
    tol_r: float,
    tol_v: float,
    what: str = "segment",
) -> None:
    """Necessary conditions at T itself, for an end state within ``tol_r`` and ``tol_v`` of the goal.

    The tolerances are in check_end_state's units: m and m/s, or, when T > 1, units of T² m and T m/s.

    With ‖u‖ ≤ a' = a (1 + THRUST_NORM_RTOL), ‖∫u‖ ≤ a' T and ‖∫(T − t) u‖ ≤ a' T²/2, so no trajectory
    ends within the tolerances of the goal at T unless ‖Δv − g T‖ ≤ a' T + tol_v and
    ‖Δr − v0 T − g T²/2‖ ≤ a' T²/2 + tol_r: tests/reference.py's necessary windows, evaluated at T
    instead of located by np.roots (which is off by 1e-6 of T at the double roots of tangent goals).
    8 ulps of the terms cover this evaluation's own rounding.
    """
    cr, cv = (T * T, T) if T > 1 else (1.0, 1.0)
    gn = norm(g)
    ap = a * (1 + THRUST_NORM_RTOL)
    need_v = (vf - v0) / cv - g * (T / cv)
    need_r = (rf - r0) / cr - v0 * (T / cr) - 0.5 * g * (T * T / cr)
    terms_v = (norm(vf) + norm(v0)) / cv + (gn + ap) * (T / cv)
    terms_r = norm(rf - r0) / cr + norm(v0) * (T / cr) + (gn + ap) * (T * T / cr)
    assert norm(need_v) <= ap * (T / cv) + tol_v + 8 * EPS * terms_v, (
        f"{what}: ‖Δv − g T‖ exceeds accel_max·T at T = {T!r}: the goal velocity is unreachable then"
    )
    assert norm(need_r) <= 0.5 * ap * (T * T / cr) + tol_r + 8 * EPS * terms_r, (
        f"{what}: ‖Δr − v0 T − g T²/2‖ exceeds accel_max·T²/2 at T = {T!r}: the goal is unreachable then"
    )


def check_lower_bounds(
    T: float,
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    a: float,
    g: np.ndarray,
    directions: tuple[np.ndarray, ...] = (),
) -> None:
    """T is at least the 1D relaxation's minimum along Δr, Δv, g, the axes and ``directions``.

    The bounds are computed for the thrust bound that check_end_state lets the trajectory use,
    a (1 + THRUST_NORM_RTOL): near hover (a − |g| a few ulps) they are so sensitive to the bound that
    an ulp more thrust moves them by 1e-7 of T.
    """
    a = a * (1 + THRUST_NORM_RTOL)
    axes = (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]))
    for e in (rf - r0, vf - v0, g, *axes, *directions):
        lb = relaxation_lower_bound(e, r0, v0, rf, vf, a, g)
        assert T >= lb * (1 - LOWER_BOUND_RTOL), (
            f"T = {T!r} is below the proven 1D lower bound {lb!r} along {e} (relative gap {1 - T / lb:.3e})"
        )


def check_segment(
    seg: tofly.Segment,
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    a: float,
    g: np.ndarray,
    directions: tuple[np.ndarray, ...] = (),
) -> None:
    """The full independent verification of a returned two-point segment."""
    r0, v0, rf, vf, g = (np.asarray(x, dtype=float) for x in (r0, v0, rf, vf, g))
    T = seg.duration
    assert isinstance(T, float) and math.isfinite(T) and T >= 0.0, f"duration {T!r}"
    # The segment reports the problem it solved: the one asked, as float64.
    for name, got, want in (
        ("start_position", seg.start_position, r0),
        ("start_velocity", seg.start_velocity, v0),
        ("end_position", seg.end_position, rf),
        ("end_velocity", seg.end_velocity, vf),
        ("gravity", seg.gravity, g),
    ):
        assert np.array_equal(got, want), f"segment.{name} = {got} but the problem had {want}"
    assert seg.accel_max == a
    if T == 0.0:
        assert np.array_equal(r0, rf) and np.array_equal(v0, vf), (
            "zero duration but the goal differs from the start"
        )
        return
    check_end_state(lambda t: seg.sample(t).thrust, T, r0, v0, rf, vf, a, g)
    check_lower_bounds(T, r0, v0, rf, vf, a, g, directions)


# --------------------------------------------------------------------------------------------------
# Strategies


def log_uniform(lo_exp: float, hi_exp: float) -> st.SearchStrategy[float]:
    """Positive floats spread evenly in log scale over ``[10**lo_exp, 10**hi_exp]``."""
    return st.floats(lo_exp, hi_exp).map(lambda e: float(10.0**e))


def unit_vectors() -> st.SearchStrategy[np.ndarray]:
    def unit(v: list[float]) -> np.ndarray:
        a = np.array(v)
        n = norm(a)
        return a / n if n > 1e-3 else np.array([1.0, 0.0, 0.0])

    return st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(unit)


def scaled_vectors(lo_exp: float, hi_exp: float, zero: bool = True) -> st.SearchStrategy[np.ndarray]:
    """Vectors of a random direction and a log-uniform length; exactly zero sometimes."""
    vec = st.builds(lambda u, s: u * s, unit_vectors(), log_uniform(lo_exp, hi_exp))
    axis = st.builds(
        lambda i, s, sign: np.eye(3)[i] * s * sign,
        st.integers(0, 2),
        log_uniform(lo_exp, hi_exp),
        st.sampled_from([-1.0, 1.0]),
    )
    options = [vec, axis] + ([st.just(np.zeros(3))] if zero else [])
    return st.one_of(*options)


#: Scalars that are not a real number (each must be rejected wherever a number is expected). Bools are
#: not numbers here (``True`` as a thrust bound is a bug in the caller), nor are complex numbers, even
#: with a zero imaginary part, nor strings that look like numbers.
NOT_A_REAL: list[Any] = [
    None,
    "10",
    "",
    b"10",
    True,
    False,
    np.bool_(True),
    10 + 0j,
    10 + 1j,
    np.complex128(10),
    np.complex64(1 + 1j),
    np.array(10 + 1j),
    np.array("10"),
    {},
    object(),
    np.datetime64("2020-01-01"),
    np.timedelta64(10, "s"),
]
#: Sequences where one number is expected.
NOT_A_SCALAR: list[Any] = [[10.0], (10.0,), np.array([10.0]), np.array([[10.0]])]
#: Real but not finite.
NON_FINITE: list[Any] = [
    float("nan"),
    float("inf"),
    float("-inf"),
    Decimal("nan"),
    np.float64("nan"),
    10**400,
]
NOT_A_NUMBER: list[Any] = NOT_A_REAL + NOT_A_SCALAR + NON_FINITE

#: Non-positive numbers (a thrust bound, a speed, an interval must be > 0).
NOT_POSITIVE: list[Any] = [0, 0.0, -0.0, -1, -1e-300, -5e-324, np.float64(-3.0), -np.inf]


#: Things that are not three finite real numbers (each must be InvalidInputError wherever a 3-vector
#: is expected; ``None`` aside where it means a default).
MALFORMED_VECTORS: list[Any] = [
    None, "abc", "1,2,3", b"abc", {1.0, 2.0, 3.0}, {0: 1.0, 1: 2.0, 2: 3.0}, [], [1.0, 2.0],
    [1.0, 2.0, 3.0, 4.0],
    np.zeros((1, 3)), np.zeros((3, 1)), np.zeros(0), np.zeros((3, 3)), np.zeros(3, dtype=np.complex128),
    np.zeros(3, dtype=np.complex64), np.array([1 + 1j, 0, 0]), np.array(["1", "2", "3"]),
    np.array([b"1", b"2", b"3"]), np.array(["2020-01-01"] * 3, dtype="datetime64[D]"),
    np.arange(3).astype("m8[s]"), np.zeros(3, dtype=[("a", float)]), np.array([1.0, None, 2.0], dtype=object),
    object(), 3.0,
]  # fmt: skip


def malformed_vectors() -> st.SearchStrategy[Any]:
    """One bad component (NaN, inf, complex, a string, None, a list, a huge integer, a bool) at a random
    place of an otherwise valid vector, as a list or an array."""
    bad_component = st.sampled_from(
        [float("nan"), float("inf"), -float("inf"), 1 + 1j, "1", None, [1.0], 10**400, True]
    )
    return st.one_of(
        st.builds(lambda i, c: [c if k == i else 0.0 for k in range(3)], st.integers(0, 2), bad_component),
        st.builds(
            lambda i, c: np.array([c if k == i else 0.0 for k in range(3)]),
            st.integers(0, 2),
            st.sampled_from([np.nan, np.inf, -np.inf]),
        ),
    )


#: For tests that check every fixed malformed value in each example: the values are the point, and the
#: drawn problem only varies their context. A few examples, and no shrinking of the context (the
#: failure message lists every (argument, value) that broke the contract, which is the reproducer).
NO_SHRINK = settings(max_examples=4, phases=[Phase.explicit, Phase.reuse, Phase.generate])


def breaches(cases: Iterable[tuple[str, Callable[[], Any]]]) -> list[str]:
    """Run every ``(label, thunk)`` on malformed input; describe each that did not raise InvalidInputError
    (it returned, raised another typed error, or raised an untyped exception, a ComplexWarning included)."""
    found = []
    for label, thunk in cases:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", np.exceptions.ComplexWarning)
                value = thunk()
        except tofly.InvalidInputError as e:
            if not str(e).strip():
                found.append(f"{label}: InvalidInputError with an empty message")
            continue
        except tofly.ToflyError as e:
            found.append(f"{label}: {type(e).__name__} instead of InvalidInputError ({str(e)[:100]})")
            continue
        except Exception as e:  # noqa: BLE001 - any other type is the breach being looked for
            found.append(f"{label}: raised {type(e).__module__}.{type(e).__qualname__}: {str(e)[:100]}")
            continue
        found.append(f"{label}: accepted, returned {value!r:.100}")
    return found


def assert_no_breaches(cases: Iterable[tuple[str, Callable[[], Any]]]) -> None:
    found = breaches(cases)
    head = "contract broken on malformed input (InvalidInputError expected):"
    assert not found, head + "\n  " + "\n  ".join(found)


def odd_dtype_vectors(v: np.ndarray) -> st.SearchStrategy[tuple[Any, bool]]:
    """``(container, must_accept)``: the same three numbers in other containers and dtypes that hold them
    exactly. Plain sequences and numeric arrays must be accepted; object arrays, Fractions and long
    doubles may be refused."""
    must = [list(map(float, v)), tuple(map(float, v)), v.copy(), [np.float64(x) for x in v]]
    may = [v.astype(np.longdouble), np.array(v, dtype=object), [Fraction(float(x)) for x in v]]
    if np.all(v == np.round(v)) and np.all(np.abs(v) < 2**31):
        must += [v.astype(np.int32), v.astype(np.int64), [int(x) for x in v]]
    if np.array_equal(v.astype(np.float32).astype(float), v):
        must.append(v.astype(np.float32))
    if np.array_equal(v.astype(np.float16).astype(float), v):
        must.append(v.astype(np.float16))
    return st.sampled_from([(x, True) for x in must] + [(x, False) for x in may])


def near_hover_epsilons() -> st.SearchStrategy[float]:
    """ε of accel_max = |g| (1 + ε), from 1e-3 down to machine epsilon, and a few fixed values."""
    return st.one_of(
        log_uniform(math.log10(EPS), -3), st.sampled_from([EPS, 2 * EPS, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3])
    )
