"""Independent numerical reference for minimum-time point-mass steering.

This module is an oracle for the tests of ``tofly``: it must never import ``tofly``.
It only uses numpy, scipy and clarabel, and shares no code with the library.

Model: ``r' = v``, ``v' = u + g`` with ``||u|| <= accel_max`` and a constant gravity vector ``g``.

Contents
--------
``least_peak_thrust``
    For a fixed horizon ``T``, the least peak thrust (as a fraction of ``accel_max``) of a
    piecewise-constant control on ``N`` equal pieces that reaches the goal exactly. It is a
    small second-order cone programme solved with clarabel.
``min_time_reference``
    The first ``T > 0`` with ``least_peak_thrust(T) <= 1``. Piecewise-constant thrust is a
    restriction of the true control set, so this is an upper bound on the true minimum time
    that converges to it as ``N`` grows (a few 1e-5 relative above it at ``N = 300``).
    The search certifies (by SOCP duality) that no earlier ``T`` has ``m_N <= 1``.
``least_peak_thrust_pieces`` / ``least_peak_thrust_bounds``
    The optimal pieces themselves; a lower bound on the continuous-time ``m(T)`` from the dual.
``necessary_windows``
    Intervals of ``T`` outside which the goal is certainly unreachable (cheap necessary test).
``integrate_thrust``
    Plain ODE integration (DOP853) of a given thrust history.
``closed_form_rest_to_rest_1d`` / ``closed_form_rest_to_rest_vertical`` / ``vertical_rest_to_rest_phases``
    Textbook bang-bang times for straight rest-to-rest moves.
"""

from __future__ import annotations

import math
import threading
import warnings
from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike
from scipy.integrate import IntegrationWarning, quad, solve_ivp
from scipy.optimize import minimize

__all__ = [
    "closed_form_rest_to_rest_1d",
    "closed_form_rest_to_rest_vertical",
    "integrate_thrust",
    "least_peak_thrust",
    "least_peak_thrust_bounds",
    "least_peak_thrust_pieces",
    "min_time_reference",
    "necessary_windows",
    "vertical_rest_to_rest_phases",
]

# Clarabel tolerances (gap and feasibility). On 100 random unit-size instances, 1e-11 gave
# Solved on all in about 12 iterations; 1e-12 ended AlmostSolved on half of them.
_TOL = 1e-11


