"""Independent numerical reference for minimum-time point-mass steering WITH LIMITS.

An oracle for the tests of ``tofly``: it never imports ``tofly``, uses only numpy, scipy and
clarabel, and shares no code with the library (nor with ``reference.py``, which it does not import).

Model and limits
----------------
``r' = v``, ``v' = u + g``, constant gravity ``g``, up ``e = -g/|g|``. The limits (each optional but
the first):

- ``accel_max`` A:         ``|u| <= A``;
- ``max_speed`` V:         ``|v(t)| <= V`` for all t;
- ``max_climb`` c:         ``v.e <= c``;  ``max_descent`` d: ``-v.e <= d`` (for all t);
- ``max_tilt`` theta (deg, ``0 < theta <= 90``): ``u.e >= |u| cos(theta)``;
- ``max_thrust_rate`` J:   ``|du/dt| <= J``;
- ``hover_ends``:          ``u(0) = u(T) = -g``.

Contents
--------
``min_time_limited``
    The first ``T`` (found by a dual-certified scan up from a lower bound, then bisection) at which
    the least-peak SOCP below has value ``m_N(T) <= 1``; returns a ``LimitedReference`` (time,
    control, exact states).
``least_peak_limited``
    ``m_N(T)`` itself, and the optimal control (``least_peak_limited_control``).
``necessary_windows_limited``
    Intervals of ``T`` outside which the goal is certainly unreachable (a cheap relaxation), whose
    first left end is a lower bound on the continuous minimum time (``lower_bound_limited``).
``accelerate_cruise_brake_time`` / ``vertical_cruise_time``
    Textbook closed forms of straight 1D moves with a speed limit.

Discretisation: why ``T`` is an upper bound
-------------------------------------------
The horizon is split into ``N`` equal pieces of length ``h = T/N`` with nodes ``t_k = k h``.

*Piecewise-constant thrust* (used when there is neither a thrust-rate limit nor ``hover_ends``):
``u = u_k`` on piece k. Then ``v`` is piecewise LINEAR, so on each piece ``v(t)`` is a convex
combination of the node values ``v_k, v_{k+1}``. All three velocity limits (the ball ``|v| <= V`` and
the two half-spaces of climb and descent) are convex sets, so imposing them at the nodes imposes them
for every t. The thrust limits (ball, tilt cone) are convex and imposed on each constant piece, so
they also hold for every t. Hence every discrete solution is a genuine continuous control that
satisfies every limit at every instant: the discrete problem is a *restriction* of the continuous
one, and its first feasible T is an upper bound on the continuous minimum time.

*Piecewise-linear thrust* (used when ``max_thrust_rate`` or ``hover_ends`` is set): ``u`` is
continuous and linear between node values ``u_0 .. u_N``. The thrust limits are convex, so node
constraints imply them on each segment; ``du/dt = (u_{k+1} - u_k)/h`` is constant on a piece, so
``|u_{k+1} - u_k| <= J h`` is exactly the rate limit; ``hover_ends`` fixes ``u_0 = u_N = -g``. The
velocity on piece k is a QUADRATIC in ``s = (t - t_k)/h``, written in Bernstein (Bezier) form

    v = (1-s)^2 P0 + 2 s (1-s) P1 + s^2 P2,   P0 = v_k,  P2 = v_{k+1},
    P1 = v_k + (h/2)(u_k + g) = v_{k+1} - (h/2)(u_{k+1} + g)

(``dv/ds = h (u + g)`` at both ends fixes P1). The Bernstein weights are non-negative and sum to
one, so ``v(t)`` lies in the convex hull of ``P0, P1, P2``; imposing the (convex) velocity limits on
the nodes AND on the control points P1 therefore imposes them for all t. This is again a
restriction, slightly more conservative than the exact constraint: the curve's midpoint is
``(P0 + 2 P1 + P2)/4``, at distance ``h |u_k - u_{k+1}| / 8 <= J h^2 / 8`` from P1, so the extra
margin is second order in h.

Convergence: the restricted optimum tends to the continuous one as N grows (for a rest-to-rest
accelerate-cruise-brake move the excess is at most ``(a1 + a2) h^2 / (8 V)``, see
``accelerate_cruise_brake_time``; without limits it matches ``reference.py``'s error, a few 1e-5
relative at N = 300 when the switch does not fall on a node).

The least-peak SOCP at fixed T
------------------------------
A pure feasibility SOCP is ill-posed near the boundary (the feasible set shrinks to a point and
infeasibility certificates are numerically weak). Instead one scalar ``t`` relaxes ALL limits at
once, and the SOCP minimises it:

    |u_k| <= t A,   |v| <= t V,   v.e <= t c,   -v.e <= t d,   |u_{k+1} - u_k| <= t J h,
    cos(theta) |u_perp| - sin(theta) u.e <= (t - 1) A          (tilt cone, shifted by (t-1)A),

with the boundary equations and the dynamics as exact equalities. Each constraint is convex in
``(t, u, v)`` and relaxes as t grows, so ``{t feasible}`` is an interval ``[m_N(T), inf)`` and
``m_N(T) <= 1`` if and only if the original limits are feasible at T. For t large every
constraint is slack (the tilt cone's shift grows with t), so the SOCP is always strictly feasible
and the value passes smoothly through 1. (The tilt cone is homogeneous, so it is shifted rather
than scaled; ``cos(theta)|u_perp| - sin(theta) u.e`` is the distance from u to the cone, for u in the
region whose nearest cone point lies on the rim.) A climb or descent limit of exactly 0 cannot be
relaxed by scaling; it stays hard (both 0: the vertical velocity is pinned by equalities, altitude
held), and the SOCP may then be infeasible, which counts as ``m_N = inf``.

Velocity constraints are imposed on interior nodes and control points only: ``v_0`` and ``v_N`` are
data, checked once against the limits (``ValueError`` if they violate one by more than 1e-12
relative). Imposing them inside the SOCP would pin ``m_N >= 1`` whenever a boundary speed sits on its
limit, and the test ``m_N <= 1`` would then be decided by solver noise. For the same reason, with
``hover_ends`` the control points of the first and last pieces (which equal ``v_0`` and ``v_N``
exactly) are not imposed.

Variables are nondimensional (time ``s = t/T``, thrust ``w = u/A``, velocity ``v/(A T)``, position
``r/(A T^2)``), so every coefficient is O(1) near the optimum at any physical scale.

Independent check of each solve. The returned thrust is re-integrated exactly (closed-form
polynomials, node by node) from ``(r0, v0)``; the reported ``m_N`` is the peak of the relaxed
constraints evaluated on THAT trajectory, so ``m_N <= 1`` is a statement about the actual control,
not about clarabel's variables. The integrated end state must match the goal to ``_RESID_MAX = 1e-9``
(nondimensional; measured <= 1e-10) and clarabel's dual objective must lie within
``_GAP_MAX = 1e-7`` (relative) of the recomputed peak, otherwise ``RuntimeError``. Measured on 220
solves of 30 random problems with random subsets of limits: relative gap <= 2e-8 when clarabel
reports Solved and <= 5e-8 when it reports AlmostSolved (12 % of the solves, nearly all with a
thrust-rate limit). The gap is mostly the recomputation, not clarabel: a velocity-limit row whose
scale ``V/(A T)`` is small turns clarabel's absolute residual (~1e-10) into a larger relative one.
So ``m_N`` is accurate to a few 1e-8 in the worst cases, about 1e-10 in most.

The search for T
----------------
``m_N(T)`` is not monotone and the feasible set ``{T : m_N(T) <= 1}`` need not be an interval (a fast
flying start with the goal on its path is reachable near the coasting time, then not, then again
much later after turning back). Plain bisection on a wide bracket can therefore converge to a later
window. The search instead moves up from a lower bound and certifies every T it skips:

1. Start at the left end of the first interval of ``necessary_windows_limited`` (or at the caller's
   ``t_lo``), lowered by ``_WIDEN = 1e-7`` relative (the roots come from ``np.roots``, accurate to
   ~1e-8 relative at a near-double root). Gaps between necessary windows are jumped over.
2. At the current T solve the SOCP; if ``m_N(T) <= 1``, stop. Otherwise its duals give a lower
   bound on ``m_N`` valid at every other horizon (``_Problem.certified_next``: only the coefficients
   of t and the right-hand side depend on T, so the same duals, rescaled, stay dual feasible);
   ``m_N > 1`` is certified up to the first root of a cubic, and the scan jumps there. The bound
   touches ``m_N`` at the current T, so the step is Newton-like and converges fast.
3. Near the crossing the step stalls (``m_N - 1`` at the solver's accuracy). From there the scan
   steps by ``rel_tol / 2``, doubling each time up to ``1000 rel_tol``, until ``m_N <= 1``; this
   stretch is not certified, but there ``m_N`` is within solver noise of 1 anyway.
4. Bisect between the last T with ``m_N > 1`` and the first with ``m_N <= 1`` down to ``rel_tol``
   (default 1e-9) relative; return the feasible end. (Inside that bracket several crossings are
   possible only within solver noise.)

When even the relaxed SOCP is infeasible (hard zero climb/descent limits) there are no useful duals
and the scan steps by ``scan_step`` (default 1e-2) relative, uncertified; ``LimitedReference.certified``
then says False. Typical cost: 4 to 12 SOCP solves per search.

``rel_tol = 1e-9`` is an order above the SOCP's usual accuracy in m (1e-10; near a crossing
``dm/dT ~ 1/T``, so that is also its accuracy in relative T); in the worst cases above, the result
carries the solver's few 1e-8 instead.

Tolerances, in one place: clarabel gap/feasibility ``_TOL = 1e-10`` (1e-11 doubled the share of
AlmostSolved, 26 % against 12 %, for no gain in the checked gap); end-state residual 1e-9; dual gap
1e-7 relative; boundary velocities checked against the limits with 1e-12 relative slack (rounding of
data that sits exactly on a limit); windows widened by 1e-7.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

__all__ = [
    "LimitedReference",
    "accelerate_cruise_brake_time",
    "least_peak_limited",
    "least_peak_limited_control",
    "lower_bound_limited",
    "min_time_limited",
    "necessary_windows_limited",
    "velocity_check_points",
    "vertical_cruise_time",
]

# Clarabel's gap and feasibility tolerances (see the module docstring).
_TOL = 1e-10
# Independent checks of each SOCP answer (nondimensional end-state residual; relative dual gap).
_RESID_MAX = 1e-9
_GAP_MAX = 1e-7
# Slack allowed when checking the boundary velocities against the velocity limits (relative).
_DATA_SLACK = 1e-12
# Widening of the necessary windows (relative), for the accuracy of np.roots.
_WIDEN = 1e-7


# --------------------------------------------------------------------------------------------
# Input handling
# --------------------------------------------------------------------------------------------


def _vec3(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {x!r}")
    return arr


def _opt_limit(x: float | None, name: str, allow_zero: bool = False) -> float | None:
    if x is None:
        return None
    x = float(x)
    ok = (x >= 0.0) if allow_zero else (x > 0.0)
    if not (ok and math.isfinite(x)):
        raise ValueError(f"{name} must be {'non-negative' if allow_zero else 'positive'} and finite, got {x}")
    return x


@dataclass(frozen=True)
class _Limits:
    """Validated limits (physical units) and derived geometry."""

    accel_max: float
    gravity: np.ndarray
    max_speed: float | None
    max_climb: float | None
    max_descent: float | None
    max_tilt: float | None  # degrees
    max_thrust_rate: float | None
    hover_ends: bool
    up: np.ndarray | None = field(default=None)  # e = -g/|g| (None when g = 0)
    perp: np.ndarray | None = field(default=None)  # (2, 3): orthonormal basis orthogonal to e

    @property
    def linear(self) -> bool:
        """Piecewise-linear thrust (a thrust-rate limit or hover ends), else piecewise constant."""
        return self.max_thrust_rate is not None or self.hover_ends

    def as_dict(self) -> dict[str, object]:
        return {
            "accel_max": self.accel_max,
            "gravity": tuple(float(x) for x in self.gravity),
            "max_speed": self.max_speed,
            "max_climb": self.max_climb,
            "max_descent": self.max_descent,
            "max_tilt": self.max_tilt,
            "max_thrust_rate": self.max_thrust_rate,
            "hover_ends": self.hover_ends,
        }


def _make_limits(
    accel_max: float,
    gravity: ArrayLike,
    max_speed: float | None,
    max_climb: float | None,
    max_descent: float | None,
    max_tilt: float | None,
    max_thrust_rate: float | None,
    hover_ends: bool,
) -> _Limits:
    A = float(accel_max)
    if not (A > 0.0 and math.isfinite(A)):
        raise ValueError(f"accel_max must be positive and finite, got {accel_max}")
    g = _vec3(gravity, "gravity")
    V = _opt_limit(max_speed, "max_speed")
    c = _opt_limit(max_climb, "max_climb", allow_zero=True)
    d = _opt_limit(max_descent, "max_descent", allow_zero=True)
    J = _opt_limit(max_thrust_rate, "max_thrust_rate")
    th = None
    if max_tilt is not None:
        th = float(max_tilt)
        if not (0.0 < th <= 90.0):
            raise ValueError(f"max_tilt must be in (0, 90] degrees, got {max_tilt}")
    gn = float(np.linalg.norm(g))
    up = perp = None
    if gn > 0.0:
        up = -g / gn
        # Two unit vectors orthogonal to e (and to each other): Gram-Schmidt on the axis least
        # aligned with e.
        a = np.zeros(3)
        a[int(np.argmin(np.abs(up)))] = 1.0
        p1 = a - (a @ up) * up
        p1 /= np.linalg.norm(p1)
        perp = np.vstack([p1, np.cross(up, p1)])
    elif c is not None or d is not None or th is not None:
        raise ValueError("max_climb, max_descent and max_tilt need a non-zero gravity (they use 'up')")
    return _Limits(A, g, V, c, d, th, J, bool(hover_ends), up, perp)


def _check_boundary_velocity(v: np.ndarray, lim: _Limits, name: str) -> None:
    """The boundary velocities are data: they must satisfy the velocity limits themselves."""
    if lim.max_speed is not None and np.linalg.norm(v) > lim.max_speed * (1 + _DATA_SLACK):
        raise ValueError(f"|{name}| = {np.linalg.norm(v):.12g} exceeds max_speed {lim.max_speed}")
    if lim.up is not None:
        ve = float(v @ lim.up)
        scale = max(float(np.linalg.norm(v)), 1e-300)
        if lim.max_climb is not None and ve > lim.max_climb + _DATA_SLACK * scale:
            raise ValueError(f"{name} climbs at {ve:.12g} > max_climb {lim.max_climb}")
        if lim.max_descent is not None and -ve > lim.max_descent + _DATA_SLACK * scale:
            raise ValueError(f"{name} descends at {-ve:.12g} > max_descent {lim.max_descent}")


# --------------------------------------------------------------------------------------------
# The SOCP at fixed T
# --------------------------------------------------------------------------------------------


class _Builder:
    """Rows of ``A x + s = b`` (clarabel's form), grouped by cone in clarabel's order.

    Only two things depend on the horizon T: the coefficients of the relaxation variable ``t``
    (column 0), each ``coef * T**power`` with power -1, 0 or 1, and the right-hand side,
    ``b0 + b1 / T + b2 / T**2``. Everything else is built once per problem.
    """

    def __init__(self) -> None:
        self.rows: list[int] = []
        self.cols: list[int] = []
        self.vals: list[float] = []
        self.tcoef: list[float] = []
        self.tpow: list[int] = []
        self.b: list[tuple[float, float, float]] = []
        self.cones: list[object] = []
        self.n = 0

    def add(
        self,
        entries: Sequence[tuple[int, float]],
        b0: float = 0.0,
        b1: float = 0.0,
        b2: float = 0.0,
        t: tuple[float, int] | None = None,
    ) -> None:
        """One row: ``t_coef T**t_pow * t + sum(val * x[col]) + s = b0 + b1/T + b2/T^2``."""
        for c, v in entries:
            self.rows.append(self.n)
            self.cols.append(c)
            self.vals.append(v)
        if t is not None:
            self.rows.append(self.n)
            self.cols.append(0)
            self.vals.append(t[0])
        self.tcoef.append(0.0 if t is None else float(t[0]))
        self.tpow.append(0 if t is None else int(t[1]))
        self.b.append((float(b0), float(b1), float(b2)))
        self.n += 1

    def close(self, cone_type: type) -> None:
        """End the rows added since the last cone as one cone of ``cone_type`` (none if no rows)."""
        start = sum(int(c.dim) for c in self.cones)
        if self.n > start:
            self.cones.append(cone_type(self.n - start))


def _settings() -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = _TOL
    st.tol_gap_rel = _TOL
    st.tol_feas = _TOL
    st.tol_ktratio = 1e-8
    st.max_iter = 300
    # Keep the rows as written, so that the duals line up with the constraints built here.
    st.presolve_enable = False
    st.chordal_decomposition_enable = False
    return st


@dataclass
class _Solve:
    """One least-peak solve: value (inf if infeasible), thrust (physical units), end-state residual,
    status, and the duals ``z`` (for the certified step of the search)."""

    peak: float
    thrust: np.ndarray | None
    residual: float
    status: str
    z: np.ndarray | None
    gap: float = math.nan


class _Problem:
    """The boundary data and limits of one two-point problem; ``solve(T)`` gives ``m_N(T)``."""

    def __init__(
        self, r0: np.ndarray, v0: np.ndarray, rf: np.ndarray, vf: np.ndarray, lim: _Limits, N: int
    ) -> None:
        if N < 2:
            raise ValueError(f"N must be at least 2, got {N}")
        self.r0, self.v0, self.rf, self.vf, self.lim, self.N = r0, v0, rf, vf, lim, N
        _check_boundary_velocity(v0, lim, "v0")
        _check_boundary_velocity(vf, lim, "vf")
        if lim.hover_ends and lim.accel_max < float(np.linalg.norm(lim.gravity)):
            raise ValueError("hover_ends needs accel_max >= |g|")
        self.n_solves = 0
        self._build()
        self._solver: clarabel.DefaultSolver | None = None

    def _velocity_points(self, iw: int, inu: int, gam: np.ndarray) -> list[tuple[list, np.ndarray]]:
        """The velocities on which the velocity limits are imposed, each ``L x + c`` (nondimensional):
        a list, per component, of ``(column, coefficient)``, and the constant 3-vector ``c``."""
        N, lim = self.N, self.lim
        pts: list[tuple[list, np.ndarray]] = []
        for k in range(1, N):  # interior nodes
            pts.append(([[(inu + 3 * k + i, 1.0)] for i in range(3)], np.zeros(3)))
        if lim.linear:  # Bezier control points P1 = nu_k + (w_k + gamma)/(2N)
            for k in range(N):
                if lim.hover_ends and k in (0, N - 1):
                    continue  # equals v0 / vf exactly (data, already checked)
                if k < N - 1:
                    comps = [[(inu + 3 * k + i, 1.0), (iw + 3 * k + i, 0.5 / N)] for i in range(3)]
                    pts.append((comps, gam * (0.5 / N)))
                else:  # right-hand form, so that it involves the free node w_N, not the pinned nu_N
                    comps = [[(inu + 3 * N + i, 1.0), (iw + 3 * N + i, -0.5 / N)] for i in range(3)]
                    pts.append((comps, -gam * (0.5 / N)))
        return pts

    def _build(self) -> None:
        """The SOCP's structure (see the module docstring), nondimensional, T-free parts once."""
        N, lim = self.N, self.lim
        A = lim.accel_max
        lin = lim.linear
        nw = N + 1 if lin else N
        iw, inu = 1, 1 + 3 * nw
        nvar = inu + 3 * (N + 1)
        gam = lim.gravity / A
        bld = _Builder()

        # Zero cone: boundary velocities (nu = v / (A T)), dynamics, position, hover ends, and the
        # vertical velocity when both climb and descent are 0.
        for i in range(3):
            bld.add([(inu + i, 1.0)], b1=self.v0[i] / A)
            bld.add([(inu + 3 * N + i, 1.0)], b1=self.vf[i] / A)
        for k in range(N):
            for i in range(3):
                ent = [(inu + 3 * (k + 1) + i, 1.0), (inu + 3 * k + i, -1.0)]
                if lin:
                    ent += [(iw + 3 * k + i, -0.5 / N), (iw + 3 * (k + 1) + i, -0.5 / N)]
                else:
                    ent += [(iw + 3 * k + i, -1.0 / N)]
                bld.add(ent, b0=gam[i] / N)
        # Position: sum_k [nu_k / N + (thrust part) / N^2] = (rf - r0)/(A T^2) - gamma / (2N).
        if lin:  # sum_k (w_k/3 + w_{k+1}/6): weight 1/3 on w_0, 1/6 on w_N, 1/2 on the others
            wcoef = np.full(N + 1, 0.5 / N**2)
            wcoef[0] = 1.0 / (3 * N**2)
            wcoef[-1] = 1.0 / (6 * N**2)
        else:
            wcoef = np.full(N, 0.5 / N**2)
        for i in range(3):
            ent = [(inu + 3 * k + i, 1.0 / N) for k in range(N)]
            ent += [(iw + 3 * k + i, float(wcoef[k])) for k in range(nw)]
            bld.add(ent, b0=-gam[i] / (2 * N), b2=(self.rf[i] - self.r0[i]) / A)
        if lim.hover_ends:
            for k in (0, N):
                for i in range(3):
                    bld.add([(iw + 3 * k + i, 1.0)], b0=-gam[i])
        vpts = self._velocity_points(iw, inu, gam)
        pinned = lim.up is not None and lim.max_climb == 0.0 and lim.max_descent == 0.0
        if pinned:
            e = lim.up
            for comps, cst in vpts:
                bld.add([(col, e[i] * cf) for i in range(3) for col, cf in comps[i]], b0=-float(e @ cst))
        bld.close(clarabel.ZeroConeT)

        # Non-negative cone: s = b - A x >= 0.
        if lim.up is not None and not pinned:
            e = lim.up
            for lim_val, sgn in ((lim.max_climb, 1.0), (lim.max_descent, -1.0)):
                if lim_val is None:
                    continue
                # s = t lim/(A T) - sgn e.(L x + c) >= 0
                for comps, cst in vpts:
                    ent = [(col, sgn * e[i] * cf) for i in range(3) for col, cf in comps[i]]
                    bld.add(ent, b0=-sgn * float(e @ cst), t=(-lim_val / A, -1))
        if lim.max_tilt is not None and lim.max_tilt == 90.0:
            e = lim.up
            for k in range(nw):  # s = e.w_k + t - 1 >= 0
                bld.add([(iw + 3 * k + i, -e[i]) for i in range(3)], b0=-1.0, t=(-1.0, 0))
        bld.close(clarabel.NonnegativeConeT)

        # Second-order cones.
        def soc(head: tuple[list, float, tuple[float, int] | None], tail: list[tuple[list, float]]) -> None:
            bld.add(head[0], b0=head[1], t=head[2])
            for ent, b0 in tail:
                bld.add(ent, b0=b0)
            bld.cones.append(clarabel.SecondOrderConeT(1 + len(tail)))

        for k in range(nw):  # (t, w_k): |w_k| <= t
            soc(([], 0.0, (-1.0, 0)), [([(iw + 3 * k + i, -1.0)], 0.0) for i in range(3)])
        if lim.max_tilt is not None and lim.max_tilt < 90.0:
            th = math.radians(lim.max_tilt)
            st, ct = math.sin(th), math.cos(th)
            e, P = lim.up, lim.perp
            for k in range(nw):  # (sin th e.w + t - 1, cos th P w)
                head = ([(iw + 3 * k + i, -st * e[i]) for i in range(3)], -1.0, (-1.0, 0))
                tail = [([(iw + 3 * k + i, -ct * P[j, i]) for i in range(3)], 0.0) for j in range(2)]
                soc(head, tail)
        if lim.max_speed is not None:
            for comps, cst in vpts:  # (t V/(A T), L x + c)
                tail = [([(col, -cf) for col, cf in comps[i]], float(cst[i])) for i in range(3)]
                soc(([], 0.0, (-lim.max_speed / A, -1)), tail)
        if lim.max_thrust_rate is not None:
            for k in range(N):  # (t J T/(A N), w_{k+1} - w_k)
                tail = [([(iw + 3 * (k + 1) + i, -1.0), (iw + 3 * k + i, 1.0)], 0.0) for i in range(3)]
                soc(([], 0.0, (-lim.max_thrust_rate / (A * N), 1)), tail)

        Amat = sp.coo_matrix((bld.vals, (bld.rows, bld.cols)), shape=(bld.n, nvar)).tocsc()
        Amat.sort_indices()
        self.Amat = Amat
        col0 = slice(Amat.indptr[0], Amat.indptr[1])
        rows0 = Amat.indices[col0]
        tcoef = np.asarray(bld.tcoef)
        tpow = np.asarray(bld.tpow)
        self._col0, self._t_base, self._t_pow = col0, tcoef[rows0], tpow[rows0]
        self._tcoef_rows, self._tpow_rows = tcoef, tpow
        bb = np.asarray(bld.b)
        self._b0, self._b1, self._b2 = bb[:, 0], bb[:, 1], bb[:, 2]
        self.cones = bld.cones
        self.nvar, self.iw, self.nw = nvar, iw, nw

    def matrices(self, T: float) -> tuple[sp.csc_matrix, np.ndarray]:
        """``(A(T), b(T))``."""
        Amat = self.Amat.copy()
        Amat.data[self._col0] = self._t_base * T ** self._t_pow.astype(float)
        return Amat, self._b0 + self._b1 / T + self._b2 / (T * T)

    def propagate(self, thrust: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact node states ``(r_k, v_k)``, k = 0..N, of a thrust history (closed-form polynomials)."""
        return _propagate(thrust, self.lim.linear, self.r0, self.v0, self.lim.gravity, T)

    def peak_of(self, thrust: np.ndarray, T: float) -> tuple[float, float]:
        """``(m, residual)``: the least ``t`` for which the relaxed limits hold on the exactly
        integrated trajectory of ``thrust``, and its end-state mismatch (nondimensional; a violation
        of a hard zero climb/descent limit counts into it)."""
        lim, N = self.lim, self.N
        A = lim.accel_max
        r, v = self.propagate(thrust, T)
        resid = max(
            float(np.abs(v[-1] - self.vf).max()) / (A * T),
            float(np.abs(r[-1] - self.rf).max()) / (A * T * T),
        )
        w = thrust / A
        ratios = [float(np.linalg.norm(w, axis=1).max())]
        if lim.max_tilt is not None:
            th = math.radians(lim.max_tilt)
            we = w @ lim.up
            wp = np.linalg.norm(w - np.outer(we, lim.up), axis=1)
            ratios.append(float((1.0 + math.cos(th) * wp - math.sin(th) * we).max()))
        vp = velocity_check_points(thrust, v, lim.linear, lim.gravity, T, lim.hover_ends)
        if vp.shape[0]:
            if lim.max_speed is not None:
                ratios.append(float(np.linalg.norm(vp, axis=1).max()) / lim.max_speed)
            if lim.up is not None:
                ve = vp @ lim.up
                for lim_val, sgn in ((lim.max_climb, 1.0), (lim.max_descent, -1.0)):
                    if lim_val is None:
                        continue
                    if lim_val == 0.0:
                        resid = max(resid, float((sgn * ve).max()) / (A * T))
                    else:
                        ratios.append(float((sgn * ve).max()) / lim_val)
        if lim.max_thrust_rate is not None:
            dw = np.linalg.norm(np.diff(thrust, axis=0), axis=1)
            ratios.append(float(dw.max()) / (lim.max_thrust_rate * T / N))
        return max(ratios), resid

    def solve(self, T: float) -> _Solve:
        """``m_N(T)`` (recomputed on the exactly integrated control), with its control and duals."""
        if not (T > 0.0 and math.isfinite(T)):
            raise ValueError(f"T must be positive and finite, got {T}")
        self.n_solves += 1
        Amat, b = self.matrices(T)
        if self._solver is None:
            P = sp.csc_matrix((self.nvar, self.nvar))
            q = np.zeros(self.nvar)
            q[0] = 1.0
            self._solver = clarabel.DefaultSolver(P, q, Amat, b, self.cones, _settings())
        else:
            # Same sparsity, new values: clarabel keeps its symbolic set-up (no warm start, so each
            # solve is independent of the previous one).
            self._solver.update(A=Amat, b=b)
        sol = self._solver.solve()
        S = clarabel.SolverStatus
        if sol.status in (S.PrimalInfeasible, S.AlmostPrimalInfeasible):
            return _Solve(math.inf, None, math.nan, str(sol.status), None)
        if sol.status not in (S.Solved, S.AlmostSolved):
            raise RuntimeError(f"clarabel: status {sol.status} at T={T!r} (N={self.N})")
        x = np.asarray(sol.x)
        z = np.asarray(sol.z)
        thrust = x[self.iw : self.iw + 3 * self.nw].reshape(self.nw, 3) * self.lim.accel_max
        if self.lim.hover_ends:  # the equality rows make these -g up to ~1e-13; make them exact
            thrust[0] = thrust[-1] = -self.lim.gravity
        peak, resid = self.peak_of(thrust, T)
        dual = -float(b @ z)  # dual objective of min q.x s.t. A x + s = b, s in K
        if resid > _RESID_MAX or abs(peak - dual) > _GAP_MAX * max(1.0, peak):
            raise RuntimeError(
                f"clarabel's answer fails the independent check at T={T!r} (status {sol.status}): "
                f"end-state residual {resid:.3g}, peak {peak:.12g} vs dual {dual:.12g}"
            )
        return _Solve(peak, thrust, resid, str(sol.status), z, (peak - dual) / max(1.0, peak))

    def _dual_polys(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(T^2 phi(T), T^2 (psi(T) - phi(T)))`` as cubics in T (see ``certified_next``)."""
        c = {p: float(np.sum((self._tcoef_rows * z)[self._tpow_rows == p])) for p in (-1, 0, 1)}
        # T^2 phi(T) = -(c1 T^3 + c0 T^2 + c_-1 T); T^2 psi(T) = -(Z0 T^2 + Z1 T + Z2).
        Z0, Z1, Z2 = float(self._b0 @ z), float(self._b1 @ z), float(self._b2 @ z)
        phi = np.array([-c[1], -c[0], -c[-1], 0.0])
        diff = np.array([c[1], c[0] - Z0, c[-1] - Z1, -Z2])
        return phi, diff

    def dual_lower_bound(self, z: np.ndarray, T: float) -> float:
        """The lower bound ``psi(T) / phi(T)`` on ``m_N(T)`` given by duals ``z`` from a solve at another
        horizon (``-inf`` where ``phi(T) <= 0``, i.e. where those duals say nothing)."""
        phi, diff = self._dual_polys(z)
        p = float(np.polyval(phi, T))
        return (float(np.polyval(diff, T)) + p) / p if p > 0.0 else -math.inf

    def certified_next(self, T: float, z: np.ndarray) -> float:
        """The next horizon after ``T`` at which ``m_N`` may be ``<= 1``, certified by the duals ``z``
        of the solve at T (``inf``: ``m_N > 1`` for every later T).

        Weak duality: for ``z`` in the dual cone with ``A(T')^T z = -q`` (q = e_0), ``-b(T').z`` is a
        lower bound on ``m_N(T')``. Only column 0 of A depends on T, so ``lam z`` with
        ``lam = 1 / phi(T')``, ``phi(T') = -sum_r A_r0(T') z_r`` (= 1 at T), is dual feasible at every
        T' where ``phi(T') > 0``, and there ``m_N(T') >= psi(T') / phi(T')`` with
        ``psi(T') = -b(T').z``. Both are Laurent polynomials in T' (powers -2..1), so ``T'^2 phi`` and
        ``T'^2 (psi - phi)`` are cubics; ``m_N > 1`` holds on ``(T, T_next)`` where ``T_next`` is the
        first root after T of either. The bound touches ``m_N`` at T (up to the duality gap), so this
        is a Newton-like step from below.
        """
        phi, diff = self._dual_polys(z)
        if np.polyval(phi, T) <= 0.0 or np.polyval(diff, T) <= 0.0:
            return T  # no margin at T itself (m_N - 1 within the duality gap): no step
        later = [r for p in (phi, diff) for r in _positive_roots(p) if r >= T * (1.0 - 1e-12)]
        if later:
            return max(T, min(later))

        # No root after T: if both polynomials stay positive as T -> inf, m_N > 1 for every later T.
        def lead(p: np.ndarray) -> float:
            nz = np.flatnonzero(p)
            return float(p[nz[0]]) if nz.size else 0.0

        return math.inf if lead(phi) > 0.0 and lead(diff) > 0.0 else T


def _propagate(
    thrust: np.ndarray, linear: bool, r0: np.ndarray, v0: np.ndarray, g: np.ndarray, T: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact node states of piecewise-constant (``thrust`` (N, 3)) or piecewise-linear (``(N+1, 3)``)
    thrust, by the closed-form integrals on each piece."""
    N = thrust.shape[0] - 1 if linear else thrust.shape[0]
    h = T / N
    if linear:
        u0, u1 = thrust[:-1], thrust[1:]
        dv = h * (0.5 * (u0 + u1) + g)
        dr_u = h * h * (u0 / 3.0 + u1 / 6.0 + 0.5 * g)
    else:
        dv = h * (thrust + g)
        dr_u = 0.5 * h * h * (thrust + g)
    v = np.vstack([v0, v0 + np.cumsum(dv, axis=0)])
    r = np.vstack([r0, r0 + np.cumsum(h * v[:-1] + dr_u, axis=0)])
    return r, v


def velocity_check_points(
    thrust: np.ndarray, v_nodes: np.ndarray, linear: bool, g: np.ndarray, T: float, hover_ends: bool
) -> np.ndarray:
    """The velocities on which the SOCP imposes the velocity limits: the interior nodes and, for
    piecewise-linear thrust, the Bezier control points P1 of every piece (except the first and last
    with ``hover_ends``, where P1 equals the boundary velocity). Their convex hull (with the boundary
    velocities) contains the whole velocity curve."""
    pts = [v_nodes[1:-1]]
    if linear:
        N = thrust.shape[0] - 1
        h = T / N
        p1 = v_nodes[:-1] + 0.5 * h * (thrust[:-1] + g)
        if hover_ends:
            p1 = p1[1:-1]
        pts.append(p1)
    return np.vstack(pts)


# --------------------------------------------------------------------------------------------
# Public: m_N(T), necessary windows, the minimum time
# --------------------------------------------------------------------------------------------


def least_peak_limited_control(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    T: float,
    *,
    accel_max: float,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    max_speed: float | None = None,
    max_climb: float | None = None,
    max_descent: float | None = None,
    max_tilt: float | None = None,
    max_thrust_rate: float | None = None,
    hover_ends: bool = False,
    N: int = 300,
) -> tuple[float, np.ndarray | None]:
    """``(m_N(T), thrust)``: the least common relaxation factor of all limits (see the module
    docstring) and the optimal control in m/s^2 (``(N, 3)`` pieces, or ``(N+1, 3)`` nodes for
    piecewise-linear thrust). ``m_N(T) <= 1`` exactly when the limits can be met at time T by such a
    control; ``inf`` (and ``None``) when even the relaxed problem is infeasible (zero climb/descent)."""
    lim = _make_limits(
        accel_max, gravity, max_speed, max_climb, max_descent, max_tilt, max_thrust_rate, hover_ends
    )
    prob = _Problem(_vec3(r0, "r0"), _vec3(v0, "v0"), _vec3(rf, "rf"), _vec3(vf, "vf"), lim, int(N))
    s = prob.solve(float(T))
    return s.peak, s.thrust


def least_peak_limited(
    r0: ArrayLike, v0: ArrayLike, rf: ArrayLike, vf: ArrayLike, T: float, **kw: object
) -> float:
    """``m_N(T)`` only; keyword arguments as ``least_peak_limited_control``."""
    return least_peak_limited_control(r0, v0, rf, vf, T, **kw)[0]


def _positive_roots(coeffs: Sequence[float]) -> list[float]:
    c = np.trim_zeros(np.asarray(coeffs, dtype=float), "f")
    if c.size <= 1:
        return []
    out = []
    for z in np.roots(c):
        # Near-real pairs (a polynomial that just touches zero) count as real: a spurious root
        # only splits an interval in two.
        if abs(z.imag) <= 1e-6 * max(abs(z), 1e-300) and z.real > 0:
            out.append(float(z.real))
    return out


def _sq(polys: Sequence[np.ndarray]) -> np.ndarray:
    """Sum of squares of polynomials (numpy coefficient order), as one polynomial."""
    out = np.zeros(1)
    for p in polys:
        out = np.polyadd(out, np.convolve(p, p))
    return out


def necessary_windows_limited(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    *,
    accel_max: float,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    max_speed: float | None = None,
    max_climb: float | None = None,
    max_descent: float | None = None,
    max_tilt: float | None = None,
    max_thrust_rate: float | None = None,
    hover_ends: bool = False,
) -> list[tuple[float, float]]:
    """Intervals of ``T > 0`` outside which no control whatsoever (continuous) meets the limits.

    A relaxation: each condition below is necessary, each is a polynomial ``p(T) >= 0``, and the
    intervals are where all hold (from the polynomials' positive roots). With ``dv(T) = vf - v0 - g T``
    and ``dr(T) = rf - r0 - v0 T - g T^2/2`` (what the thrust must supply, ``int u`` and
    ``int (T-t) u``):

    - ball: ``|dv| <= A T`` and ``|dr| <= A T^2 / 2``;
    - speed: ``|rf - r0| <= V T``; climb/descent: ``(rf - r0).e <= c T``, ``-(rf - r0).e <= d T``;
    - tilt (``u.e >= 0`` and ``|u_perp| <= A sin(theta)`` for u in the cone): ``dv.e >= 0``,
      ``dr.e >= 0``, ``|dv_perp| <= A sin(theta) T``, ``|dr_perp| <= A sin(theta) T^2 / 2``.

    The thrust-rate limit and ``hover_ends`` add nothing here. An empty list means unreachable.
    """
    lim = _make_limits(
        accel_max, gravity, max_speed, max_climb, max_descent, max_tilt, max_thrust_rate, hover_ends
    )
    r0a, v0a, rfa, vfa = _vec3(r0, "r0"), _vec3(v0, "v0"), _vec3(rf, "rf"), _vec3(vf, "vf")
    A, g = lim.accel_max, lim.gravity
    D, dV = rfa - r0a, vfa - v0a
    dv_p = [np.array([-g[i], dV[i]]) for i in range(3)]  # coefficients in T, highest first
    dr_p = [np.array([-0.5 * g[i], -v0a[i], D[i]]) for i in range(3)]
    conds: list[np.ndarray] = [
        np.polysub(np.array([A * A, 0.0, 0.0]), _sq(dv_p)),
        np.polysub(np.array([0.25 * A * A, 0.0, 0.0, 0.0, 0.0]), _sq(dr_p)),
    ]
    if lim.max_speed is not None:
        conds.append(np.array([lim.max_speed, -float(np.linalg.norm(D))]))
    if lim.up is not None:
        e = lim.up
        if lim.max_climb is not None:
            conds.append(np.array([lim.max_climb, -float(D @ e)]))
        if lim.max_descent is not None:
            conds.append(np.array([lim.max_descent, float(D @ e)]))
        if lim.max_tilt is not None:
            gn = float(np.linalg.norm(g))
            conds.append(np.array([gn, float(dV @ e)]))  # dv.e = dV.e + |g| T >= 0
            conds.append(np.array([0.5 * gn, -float(v0a @ e), float(D @ e)]))  # dr.e >= 0
            if lim.max_tilt < 90.0:
                sa = A * math.sin(math.radians(lim.max_tilt))
                P = lim.perp
                dvp = [np.array([float(P[j] @ dV)]) for j in range(2)]
                drp = [np.array([-float(P[j] @ v0a), float(P[j] @ D)]) for j in range(2)]
                conds.append(np.polysub(np.array([sa * sa, 0.0, 0.0]), _sq(dvp)))
                conds.append(np.polysub(np.array([0.25 * sa * sa, 0.0, 0.0, 0.0, 0.0]), _sq(drp)))
    pts = sorted({0.0, *(r for c in conds for r in _positive_roots(c))})
    ends = pts + [math.inf]
    windows: list[tuple[float, float]] = []
    for lo, hi in zip(ends[:-1], ends[1:], strict=True):
        mid = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * lo + 1.0
        if all(np.polyval(c, mid) >= 0.0 for c in conds):
            if windows and windows[-1][1] == lo:
                windows[-1] = (windows[-1][0], hi)
            else:
                windows.append((lo, hi))
    return windows


def lower_bound_limited(r0: ArrayLike, v0: ArrayLike, rf: ArrayLike, vf: ArrayLike, **kw: object) -> float:
    """A lower bound on the continuous minimum time: the left end of the first necessary window
    (``necessary_windows_limited``, same keywords); ``inf`` if there is none."""
    w = necessary_windows_limited(r0, v0, rf, vf, **kw)
    return w[0][0] if w else math.inf


@dataclass
class LimitedReference:
    """Result of ``min_time_limited``.

    ``T``: the first T found with ``m_N(T) <= 1`` (an upper bound on the continuous minimum time).
    ``kind``: ``"constant"`` (``thrust`` is ``(N, 3)``, piece k on ``[times[k], times[k+1])``) or
    ``"linear"`` (``thrust`` is ``(N+1, 3)``, the values at ``times``, linear in between).
    ``peak``: ``m_N(T) <= 1``. ``bracket``: ``(T_infeasible, T)``, the last scanned or bisected T with
    ``m_N > 1`` (``None`` when the first point tried was feasible) and T itself. ``lower_bound``: the
    necessary-window bound the scan started from. ``residual``: end-state mismatch of the exactly
    integrated control (nondimensional). ``n_solves``: SOCP solves used. ``certified``: every T
    skipped below the result was proved infeasible (necessary windows or duals), apart from the
    stall steps within solver noise of ``m_N = 1``. ``states()`` and ``sample(t)`` integrate the
    control exactly (closed-form polynomials), ``thrust_at(t)`` evaluates it.
    """

    T: float
    N: int
    kind: str
    times: np.ndarray
    thrust: np.ndarray
    peak: float
    r0: np.ndarray
    v0: np.ndarray
    rf: np.ndarray
    vf: np.ndarray
    gravity: np.ndarray
    limits: dict[str, object]
    bracket: tuple[float | None, float]
    lower_bound: float
    residual: float
    n_solves: int
    certified: bool

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact ``(r, v)`` at ``times`` (closed-form integration of the control)."""
        return _propagate(self.thrust, self.kind == "linear", self.r0, self.v0, self.gravity, self.T)

    def _piece(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        if np.any(ts < 0.0) or np.any(ts > self.T):
            raise ValueError(f"t must lie in [0, {self.T}]")
        h = self.T / self.N
        k = np.minimum((ts / h).astype(int), self.N - 1)
        return k, ts - k * h

    def thrust_at(self, t: ArrayLike) -> np.ndarray:
        """Thrust (m/s^2) at times ``t``; shape ``(len(t), 3)`` (``(3,)`` for a scalar)."""
        k, tau = self._piece(t)
        if self.kind == "linear":
            h = self.T / self.N
            s = (tau / h)[:, None]
            u = (1.0 - s) * self.thrust[k] + s * self.thrust[k + 1]
            ts = np.atleast_1d(np.asarray(t, dtype=float))
            u[ts >= self.T] = self.thrust[-1]  # the last node exactly (s = 1 up to rounding there)
        else:
            u = self.thrust[k]
        return u[0] if np.ndim(t) == 0 else u

    def sample(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Exact ``(r(t), v(t))`` (closed form on the piece containing each t)."""
        k, tau = self._piece(t)
        r_n, v_n = self.states()
        tau_ = tau[:, None]
        g = self.gravity
        if self.kind == "linear":
            h = self.T / self.N
            u0 = self.thrust[k]
            slope = (self.thrust[k + 1] - u0) / h
            v = v_n[k] + tau_ * (u0 + g) + 0.5 * tau_**2 * slope
            r = r_n[k] + tau_ * v_n[k] + 0.5 * tau_**2 * (u0 + g) + tau_**3 * slope / 6.0
        else:
            u0 = self.thrust[k]
            v = v_n[k] + tau_ * (u0 + g)
            r = r_n[k] + tau_ * v_n[k] + 0.5 * tau_**2 * (u0 + g)
        if np.ndim(t) == 0:
            return r[0], v[0]
        return r, v


def min_time_limited(
    r0: ArrayLike,
    v0: ArrayLike,
    rf: ArrayLike,
    vf: ArrayLike,
    *,
    accel_max: float,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    max_speed: float | None = None,
    max_climb: float | None = None,
    max_descent: float | None = None,
    max_tilt: float | None = None,
    max_thrust_rate: float | None = None,
    hover_ends: bool = False,
    N: int = 300,
    t_lo: float | None = None,
    t_hi: float | None = None,
    scan_step: float = 1e-2,
    rel_tol: float = 1e-9,
    max_iter: int = 2000,
) -> LimitedReference:
    """The first ``T`` with ``m_N(T) <= 1`` for the limited problem (see the module docstring).

    ``t_lo``: where the scan starts (the caller vouches that nothing below is feasible); default the
    necessary-window lower bound. ``t_hi``: give up (``RuntimeError``) past it; default 100 times the
    larger of that bound and the move's natural time ``sqrt(|rf - r0|/A) + |vf - v0|/A``.
    ``scan_step``: relative step of the (uncertified) scan used only where even the relaxed SOCP is
    infeasible, so that no duals are available (hard zero climb/descent limits).
    ``rel_tol``: relative width of the final bisection bracket. ``max_iter``: SOCP solves allowed.
    ``N``: number of equal pieces (at least 2).

    Raises ``ValueError`` on bad input (including boundary velocities that violate a velocity limit,
    or a ``t_lo`` that is already feasible), ``RuntimeError`` if unreachable (no necessary window, or
    nothing found up to ``t_hi``) or if a solve fails its independent check.
    """
    lim = _make_limits(
        accel_max, gravity, max_speed, max_climb, max_descent, max_tilt, max_thrust_rate, hover_ends
    )
    r0a, v0a, rfa, vfa = _vec3(r0, "r0"), _vec3(v0, "v0"), _vec3(rf, "rf"), _vec3(vf, "vf")
    if not (0.0 < scan_step < 1.0 and 0.0 < rel_tol < scan_step):
        raise ValueError(f"need 0 < rel_tol < scan_step < 1, got {rel_tol}, {scan_step}")
    prob = _Problem(r0a, v0a, rfa, vfa, lim, int(N))
    if np.array_equal(r0a, rfa) and np.array_equal(v0a, vfa):
        raise ValueError("start equals goal: the minimum time is 0")
    windows = necessary_windows_limited(r0a, v0a, rfa, vfa, **lim.as_dict())
    if t_lo is not None:
        if not (t_lo > 0.0 and math.isfinite(t_lo)):
            raise ValueError(f"t_lo must be positive and finite, got {t_lo}")
        windows = [(max(lo, t_lo), hi) for lo, hi in windows if hi > t_lo]
    if not windows:
        raise RuntimeError("goal unreachable: the necessary conditions never hold together")
    lower = windows[0][0]
    if t_hi is None:
        t_nat = (
            math.sqrt(float(np.linalg.norm(rfa - r0a)) / lim.accel_max)
            + float(np.linalg.norm(vfa - v0a)) / lim.accel_max
        )
        t_hi = 100.0 * max(lower, t_nat)

    best: dict[float, _Solve] = {}

    def solve(T: float) -> _Solve:
        if T not in best:
            best[T] = prob.solve(T)
        return best[T]

    # Scan. ``t_bad``: the last T tried with m_N > 1 (None: nothing tried since a certified lower
    # bound, below which every T is infeasible). ``certified``: no uncertified step taken (other
    # than the stall steps, where m_N - 1 is at the solver's accuracy anyway).
    T = lower if t_lo is not None and lower == t_lo else lower * (1.0 - _WIDEN)
    t_bad: float | None = None
    certified = True
    stall = 0.5 * rel_tol
    wi = 0
    for _ in range(max_iter):
        while wi < len(windows) and T > windows[wi][1] * (1.0 + _WIDEN):
            wi += 1
        if wi == len(windows):
            raise RuntimeError(f"goal unreachable: beyond every necessary window {windows}")
        lo_w = windows[wi][0] * (1.0 - _WIDEN)
        if T < lo_w:  # a certified gap: jump to the next window's (widened) start
            T, t_bad = lo_w, None
        if T > t_hi:
            raise RuntimeError(f"no feasible T found up to t_hi = {t_hi:.6g} s")
        s = solve(T)
        if s.peak <= 1.0:
            break
        t_bad = T
        if s.z is None:  # even the relaxed SOCP is infeasible (zero climb/descent): no duals
            T *= 1.0 + scan_step
            certified = False
            continue
        nxt = prob.certified_next(T, s.z)
        if math.isinf(nxt):
            raise RuntimeError(f"goal unreachable: the duals at T={T:.9g} s show m_N > 1 for every later T")
        if nxt > T * (1.0 + 0.5 * rel_tol):
            T = nxt
            stall = 0.5 * rel_tol
            continue
        # Stalled: m_N - 1 is at the solver's accuracy. Step up by a growing amount (capped, so a
        # stretch where m_N stays within noise of 1 is crossed in small steps).
        T *= 1.0 + stall
        stall = min(2.0 * stall, 1e3 * rel_tol)
    else:
        raise RuntimeError(f"min_time_limited did not converge in {max_iter} solves")
    if t_bad is None and t_lo is not None and T == t_lo:
        raise ValueError(f"t_lo = {t_lo} is already feasible: give a smaller t_lo")
    # Bisect (t_bad, T].
    if t_bad is not None:
        while T - t_bad > rel_tol * T:
            mid = 0.5 * (t_bad + T)
            if solve(mid).peak <= 1.0:
                T = mid
            else:
                t_bad = mid
    s = solve(T)
    assert s.thrust is not None
    return LimitedReference(
        T=T,
        N=prob.N,
        kind="linear" if lim.linear else "constant",
        times=np.linspace(0.0, T, prob.N + 1),
        thrust=s.thrust,
        peak=s.peak,
        r0=r0a,
        v0=v0a,
        rf=rfa,
        vf=vfa,
        gravity=lim.gravity.copy(),
        limits=lim.as_dict(),
        bracket=(t_bad, T),
        lower_bound=lower,
        residual=s.residual,
        n_solves=prob.n_solves,
        certified=certified,
    )


# --------------------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------------------


def accelerate_cruise_brake_time(
    distance: float,
    *,
    accel: float,
    max_speed: float,
    v0: float = 0.0,
    vf: float = 0.0,
    brake: float | None = None,
) -> float:
    """Minimum time of a straight 1D move with ``-brake <= x'' <= accel`` and ``|x'| <= max_speed``.

    From ``x = 0`` at speed ``v0`` to ``x = distance`` at speed ``vf`` (``0 <= v0, vf <= max_speed``);
    ``brake`` defaults to ``accel``. The time is ``int dx / v(x)`` along a forward motion, and at every
    x the speed cannot exceed ``min(sqrt(v0^2 + 2 accel x), max_speed, sqrt(vf^2 + 2 brake (D - x)))``
    (reachable from the start; within the limit; able to stop down to vf by the goal). That pointwise
    bound is itself a feasible profile (accelerate fully, cruise at the limit, brake fully), hence
    optimal. With peak speed ``vp^2 = (2 D + v0^2/accel + vf^2/brake) / (1/accel + 1/brake)``:

    - ``vp <= V`` (triangular): ``T = (vp - v0)/accel + (vp - vf)/brake``;
    - otherwise: ``T = (V - v0)/accel + (V - vf)/brake + L / V`` with the cruise length
      ``L = D - (V^2 - v0^2)/(2 accel) - (V^2 - vf^2)/(2 brake)``.

    Requires ``distance >= |vf^2 - v0^2| / (2 accel or brake)`` (otherwise the end speed cannot be
    reached without overshooting or backing up, which is not this regime): ``ValueError``.

    Mapping the 3D problem to this one. For a HORIZONTAL move along a unit vector n (rf - r0 = D n,
    v0 and vf along n) in gravity g with ``|u| <= A``: holding altitude (``max_climb = max_descent = 0``)
    forces ``u.e = |g|`` at all times, so the usable horizontal acceleration is
    ``accel = brake = sqrt(A^2 - |g|^2)`` in both directions, and with no tilt limit the 3D minimum
    time equals this 1D one exactly. Without the altitude constraint the vehicle may trade height, so
    this is only an upper bound, and ``accel = brake = A`` (the most the horizontal acceleration can
    ever be) gives a lower bound. Without gravity, ``accel = brake = A`` is exact.
    """
    D = float(distance)
    a = float(accel)
    b = a if brake is None else float(brake)
    V = float(max_speed)
    if not (a > 0 and b > 0 and V > 0 and D >= 0):
        raise ValueError("need accel > 0, brake > 0, max_speed > 0 and distance >= 0")
    if not (0.0 <= v0 <= V and 0.0 <= vf <= V):
        raise ValueError(f"need 0 <= v0, vf <= max_speed, got v0={v0}, vf={vf}")
    # Slack of 1e-12 relative: a distance that is exactly the acceleration distance is admissible.
    if vf > v0 and (vf * vf - v0 * v0) / (2 * a) > D * (1 + 1e-12):
        raise ValueError("distance too short to speed up from v0 to vf")
    if v0 > vf and (v0 * v0 - vf * vf) / (2 * b) > D * (1 + 1e-12):
        raise ValueError("distance too short to slow down from v0 to vf")
    vp2 = (2.0 * D + v0 * v0 / a + vf * vf / b) / (1.0 / a + 1.0 / b)
    vp = math.sqrt(max(vp2, max(v0, vf) ** 2))
    if vp <= V:
        return (vp - v0) / a + (vp - vf) / b
    cruise = D - (V * V - v0 * v0) / (2 * a) - (V * V - vf * vf) / (2 * b)
    return (V - v0) / a + (V - vf) / b + cruise / V


def vertical_cruise_time(
    rise: float,
    *,
    accel_max: float,
    g: float = 9.81,
    max_speed: float | None = None,
    max_climb: float | None = None,
    max_descent: float | None = None,
) -> float:
    """Minimum time of a vertical rest-to-rest move of signed height ``rise`` (positive up).

    Projecting onto the vertical: ``z'' = u.e - |g|`` lies in ``[-A - g, A - g]`` and ``|z'|`` is at
    most ``min(V, c)`` going up (``min(V, d)`` going down). That 1D problem's optimum is achieved by a
    purely vertical thrust, so the 3D optimum equals it: going up, accelerate at ``A - g`` and brake at
    ``A + g``; going down the other way round (``accelerate_cruise_brake_time``). Needs ``A > g``.
    With no speed-type limit it is ``2 sqrt(|rise| A / (A^2 - g^2))``.
    """
    A, g = float(accel_max), float(g)
    if not (A > g >= 0.0):
        raise ValueError(f"need accel_max > g >= 0, got {A}, {g}")
    caps = [x for x in (max_speed, max_climb if rise >= 0 else max_descent) if x is not None]
    V = min(caps) if caps else math.inf
    a1, a2 = (A - g, A + g) if rise >= 0 else (A + g, A - g)
    if math.isinf(V):
        h = abs(rise)
        vp = math.sqrt(2.0 * h * a1 * a2 / (a1 + a2))
        return vp / a1 + vp / a2
    return accelerate_cruise_brake_time(abs(rise), accel=a1, brake=a2, max_speed=V)