def _vec3(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have 3 components, got shape {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def _boundary_defects(
    r0: np.ndarray, v0: np.ndarray, rf: np.ndarray, vf: np.ndarray, gravity: np.ndarray, T: float
) -> tuple[np.ndarray, np.ndarray]:
    """What the thrust alone must supply over [0, T]: ``(dr, dv)``.

    Integrating ``v' = u + g`` twice from ``(r0, v0)`` gives
    ``v(T) = v0 + g T + int_0^T u dt`` and ``r(T) = r0 + v0 T + g T^2/2 + int_0^T (T - t) u(t) dt``,
    so the thrust must satisfy ``int u = dv`` and ``int (T - t) u = dr`` with the values returned.
    """
    dv = vf - v0 - gravity * T
    dr = rf - r0 - v0 * T - 0.5 * gravity * T * T
    return dr, dv


def _checked(
    r0: ArrayLike, v0: ArrayLike, rf: ArrayLike, vf: ArrayLike, accel_max: float, gravity: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validated float copies of ``(r0, v0, rf, vf, gravity)``; checks ``accel_max > 0``."""
    if not (accel_max > 0 and math.isfinite(accel_max)):
        raise ValueError(f"accel_max must be positive and finite, got {accel_max}")
    return _vec3(r0, "r0"), _vec3(v0, "v0"), _vec3(rf, "rf"), _vec3(vf, "vf"), _vec3(gravity, "gravity")


def _nondimensional_defects(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    accel_max: float,
    gravity: ArrayLike,
    T: float,
    N: int,
) -> tuple[np.ndarray, np.ndarray]:
    """``(a, b) = (dr / (accel_max T^2), dv / (accel_max T))`` after validating every input."""
    r0a, v0a, rfa, vfa, ga = _checked(r0, v0, rf, vf, accel_max, gravity)
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"T must be positive and finite, got {T}")
    if N < 1:
        raise ValueError(f"N must be at least 1, got {N}")
    dr, dv = _boundary_defects(r0a, v0a, rfa, vfa, ga, T)
    return dr / (accel_max * T * T), dv / (accel_max * T)


@lru_cache(maxsize=8)
def _socp_data(N: int) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, list]:
    """Constant data of the nondimensional least-peak SOCP for ``N`` pieces.

    Nondimensionalisation: time ``s = t/T`` in [0, 1], thrust ``w_k = u_k / accel_max``. Piece ``k``
    covers ``s in [k/N, (k+1)/N]``. For a constant piece, exactly,

        int_piece u dt           = (T/N) u_k
        int_piece (T - t) u dt   = (T/N) (T - t_k - T/(2N)) u_k = (T^2/N) (1 - s_k) u_k,

    with ``s_k = (k + 1/2)/N`` the midpoint (the integrand is linear, so the midpoint rule is exact).
    Dividing the two boundary equations by ``accel_max T`` and ``accel_max T^2``:

        sum_k w_k / N            = b := dv / (accel_max T)
        sum_k (1 - s_k) w_k / N  = a := dr / (accel_max T^2).

    We use the second row minus half the first, ``sum_k (1/2 - s_k) w_k / N = a - b/2``; its weights
    sum to zero, so the two rows are orthogonal, which helps conditioning. Both right-hand sides
    are O(m) whatever the physical scale, so the SOCP is equally well scaled at millimetres and
    kilometres. Only the right-hand side depends on ``T`` and the boundary values.

    Variables ``x = [t, w_0, ..., w_{N-1}]``; minimise ``t`` s.t. 6 equalities and
    ``(t, w_k)`` in the second-order cone for each ``k``. Clarabel form: ``A x + s = b``.
    """
    nvar = 1 + 3 * N
    s_mid = (np.arange(N) + 0.5) / N
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    # 6 equality rows (zero cone): rows 0..2 velocity, rows 3..5 centred position.
    for i in range(3):
        wcols = 1 + 3 * np.arange(N) + i
        rows += [np.full(N, i), np.full(N, 3 + i)]
        cols += [wcols, wcols]
        vals += [np.full(N, 1.0 / N), (0.5 - s_mid) / N]
    # Cones: s = -A x = (t, w_k), so A holds -1 on the selected variables.
    for k in range(N):
        base = 6 + 4 * k
        rows.append(np.arange(base, base + 4))
        cols.append(np.array([0, 1 + 3 * k, 2 + 3 * k, 3 + 3 * k]))
        vals.append(-np.ones(4))
    A = sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(6 + 4 * N, nvar)
    )
    P = sp.csc_matrix((nvar, nvar))
    q = np.zeros(nvar)
    q[0] = 1.0
    cones = [clarabel.ZeroConeT(6)] + [clarabel.SecondOrderConeT(4) for _ in range(N)]
    return P, q, A, cones


_SOLVERS: dict[int, clarabel.DefaultSolver] = {}
_SOLVER_LOCK = threading.Lock()


def _settings() -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = _TOL
    st.tol_gap_rel = _TOL
    st.tol_feas = _TOL
    st.tol_ktratio = 1e-8
    st.max_iter = 200
    # Keep the problem exactly as written (no rows dropped), so that the solution vector
    # lines up with the variables above.
    st.presolve_enable = False
    return st


def _solve_nondimensional(a: np.ndarray, b: np.ndarray, N: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Least peak ``t``, pieces ``w`` (shape (N, 3)) and equality multipliers (6,) for defects ``a, b``."""
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("non-finite boundary defects")
    # m is positively homogeneous in (a, b): solve for unit-size defects and scale back. This keeps
    # the SOCP well scaled even far from the optimum (tiny T gives huge a).
    c = float(max(np.linalg.norm(a), np.linalg.norm(b)))
    if c == 0.0:  # coasting reaches the goal: no thrust needed (and no useful multipliers)
        return 0.0, np.zeros((N, 3)), np.zeros(6)
    rhs = np.zeros(6 + 4 * N)
    rhs[0:3] = b / c
    rhs[3:6] = (a - 0.5 * b) / c
    with _SOLVER_LOCK:
        solver = _SOLVERS.get(N)
        if solver is None:
            P, q, A, cones = _socp_data(N)
            solver = clarabel.DefaultSolver(P, q, A, rhs, cones, _settings())
            _SOLVERS[N] = solver
        else:
            # Only the right-hand side depends on T and the boundary values: reuse the set-up
            # (about half the cost of a call). Clarabel does not warm-start, so each solve is
            # independent of the previous one.
            solver.update(b=rhs)
        sol = solver.solve()
    status = sol.status
    if status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        raise RuntimeError(
            f"clarabel did not solve the least-peak SOCP (status {status}, N={N}, a={a}, b={b})"
        )
    x = np.asarray(sol.x, dtype=float)
    w = x[1:].reshape(N, 3)
    y = np.array(sol.z[:6], dtype=float)
    # Check the answer independently of clarabel's own (scaled) criteria: equality residual of the
    # pieces, and duality gap between their peak and the bound the multipliers certify.
    s_mid = (np.arange(N) + 0.5) / N
    resid = max(
        float(np.abs(w.mean(axis=0) - rhs[0:3]).max()),
        float(np.abs(((0.5 - s_mid)[:, None] * w).mean(axis=0) - rhs[3:6]).max()),
    )
    # The peak actually used by the returned pieces; it differs from x[0] only at solver accuracy.
    peak = float(max(x[0], np.max(np.linalg.norm(w, axis=1))))
    d_n = float(np.mean(np.linalg.norm(y[None, 0:3] + np.outer(0.5 - s_mid, y[3:6]), axis=1)))
    dual = abs(float(y @ rhs[0:6])) / d_n if d_n > 0 else 0.0
    gap = peak - dual
    # AlmostSolved (clarabel met only its reduced tolerances) occurs on degenerate problems such
    # as a pure hover at a_max = |g|; it is accepted when these checks pass. On 300 random
    # unit-size problems (a third of them near-hover): residual <= 3e-15 (Solved) and 3e-12
    # (AlmostSolved); relative gap <= 4.2e-10 and 2.2e-8. Limits: residual 1e-9, gap 1e-7.
    scale_gap = max(1.0, peak)
    if resid > 1e-9 or abs(gap) > 1e-7 * scale_gap:
        raise RuntimeError(
            f"clarabel's least-peak SOCP answer fails the independent check (status {status}, "
            f"equality residual {resid:.3g}, duality gap {gap:.3g}, N={N}, a={a}, b={b})"
        )
    # Undo the scaling; the multipliers do not depend on c (the dual is linear in the right-hand side).
    return peak * c, w * c, y


def least_peak_thrust(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    accel_max: float,
    gravity: ArrayLike,
    T: float,
    N: int = 300,
) -> float:
    """Least peak thrust, as a fraction of ``accel_max``, that reaches ``(rf, vf)`` at time ``T``.

    The thrust is piecewise constant on ``N`` equal pieces of ``[0, T]``; the boundary conditions
    are met exactly (the constant pieces are integrated in closed form, see ``_socp_data``).
    Returns ``m_N(T) = min max_k ||u_k|| / accel_max``. The goal is reachable at ``T`` with such a
    control exactly when the value is ``<= 1``. Since piecewise-constant controls are a subset of
    all controls, ``m_N(T) >= m(T)`` (the continuous-time value).

    Raises ``RuntimeError`` if clarabel reports neither ``Solved`` nor ``AlmostSolved``, or if its
    answer fails an independent check (equality residual <= 1e-9, duality gap <= 1e-7 relative,
    both recomputed here from the returned pieces and multipliers); ``ValueError`` on bad input.
    """
    a, b = _nondimensional_defects(r0, v0, rf, vf, accel_max, gravity, T, N)
    if not (np.any(a) or np.any(b)):
        return 0.0
    peak, _, _ = _solve_nondimensional(a, b, N)
    return peak


def least_peak_thrust_pieces(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    accel_max: float,
    gravity: ArrayLike,
    T: float,
    N: int = 300,
) -> tuple[float, np.ndarray]:
    """Like ``least_peak_thrust``, and also the optimal pieces: ``(m_N(T), u)``.

    ``u`` has shape ``(N, 3)`` in physical units (m/s^2); piece ``k`` acts on ``[k T/N, (k+1) T/N)``.
    """
    a, b = _nondimensional_defects(r0, v0, rf, vf, accel_max, gravity, T, N)
    if not (np.any(a) or np.any(b)):
        return 0.0, np.zeros((N, 3))
    peak, w, _ = _solve_nondimensional(a, b, N)
    return peak, w * accel_max


def _support_integral(alpha: np.ndarray, beta: np.ndarray) -> float:
    """``int_0^1 ||alpha (1 - s) + beta|| ds`` by adaptive quadrature (kink at the closest point)."""
    p = alpha + beta  # value at s = 0; the integrand is ||p - alpha s||
    aa = float(alpha @ alpha)
    pts = []
    if aa > 0:
        s_star = float(alpha @ p) / aa
        if 0.0 < s_star < 1.0:
            pts.append(s_star)
    with warnings.catch_warnings():
        # quad may report that roundoff stops it short of epsrel; it is then within a few 1e-14.
        warnings.simplefilter("ignore", IntegrationWarning)
        val, _ = quad(
            lambda s: float(np.linalg.norm(p - alpha * s)),
            0.0,
            1.0,
            points=pts or None,
            epsabs=0.0,
            epsrel=1e-13,
            limit=400,
        )
    return float(val)


def least_peak_thrust_bounds(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    accel_max: float,
    gravity: ArrayLike,
    T: float,
    N: int = 300,
    polish: bool = True,
) -> tuple[float, float]:
    """Two-sided bounds ``(lower, upper)`` on the continuous-time least peak thrust ``m(T)``.

    ``upper`` is ``least_peak_thrust`` (a piecewise-constant control that reaches the goal).
    ``lower`` uses the dual characterisation of the gauge of the reachable set: for every pair of
    vectors ``(alpha, beta)``, in nondimensional form (``A = dr/(a_max T^2)``, ``B = dv/(a_max T)``),

        m(T) >= (alpha . A + beta . B) / int_0^1 ||alpha (1 - s) + beta|| ds,

    since ``alpha . A + beta . B = int_0^1 (alpha (1 - s) + beta) . w(s) ds <= max||w|| * denominator``
    for any control ``w`` that reaches the goal. The SOCP's equality multipliers give a nearly
    good pair (its error is that of the discretisation, up to about 1e-5); with ``polish`` a
    derivative-free local maximisation (Powell) of the continuous ratio then improves it, typically
    to about 1e-12 of ``m(T)``. The denominator is computed by adaptive quadrature (relative accuracy
    about 1e-13). So ``lower <= m(T) <= upper``, and ``lower > 1`` proves that the goal cannot be
    reached at exactly time ``T`` by any control (not that it cannot be reached earlier).
    """
    a, b = _nondimensional_defects(r0, v0, rf, vf, accel_max, gravity, T, N)
    if not (np.any(a) or np.any(b)):
        return 0.0, 0.0
    peak, _, y = _solve_nondimensional(a, b, N)
    # Rows 0..2 pair with B, rows 3..5 with A - B/2: y1.B + y2.(A - B/2) = y2.A + (y1 - y2/2).B.
    alpha = y[3:6]
    beta = y[0:3] - 0.5 * y[3:6]
    sign = 1.0 if float(alpha @ a + beta @ b) >= 0.0 else -1.0  # (alpha, beta) -> -(alpha, beta)

    def ratio(x: np.ndarray) -> float:
        den = _support_integral(x[:3], x[3:])
        return sign * float(x[:3] @ a + x[3:] @ b) / den if den > 0 else 0.0

    x0 = np.concatenate([alpha, beta])
    scale = float(np.linalg.norm(x0))
    if scale == 0.0:
        return 0.0, peak
    x0 = x0 / scale  # the ratio is homogeneous of degree 0
    lower = ratio(x0)
    if polish:
        res = minimize(lambda x: -ratio(x), x0, method="Powell", options={"xtol": 1e-10, "ftol": 1e-14})
        lower = max(lower, -float(res.fun))
    return lower, peak


def _positive_real_roots(coeffs: np.ndarray) -> list[float]:
    """Positive real roots of a polynomial (highest degree first), tangencies included."""
    c = np.trim_zeros(np.asarray(coeffs, dtype=float), "f")
    if c.size <= 1:
        return []
    roots = np.roots(c)
    out = []
    for z in roots:
        # Near-real pairs (double roots where the polynomial only touches zero) count as real;
        # a spurious root only splits an interval in two, which is harmless.
        if abs(z.imag) <= 1e-6 * max(abs(z), 1e-300) and z.real > 0:
            out.append(float(z.real))
    return out


def necessary_windows(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    accel_max: float,
    gravity: ArrayLike,
) -> list[tuple[float, float]]:
    """Intervals of ``T > 0`` outside which the goal is certainly unreachable at time ``T``.

    With ``||u|| <= a``: ``||int u|| <= a T`` and ``||int (T - t) u|| <= a T^2 / 2``. Hence
    reachability at ``T`` needs ``f1(T) = a^2 T^2 - ||dv(T)||^2 >= 0`` (quadratic in ``T``) and
    ``f2(T) = a^2 T^4 / 4 - ||dr(T)||^2 >= 0`` (quartic). The set where both hold is a finite union
    of intervals, found from the polynomials' positive real roots. The last upper end may be
    ``inf``. The list is empty if the conditions never hold (the goal is unreachable).
    """
    r0a, v0a, rfa, vfa, ga = _checked(r0, v0, rf, vf, accel_max, gravity)
    acc = float(accel_max)
    # dv(T) = dv0 - g T ; dr(T) = d - v0 T - g T^2 / 2 (coefficient arrays, highest degree first).
    dv_poly = [np.array([-ga[i], vfa[i] - v0a[i]]) for i in range(3)]
    dr_poly = [np.array([-0.5 * ga[i], -v0a[i], rfa[i] - r0a[i]]) for i in range(3)]
    # np.convolve squares a polynomial without trimming leading zeros (np.polymul would).
    f1 = np.array([acc * acc, 0.0, 0.0]) - sum(np.convolve(p, p) for p in dv_poly)
    f2 = np.array([0.25 * acc * acc, 0.0, 0.0, 0.0, 0.0]) - sum(np.convolve(p, p) for p in dr_poly)
    pts = sorted({0.0, *_positive_real_roots(f1), *_positive_real_roots(f2)})
    ends = pts + [math.inf]
    windows: list[tuple[float, float]] = []
    for lo, hi in zip(ends[:-1], ends[1:], strict=True):
        mid = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * lo + 1.0
        if np.polyval(f1, mid) >= 0.0 and np.polyval(f2, mid) >= 0.0:
            if windows and windows[-1][1] == lo:
                windows[-1] = (windows[-1][0], hi)
            else:
                windows.append((lo, hi))
    return windows


def _quadratic_real_roots(c2: float, c1: float, c0: float) -> list[float]:
    """Real roots of ``c2 T^2 + c1 T + c0`` (``[]`` if none; degenerate degrees handled)."""
    if c2 != 0.0:
        disc = c1 * c1 - 4.0 * c2 * c0
        if disc < 0.0:
            return []
        # Stable quadratic formula (no cancellation between -c1 and sqrt(disc)).
        qq = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
        return [qq / c2, c0 / qq] if qq != 0.0 else [0.0]
    if c1 != 0.0:
        return [-c0 / c1]
    return []


def min_time_reference(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    accel_max: float,
    gravity: ArrayLike,
    N: int = 300,
    rel_tol: float = 1e-9,
    *,
    horizon_factor: float = 1e4,
    max_iter: int = 2000,
) -> float:
    """First ``T > 0`` with ``least_peak_thrust(..., T, N) <= 1`` (an upper bound on the minimum time).

    ``m_N(T)`` is not monotone in ``T`` (the goal may be reachable in a window, then not, then again),
    so a plain bisection could return a later window. Instead the search moves up from a safe lower
    bound and certifies every ``T`` it skips:

    1. Start at the left end of the first interval of ``necessary_windows`` (outside those
       intervals the goal is certainly unreachable, so the scan jumps over the gaps).
    2. At the current ``T_i``, solve the SOCP. If ``m_N(T_i) <= 1``, return ``T_i``. Otherwise its
       equality multipliers ``(alpha, beta)`` give, by weak duality, a lower bound valid for *every*
       horizon ``T``:

           m_N(T) >= rho(T) = (alpha . dr(T) / T^2 + beta . dv(T) / T) / (accel_max D),
           D = (1/N) sum_k ||alpha (1 - s_k) + beta||,

       (``D`` does not depend on ``T``), with equality at ``T_i`` up to the solver's duality gap.
       ``rho(T) > 1`` is the quadratic inequality ``alpha . dr(T) + T beta . dv(T) - accel_max D T^2 > 0``,
       so ``m_N > 1`` on all of ``(T_i, T_{i+1})``, ``T_{i+1}`` being the quadratic's next root.
       Since ``rho`` is tangent to ``m_N`` at ``T_i`` (``m_N`` is the upper envelope of such
       functions), this is a Newton-like step from below, and it converges fast near the crossing.
    3. The step stalls when ``m_N(T_i) - 1`` falls to the solver's duality gap (about 1e-10). From
       there the scan steps up by ``rel_tol / 2``, doubling each time (up to ``1000 rel_tol``),
       and bisects back to ``rel_tol / 2`` once ``m_N <= 1``. This last stretch is not certified,
       but there ``m_N`` is within solver noise of 1 anyway.

    So the result satisfies ``m_N(result) <= 1``, and ``m_N > 1`` is certified on ``(0, T_s)``, where
    ``T_s`` is the stall point, at which ``m_N - 1`` is at the solver's accuracy (about 1e-10).
    Returns ``0.0`` when the start equals the goal.

    Raises ``RuntimeError`` when the goal is unreachable: certified (no window, or a multiplier
    bound ``rho > 1`` for all later ``T``), or not found before ``horizon_factor`` times the
    natural time scale of the move, or within ``max_iter`` SOCP solves.
    """
    r0a, v0a, rfa, vfa, ga = _checked(r0, v0, rf, vf, accel_max, gravity)
    if not (0 < rel_tol < 0.1):
        raise ValueError(f"rel_tol must be in (0, 0.1), got {rel_tol}")
    if N < 1:
        raise ValueError(f"N must be at least 1, got {N}")
    if np.array_equal(r0a, rfa) and np.array_equal(v0a, vfa):
        return 0.0

    windows = necessary_windows(r0a, v0a, rfa, vfa, accel_max, ga)
    if not windows:
        raise RuntimeError(
            "goal unreachable: the necessary conditions ||dv|| <= a T and ||dr|| <= a T^2/2 "
            "never hold together"
        )
    t_scale = max(
        windows[0][0],
        math.sqrt(float(np.linalg.norm(rfa - r0a)) / accel_max)
        + float(np.linalg.norm(vfa - v0a)) / accel_max,
    )
    horizon = horizon_factor * t_scale
    s_mid = (np.arange(N) + 0.5) / N
    d = rfa - r0a
    dv0 = vfa - v0a

    memo: dict[float, tuple[float, np.ndarray]] = {}

    def solve(T: float) -> tuple[float, np.ndarray]:
        """``m_N(T)`` and the equality multipliers, memoised."""
        if T not in memo:
            a, b = _nondimensional_defects(r0a, v0a, rfa, vfa, accel_max, ga, T, N)
            peak, _, y = _solve_nondimensional(a, b, N)
            memo[T] = (peak, y)
        return memo[T]

    # Each window is widened by 1e-7 relative on both sides: its ends come from np.roots, whose
    # error can reach ~1e-8 relative at a near-double root. Starting a little below the first
    # window (where m > 1) also means that a crossing at its very start (a constant-direction
    # optimum) is approached from the infeasible side. (windows[0][0] > 0: it is 0 only when the
    # start equals the goal, handled above.)
    widen = 1e-7
    T = windows[0][0] * (1.0 - widen)
    stall_step = 0.5 * rel_tol
    for _ in range(max_iter):
        # Skip the gaps between necessary windows (certified unreachable there).
        for lo, hi in windows:
            if T < hi * (1.0 + widen):
                T = max(T, lo * (1.0 - widen))
                break
        else:
            raise RuntimeError(f"goal unreachable: beyond every necessary window {windows}")
        if T > horizon:
            raise RuntimeError(f"no feasible T found up to the horizon {horizon:.6g} s")
        peak, y = solve(T)
        if peak <= 1.0:
            return T
        a, b = _nondimensional_defects(r0a, v0a, rfa, vfa, accel_max, ga, T, N)
        alpha = y[3:6]
        beta = y[0:3] - 0.5 * y[3:6]
        if float(alpha @ a + beta @ b) < 0.0:  # the multipliers' sign convention is irrelevant
            alpha, beta = -alpha, -beta
        D = float(np.mean(np.linalg.norm(beta[None, :] + np.outer(1.0 - s_mid, alpha), axis=1)))
        # p(T) = alpha . dr(T) + T beta . dv(T) - accel_max D T^2, dr = d - v0 T - g T^2/2, dv = dv0 - g T.
        coeffs = (
            float(-0.5 * alpha @ ga - beta @ ga) - accel_max * D,
            float(-alpha @ v0a + beta @ dv0),
            float(alpha @ d),
        )
        p_here = (coeffs[0] * T + coeffs[1]) * T + coeffs[2]
        # Roots just below T count as T: with p(T) > 0 but tiny, rounding can put the next root a
        # hair below T. Then the step stalls (handled below) rather than skipping anything.
        later = [r for r in _quadratic_real_roots(*coeffs) if r >= T * (1.0 - 1e-9)]
        if p_here <= 0.0:
            t_next = T  # rho(T) <= 1 < m_N(T): m_N - 1 is below the solver's duality gap
        elif later:
            t_next = max(min(later), T)
        elif coeffs[0] > 0.0 or (coeffs[0] == 0.0 and coeffs[1] >= 0.0):
            # p > 0 at T, no root after T and p does not tend to -inf: rho > 1 for every later T.
            raise RuntimeError(
                f"goal unreachable: the multiplier bound at T={T:.9g} s shows m > 1 for every later T"
            )
        else:
            t_next = T  # p -> -inf yet no root found after T: only rounding; step minimally
        if t_next > T * (1.0 + 0.5 * rel_tol):
            T = t_next
            stall_step = 0.5 * rel_tol
            continue
        # Stalled: m_N - 1 is at the level of the solver's accuracy. Step up by a growing amount
        # and bisect back once m_N <= 1 (uncertified, but only within the solver's noise).
        t_lo = max(t_next, T)
        t_hi = t_lo * (1.0 + stall_step)
        if solve(t_hi)[0] <= 1.0:
            while t_hi - t_lo > 0.5 * rel_tol * t_hi:
                mid = 0.5 * (t_lo + t_hi)
                if solve(mid)[0] <= 1.0:
                    t_hi = mid
                else:
                    t_lo = mid
            return t_hi
        T = t_hi
        # Capped, so that a stretch where m_N stays within noise above 1 is crossed in small steps
        # (each followed by a certified step from the new point).
        stall_step = min(2.0 * stall_step, 1e3 * rel_tol)
    raise RuntimeError(f"min_time_reference did not converge in {max_iter} SOCP solves")


def integrate_thrust(
    thrust: Callable[[float], ArrayLike],
    r0: ArrayLike,
    v0: ArrayLike,
    gravity: ArrayLike,
    T: float,
    rtol: float = 1e-12,
    atol: float | ArrayLike | None = None,
    max_step: float | None = None,
    breakpoints: Sequence[float] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate ``r' = v, v' = thrust(t) + g`` from 0 to ``T`` with DOP853; return ``(r(T), v(T))``.

    ``thrust`` maps a float ``t`` to a length-3 array (physical units, m/s^2).

    ``atol`` (default): scale-aware. Let ``U`` be the largest ``||thrust(t)||`` over 33 evenly spaced
    samples of ``[0, T]``, ``A = U + ||g||``. The velocity scale is ``Sv = max(||v0||, A T)`` and the
    position scale ``Sr = max(||r0||, ||v0|| T, A T^2)``; the default is ``rtol * Sr`` on the three
    position components and ``rtol * Sv`` on the three velocity components. So the absolute error
    allowed is ``rtol`` relative to the size of the motion, from millimetres to kilometres, and
    components that pass through zero do not force needlessly tiny steps. A scalar or 6-vector
    ``atol`` is passed through unchanged.

    ``max_step`` (default ``T / 200``): the adaptive step control only sees the thrust at its stage
    points. A flip that persists (bang-bang, or a smooth turn-over of any width) is always seen,
    because the samples after it differ, and the error control then shrinks the steps around it:
    a tanh flip of width 1e-6 T came out within about 1e-12 of the exact velocity (relative to
    the move's velocity scale), with any ``max_step``. What a long step can miss entirely is a short *pulse*
    (a flip and a flip back between two samples). The default keeps at least 200 steps of 12
    stages, so features longer than about ``T / 200`` are always sampled, at a cost of a few
    hundredths of a second. Do not set ``max_step`` to the width of a very sharp flip: that is
    millions of steps; pass ``breakpoints`` instead.

    ``breakpoints``: times in ``(0, T)`` where the thrust is discontinuous (or nearly so); the
    integration restarts at each one, so no step straddles a discontinuity. For a true jump this
    brings the error from about 3e-11 of the move's scale (the step control crossing the jump)
    down to rounding (about 1e-15).
    """
    r0a, v0a, ga = _vec3(r0, "r0"), _vec3(v0, "v0"), _vec3(gravity, "gravity")
    if not (T >= 0 and math.isfinite(T)):
        raise ValueError(f"T must be non-negative and finite, got {T}")
    if T == 0:
        return r0a.copy(), v0a.copy()
    if atol is None:
        samples = np.linspace(0.0, T, 33)
        u_max = max(float(np.linalg.norm(_vec3(thrust(float(t)), "thrust(t)"))) for t in samples)
        acc = u_max + float(np.linalg.norm(ga))
        s_v = max(float(np.linalg.norm(v0a)), acc * T)
        s_r = max(float(np.linalg.norm(r0a)), float(np.linalg.norm(v0a)) * T, acc * T * T)
        tiny = np.finfo(float).tiny
        atol_arr: float | np.ndarray = np.array([max(rtol * s_r, tiny)] * 3 + [max(rtol * s_v, tiny)] * 3)
    else:
        atol_arr = np.asarray(atol, dtype=float) if np.ndim(atol) else float(atol)
    step = T / 200.0 if max_step is None else float(max_step)

    knots = [0.0] + sorted(float(b) for b in breakpoints if 0.0 < b < T) + [float(T)]
    y = np.concatenate([r0a, v0a])
    for t_a, t_b in zip(knots[:-1], knots[1:], strict=True):
        if t_b <= t_a:
            continue
        # DOP853 samples the right-hand side at both ends of each step. At a breakpoint the thrust
        # must be taken from inside the current segment, whichever side-convention ``thrust`` uses
        # at the jump, so samples are kept ``delta`` inside it. ``delta`` is 1e-12 of the segment,
        # far above the rounding of ``t`` (so piece lookups like ``int(t / T * N)`` land in the
        # right piece) and far below anything that changes a smooth thrust noticeably.
        delta = 1e-12 * (t_b - t_a) if len(knots) > 2 else 0.0
        lo_t, hi_t = t_a + delta, t_b - delta

        def rhs(t: float, y: np.ndarray, lo_t: float = lo_t, hi_t: float = hi_t) -> np.ndarray:
            u = np.asarray(thrust(min(max(float(t), lo_t), hi_t)), dtype=float).reshape(3)
            return np.concatenate([y[3:], u + ga])

        sol = solve_ivp(
            rhs, (t_a, t_b), y, method="DOP853", rtol=rtol, atol=atol_arr, max_step=min(step, t_b - t_a)
        )
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{t_a}, {t_b}]: {sol.message}")
        y = sol.y[:, -1]
    return y[:3].copy(), y[3:].copy()


def closed_form_rest_to_rest_1d(distance: float, accel_max: float) -> float:
    """Minimum time of a straight rest-to-rest move of ``distance`` without gravity.

    Bang-bang: full thrust for ``T/2``, full braking for ``T/2``; ``distance = a (T/2)^2``, so
    ``T = 2 sqrt(distance / a)``.
    """
    if not accel_max > 0:
        raise ValueError(f"accel_max must be positive, got {accel_max}")
    return 2.0 * math.sqrt(abs(distance) / accel_max)


def vertical_rest_to_rest_phases(rise: float, accel_max: float, g: float) -> tuple[float, float]:
    """Durations ``(t1, t2)`` of the two bang-bang phases of a vertical rest-to-rest move.

    ``rise`` is the signed height change (positive upward), ``g > 0`` the magnitude of gravity,
    which points down. Thrust is along the vertical (any sideways component would only reduce the
    useful one).

    Going up: accelerate upward at net ``a1 = a_max - g`` (full thrust up), then brake at net
    ``a2 = a_max + g`` (full thrust down, helped by gravity). Going down: accelerate downward at
    ``a1 = a_max + g``, brake at ``a2 = a_max - g``. With peak speed ``V = a1 t1 = a2 t2``:
    ``|rise| = V^2 / (2 a1) + V^2 / (2 a2)``, so ``V = sqrt(2 |rise| a1 a2 / (a1 + a2))``.
    Requires ``a_max > g`` (otherwise a climb, or a stop after a descent, is impossible).
    """
    if not (accel_max > g >= 0):
        raise ValueError(f"need accel_max > g >= 0, got accel_max={accel_max}, g={g}")
    h = abs(rise)
    if rise >= 0:
        a1, a2 = accel_max - g, accel_max + g
    else:
        a1, a2 = accel_max + g, accel_max - g
    v_peak = math.sqrt(2.0 * h * a1 * a2 / (a1 + a2))
    return v_peak / a1, v_peak / a2


def closed_form_rest_to_rest_vertical(rise: float, accel_max: float, g: float) -> float:
    """Minimum time of a vertical rest-to-rest move (see ``vertical_rest_to_rest_phases``).

    It simplifies to ``2 sqrt(|rise| a_max / (a_max^2 - g^2))``, the same up and down.
    """
    t1, t2 = vertical_rest_to_rest_phases(rise, accel_max, g)
    return t1 + t2


def integrate_waypoints(traj: Any, per_segment: bool) -> list[tuple[np.ndarray, np.ndarray]]:
    """End state of each segment of a planned trajectory by DOP853 on its sampled thrust, flown from the
    start (``per_segment=False``) or from each segment's own waypoint and waypoint velocity."""
    edges = traj.waypoint_times
    r, v = traj.waypoints[0], traj.waypoint_velocities[0]
    out = []
    for i in range(len(traj.segment_durations)):
        if per_segment:
            r, v = traj.waypoints[i], traj.waypoint_velocities[i]
        t0 = edges[i]

        def thrust(t: float, t0: float = t0) -> np.ndarray:
            return traj.sample(min(t0 + t, traj.duration)).thrust[0]

        bps = ()
        if traj.method == "nlp":
            bps = tuple(np.cumsum(traj.nlp.piece_durations[i])[:-1])
        r, v = integrate_thrust(thrust, r, v, traj.gravity, traj.segment_durations[i], breakpoints=bps)
        out.append((r, v))
    return out
