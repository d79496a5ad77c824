"""Minimum-snap baseline (Mellinger & Kumar 2011) to compare against tofly's minimum-time plans.

A minimum-snap trajectory is a piecewise polynomial of degree 7 per axis through the waypoints that
minimises ``∫ ‖d⁴r/dt⁴‖² dt`` for given segment times, starting and ending at rest (velocity,
acceleration and jerk zero). It is not time-optimal: :func:`allocate_times` spreads a fixed total time
over the segments as the paper does, and :func:`fit_to_thrust` then scales time uniformly so that the
thrust bound ``‖a − g‖ ≤ accel_max`` is met and touched.

The quadratic programme is solved exactly through its KKT system. The constraints are the positions at
both ends of every segment, continuity of velocity, acceleration and jerk at interior waypoints and rest
at both ends. Continuity of snap and of derivatives 5 and 6 is not imposed: it is an optimality
condition of the minimiser (the Euler–Lagrange equation of the snap integral), so the result is the
unique C⁶ piecewise-septic interpolant, and checking those derivatives checks the solve.

Each segment is stored in its normalised time ``τ = (t − t_i) / T_i ∈ [0, 1]``, so scaling time by
``s`` only multiplies the segment times: the coefficients do not change.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike
from scipy import sparse
from scipy.sparse import linalg as splinalg

from ._core import Sample
from ._validate import finite_array, finite_float, is_integer
from .defaults import GRAVITY
from .errors import InvalidInputError, SolverError
from .trajectory import sample_times

__all__ = [
    "MinSnapTrajectory",
    "TimeAllocation",
    "allocate_times",
    "fit_to_thrust",
    "min_snap_plan",
    "minimum_snap",
    "snap_cost",
]

DEGREE = 7
_NC = DEGREE + 1  # coefficients per segment and axis
_SAMPLES_PER_SEGMENT = 200


def _falling(k: int, r: int) -> float:
    """``k (k − 1) ... (k − r + 1)``, the factor that the r-th derivative puts on ``τ^k``."""
    return float(math.perm(k, r)) if k >= r else 0.0


# _FALL[r, k]: coefficient of τ^(k − r) in d^r/dτ^r of τ^k.
_FALL = np.array([[_falling(k, r) for k in range(_NC)] for r in range(_NC)])


def _snap_hessian() -> np.ndarray:
    """``H[j, k] = ∫₀¹ (d⁴τ^j/dτ⁴)(d⁴τ^k/dτ⁴) dτ``; a segment of duration T costs ``cᵀ H c / T⁷``."""
    h = np.zeros((_NC, _NC))
    for j in range(4, _NC):
        for k in range(4, _NC):
            h[j, k] = _FALL[4, j] * _FALL[4, k] / (j + k - 7)
    return h


_H = _snap_hessian()


# --------------------------------------------------------------------------------------------------
# Validation


def _waypoints(waypoints: ArrayLike) -> np.ndarray:
    w = finite_array(waypoints, "waypoints", (None, 3))
    if w.shape[0] < 2:
        raise InvalidInputError(f"need at least 2 waypoints, got {w.shape[0]}")
    return w


def _segment_times(segment_times: ArrayLike, n_segments: int) -> np.ndarray:
    t = finite_array(segment_times, "segment_times", (n_segments,))
    if np.any(t <= 0):
        raise InvalidInputError(f"segment_times must be positive, got min {t.min()!r}")
    return t


# --------------------------------------------------------------------------------------------------
# The trajectory


@dataclass(frozen=True)
class MinSnapTrajectory:
    """A piecewise degree-7 polynomial trajectory, one piece per segment between waypoints.

    Attributes
    ----------
    waypoints : np.ndarray
        (N, 3) positions passed at the segment boundaries.
    segment_durations : np.ndarray
        (N − 1,) durations of the segments (s).
    coefficients : np.ndarray
        (N − 1, 8, 3): ``coefficients[i, k, d]`` multiplies ``τ^k`` on axis ``d`` of segment ``i``, with
        ``τ = (t − t_i) / segment_durations[i]``.

    It satisfies :class:`tofly.trajectory.Flight`.
    gravity : np.ndarray
        (3,) gravity (m/s²) used by :meth:`sample` for ``thrust = acceleration − gravity``.
    """

    waypoints: np.ndarray
    segment_durations: np.ndarray
    coefficients: np.ndarray
    gravity: np.ndarray = field(default_factory=lambda: np.array(GRAVITY))

    @property
    def duration(self) -> float:
        """Total duration (s)."""
        return float(np.sum(self.segment_durations))

    @property
    def waypoint_times(self) -> np.ndarray:
        """(N,) times at which the waypoints are passed, from 0 to :attr:`duration`."""
        return np.concatenate(([0.0], np.cumsum(self.segment_durations)))

    @property
    def segment_times(self) -> np.ndarray:
        """Deprecated name of :attr:`segment_durations` (removed in the next release)."""
        warnings.warn(
            "MinSnapTrajectory.segment_times is now segment_durations", DeprecationWarning, stacklevel=2
        )
        return self.segment_durations

    @property
    def knot_times(self) -> np.ndarray:
        """Deprecated name of :attr:`waypoint_times` (removed in the next release)."""
        warnings.warn("MinSnapTrajectory.knot_times is now waypoint_times", DeprecationWarning, stacklevel=2)
        return self.waypoint_times

    @property
    def snap_cost(self) -> float:
        """``∫ ‖d⁴r/dt⁴‖² dt`` over the whole trajectory (m²/s⁷)."""
        per_axis = np.einsum("ijd,jk,ikd->i", self.coefficients, _H, self.coefficients)
        return float(np.sum(per_axis / self.segment_durations**7))

    def evaluate(self, times: ArrayLike, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative (0 to 7) at ``times``.

        Parameters
        ----------
        times : ArrayLike
            (K,) times in ``[0, duration]``, at most :data:`~tofly.defaults.MAX_SAMPLES`. A knot
            belongs to the segment that starts there (the last knot to the last segment).
        order : int
            0 for position, 1 velocity, 2 acceleration, 3 jerk, 4 snap, up to 7.

        Returns
        -------
        np.ndarray
            (K, 3) values.
        """
        if not is_integer(order) or not 0 <= order <= DEGREE:
            raise InvalidInputError(f"order must be an integer in [0, {DEGREE}], got {order!r}")
        t = sample_times(times, self.duration)
        knots = self.waypoint_times
        seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(self.segment_durations) - 1)
        dt = self.segment_durations[seg]
        tau = np.clip((t - knots[seg]) / dt, 0.0, 1.0)
        powers = tau[:, None] ** np.maximum(np.arange(_NC) - order, 0)[None, :]
        basis = _FALL[order][None, :] * powers  # (K, 8)
        values = np.einsum("kj,kjd->kd", basis, self.coefficients[seg])
        return values / dt[:, None] ** order

    def sample(self, times: ArrayLike) -> Sample:
        """Position, velocity, acceleration and thrust ``acceleration − gravity`` at ``times``.

        Parameters
        ----------
        times : ArrayLike
            (K,) times in ``[0, duration]``.

        Returns
        -------
        tofly.Sample
            All arrays float64, the vectors (K, 3).
        """
        t = sample_times(times, self.duration)
        p = self.evaluate(t, 0)
        v = self.evaluate(t, 1)
        a = self.evaluate(t, 2)
        thrust = a - self.gravity[None, :]
        return Sample(
            time=t,
            position=np.ascontiguousarray(p),
            velocity=np.ascontiguousarray(v),
            acceleration=np.ascontiguousarray(a),
            thrust=np.ascontiguousarray(thrust),
        )

    def time_scaled(self, factor: float) -> MinSnapTrajectory:
        """The same path flown with time stretched by ``factor`` (``t → factor · t``).

        Velocity scales by ``1 / factor``, acceleration by ``1 / factor²``, snap cost by ``factor⁻⁷``.
        """
        s = finite_float("factor", factor)
        if s <= 0:
            raise InvalidInputError(f"factor must be positive, got {factor!r}")
        return replace(self, segment_durations=self.segment_durations * s)


# --------------------------------------------------------------------------------------------------
# 1. The polynomial solve


def _kkt(w: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Solve the minimum-snap KKT system (sparse LU) in conditioned units.

    Returns ``(c, lam, scale, mean)``: the coefficients ``c`` (M·8, 3) for positions relative to the
    first waypoint in units of ``scale`` and time in units of the mean segment ``mean``, and the
    multipliers ``lam`` of the constraints (same units).
    """
    m = len(times)
    # Conditioning: time in units of the mean segment (the minimiser does not change when the cost and
    # constraint rows are rescaled), positions relative to the first waypoint in units of the extent.
    mean = float(np.mean(times))
    tn = times / mean
    origin = w[0]
    extent = float(np.max(np.abs(w - origin)))
    scale = extent if extent > 0 else 1.0
    wn = (w - origin) / scale
    nvar = _NC * m
    ri: list[int] = []
    ci: list[int] = []
    vals: list[float] = []
    rhs: list[np.ndarray] = []
    zero3 = np.zeros(3)

    def row(entries: list[tuple[int, float]], value: np.ndarray) -> None:
        k = len(rhs)
        for col, v in entries:
            ri.append(k)
            ci.append(col)
            vals.append(v)
        rhs.append(value)

    for i in range(m):
        row([(_NC * i, 1.0)], wn[i])  # p_i(0)
        row([(_NC * i + k, 1.0) for k in range(_NC)], wn[i + 1])  # p_i(1)
    for r in range(1, 4):
        row([(r, _FALL[r, r])], zero3)  # rest at the start
        row([(_NC * (m - 1) + k, _FALL[r, k]) for k in range(_NC)], zero3)  # rest at the end
        for i in range(m - 1):  # continuity of derivative r at the knot between segments i and i + 1
            entries = [(_NC * i + k, _FALL[r, k] / tn[i] ** r) for k in range(_NC)]
            entries.append((_NC * (i + 1) + r, -_FALL[r, r] / tn[i + 1] ** r))
            row(entries, zero3)
    ncon = len(rhs)
    # KKT matrix [[Q, Aᵀ], [A, 0]] with Q block-diagonal: 2 H / tn_i⁷ on segment i.
    qi, qj = np.meshgrid(np.arange(_NC), np.arange(_NC), indexing="ij")
    q_rows = [(_NC * i + qi).ravel() for i in range(m)]
    q_cols = [(_NC * i + qj).ravel() for i in range(m)]
    q_vals = [(2.0 * _H / tn[i] ** 7).ravel() for i in range(m)]
    a_r, a_c, a_v = np.array(ri), np.array(ci), np.array(vals)
    rows_all = np.concatenate([*q_rows, a_c, nvar + a_r])
    cols_all = np.concatenate([*q_cols, nvar + a_r, a_c])
    vals_all = np.concatenate([*q_vals, a_v, a_v])
    n_all = nvar + ncon
    kkt = sparse.csc_matrix((vals_all, (rows_all, cols_all)), shape=(n_all, n_all))
    full_rhs = np.zeros((n_all, 3))
    full_rhs[nvar:] = np.array(rhs)
    try:
        sol = splinalg.splu(kkt).solve(full_rhs)
    except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
        raise SolverError(f"minimum-snap KKT system is singular: {exc}") from None
    residual = float(np.max(np.abs(kkt @ sol - full_rhs)))
    if not np.all(np.isfinite(sol)) or residual > 1e-8 * max(1.0, float(np.max(np.abs(sol)))):
        raise SolverError(f"minimum-snap KKT solve is inaccurate (residual {residual:.3g})")
    return sol[:nvar], sol[nvar:], scale, mean


def _coefficients(w: np.ndarray, c: np.ndarray, scale: float) -> np.ndarray:
    m = len(c) // _NC
    coeffs = c.reshape(m, _NC, 3) * scale
    coeffs[:, 0, :] += w[0]
    return coeffs


def _solve_coefficients(w: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Normalised-time coefficients (M, 8, 3) of the minimum-snap interpolant; inputs already valid."""
    c, _, scale, _ = _kkt(w, times)
    return _coefficients(w, c, scale)


def _snap_cost_and_gradient(w: np.ndarray, times: np.ndarray) -> tuple[float, np.ndarray]:
    """The snap cost ``J(T)`` (m²/s⁷) and its gradient in the segment times, from one KKT solve.

    Envelope theorem on ``L = ½ cᵀ Q(T) c + λᵀ (A(T) c − b)``: ``∂J/∂T_i = ½ cᵀ ∂Q/∂T_i c + λᵀ ∂A/∂T_i c``
    at the minimiser, with ``Q`` (``2H/tn_i⁷`` on segment ``i``) and the continuity rows of ``A``
    (``1/tn^r`` factors) the only parts that depend on the times. In conditioned units the cost is
    ``J = scale² / mean⁷ · ½ cᵀ Q c``; the gradient returned is at fixed mean segment time (the total
    fixed), which is all the allocation needs: any part along ``(1, …, 1)`` is dropped.
    """
    m = len(times)
    c, lam, scale, mean = _kkt(w, times)
    tn = times / mean
    cs = c.reshape(m, _NC, 3)
    quad = np.einsum("ijd,jk,ikd->i", cs, _H, cs)  # cᵢᵀ H cᵢ summed over axes
    j_kkt = float(np.sum(quad / tn**7))
    grad = -7.0 * quad / tn**8
    # Constraint rows in the order _kkt builds them: 2m position rows, then for r = 1..3 the two rest
    # rows and the m − 1 continuity rows.
    k = 2 * m
    for r in range(1, 4):
        k += 2
        for i in range(m - 1):
            lr = lam[k]  # (3,)
            left = float(np.sum(lr * (_FALL[r] @ cs[i]))) * (-r / tn[i] ** (r + 1))
            right = float(np.sum(lr * cs[i + 1, r])) * (_FALL[r, r] * r / tn[i + 1] ** (r + 1))
            grad[i] += left
            grad[i + 1] += right
            k += 1
    factor = scale**2 / mean**7
    return j_kkt * factor, grad * factor / mean


def minimum_snap(
    waypoints: ArrayLike,
    segment_times: ArrayLike,
    *,
    gravity: ArrayLike = GRAVITY,
) -> MinSnapTrajectory:
    """The minimum-snap trajectory through ``waypoints`` with the given segment durations.

    Parameters
    ----------
    waypoints : ArrayLike
        (N, 3) positions, N ≥ 2 (m).
    segment_times : ArrayLike
        (N − 1,) positive segment durations (s).
    gravity : ArrayLike
        (3,) gravity (m/s²) stored for :meth:`MinSnapTrajectory.sample`.

    Returns
    -------
    MinSnapTrajectory
        Degree-7 pieces per axis passing every waypoint, C⁶ at interior waypoints, and with velocity,
        acceleration and jerk zero at both ends; it minimises the integral of squared snap.

    Raises
    ------
    InvalidInputError
        Malformed or non-finite input, or a non-positive segment time.
    SolverError
        The KKT system could not be solved accurately.
    """
    w = _waypoints(waypoints)
    t = _segment_times(segment_times, w.shape[0] - 1)
    g = finite_array(gravity, "gravity", (3,))
    coeffs = _solve_coefficients(w, t)
    return MinSnapTrajectory(waypoints=w, segment_durations=t, coefficients=coeffs, gravity=g)


def snap_cost(waypoints: ArrayLike, segment_times: ArrayLike) -> float:
    """``∫ ‖d⁴r/dt⁴‖² dt`` of the minimum-snap trajectory with these segment times (m²/s⁷)."""
    return minimum_snap(waypoints, segment_times).snap_cost


# --------------------------------------------------------------------------------------------------
# 2. Segment-time allocation


@dataclass(frozen=True)
class TimeAllocation:
    """Segment times chosen by :func:`allocate_times`, and how.

    Attributes
    ----------
    segment_times : np.ndarray
        (N − 1,) durations (s); their sum equals that of the initial times.
    note : str
        A short account of how the times were allocated.
    iterations : int
        Gradient-descent iterations taken.
    initial_cost, cost : float
        Snap cost at the initial and at the returned times.
    """

    segment_times: np.ndarray
    note: str
    iterations: int
    initial_cost: float
    cost: float


def allocate_times(
    waypoints: ArrayLike,
    *,
    initial: ArrayLike | None = None,
    iterations: int = 100,
    callback: Callable[[int, np.ndarray], bool | None] | None = None,
) -> TimeAllocation:
    """Mellinger & Kumar's allocation: minimise the snap cost over relative segment times, total fixed.

    Starting from ``initial`` (default: times proportional to segment length, one second per mean
    segment length), gradient descent runs on the segment times. As in the paper, the gradient is taken
    along the directions ``g_i`` (``1`` on segment ``i``, ``−1/(M − 1)`` elsewhere), which keep the total
    time fixed; the paper estimates it by finite differences, here it is exact (envelope theorem on the
    KKT system, one solve per iteration; checked against finite differences in the tests). A
    backtracking line search keeps the times positive and the cost decreasing. The search stops after
    ``iterations`` iterations or when the cost stops decreasing (relative change below 1e-10).

    Parameters
    ----------
    waypoints : ArrayLike
        (N, 3) positions; consecutive waypoints must differ when ``initial`` is not given.
    initial : ArrayLike, optional
        (N − 1,) positive starting segment times; their sum is kept.
    iterations : int
        Maximum number of gradient-descent iterations (≥ 0).
    callback : callable, optional
        ``callback(k, times)`` after the start (``k = 0``) and after every accepted iteration ``k``;
        returning True stops the descent there.

    Returns
    -------
    TimeAllocation
    """
    w = _waypoints(waypoints)
    m = w.shape[0] - 1
    if not is_integer(iterations) or iterations < 0:
        raise InvalidInputError(f"iterations must be a non-negative integer, got {iterations!r}")
    if initial is None:
        lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
        if np.any(lengths <= 1e-12 * max(1.0, float(np.max(lengths)))):
            raise InvalidInputError("consecutive waypoints coincide; length-proportional times are undefined")
        t = lengths / np.mean(lengths)
        origin = "length-proportional times"
    else:
        t = _segment_times(initial, m)
        origin = "the given initial times"

    def cost(times: np.ndarray) -> float:
        return MinSnapTrajectory(w, times, _solve_coefficients(w, times)).snap_cost

    j0 = cost(t)
    j = j0
    done = 0
    if callback is not None:
        callback(0, t.copy())
    if m >= 2 and j0 > 0:
        total = float(np.sum(t))
        directions = np.full((m, m), -1.0 / (m - 1))
        np.fill_diagonal(directions, 1.0)
        step = 0.1 * total / m
        for _ in range(int(iterations)):
            grad = directions @ _snap_cost_and_gradient(w, t)[1]
            d = -directions.T @ grad  # sums to zero: the total stays fixed
            dnorm = float(np.linalg.norm(d))
            if dnorm == 0.0:
                break
            d /= dnorm
            slope = float(grad @ (directions @ d))  # directional derivative along d (negative)
            alpha = step
            accepted = False
            while alpha > 1e-12 * total:
                trial = t + alpha * d
                if np.all(trial > 0):
                    jt = cost(trial)
                    if jt <= j + 1e-4 * alpha * slope:
                        accepted = True
                        break
                alpha *= 0.5
            if not accepted:
                break
            done += 1
            improvement = (j - jt) / j
            t, j = trial, jt
            if callback is not None and callback(done, t * (total / float(np.sum(t)))):
                break
            step = 2.0 * alpha
            if improvement < 1e-10:
                break
        t = t * (total / float(np.sum(t)))  # remove rounding drift of the total
        j = cost(t)
    note = (
        f"Mellinger–Kumar gradient descent on relative segment times (total fixed, exact gradient "
        f"along total-preserving directions), {done} iterations from {origin}; "
        f"snap cost {j0:.6g} → {j:.6g}"
    )
    return TimeAllocation(segment_times=t, note=note, iterations=done, initial_cost=j0, cost=j)


# --------------------------------------------------------------------------------------------------
# 3. Uniform time scaling to the thrust bound


def _peak_thrust(traj: MinSnapTrajectory, factor: float, g: np.ndarray) -> float:
    """Exact ``max_t ‖a(t) − g‖`` of ``traj`` with time scaled by ``factor``.

    On segment ``i`` the acceleration is ``A_i(τ) / (s T_i)²`` with ``A_i`` a degree-5 polynomial; the
    squared norm is extremal at ``τ ∈ {0, 1}`` or at a real root in ``[0, 1]`` of the degree-9 polynomial
    ``(A_i − (s T_i)² g) · A_i'``.
    """
    from numpy.polynomial import polynomial as npoly

    best = 0.0
    for i, dt in enumerate(traj.segment_durations * factor):
        c = traj.coefficients[i]  # (8, 3)
        acc = _FALL[2, 2:, None] * c[2:]  # (6, 3): coefficients of A_i in τ^0..τ^5
        jerk = _FALL[1, 1:6, None] * acc[1:]  # (5, 3): coefficients of A_i'
        dt2 = dt * dt
        q = np.zeros(10)
        for d in range(3):
            shifted = acc[:, d].copy()
            shifted[0] -= dt2 * g[d]
            prod = npoly.polymul(shifted, jerk[:, d])
            q[: len(prod)] += prod
        taus = [0.0, 1.0]
        q = np.trim_zeros(q, "b")
        if q.size > 1:
            for r in npoly.polyroots(q):
                if abs(r.imag) <= 1e-7 and -1e-9 <= r.real <= 1 + 1e-9:
                    taus.append(min(max(float(r.real), 0.0), 1.0))
        tau = np.array(taus)
        a = npoly.polyval(tau, acc).T / dt2  # (K, 3)
        best = max(best, float(np.max(np.linalg.norm(a - g[None, :], axis=1))))
    return best


def fit_to_thrust(traj: MinSnapTrajectory, accel_max: float, gravity: ArrayLike) -> MinSnapTrajectory:
    """Scale time uniformly by the smallest factor ``s`` with ``‖a − g‖ ≤ accel_max`` everywhere.

    Under ``t → s t`` the acceleration becomes ``a / s²``, so ``s`` may come out above 1 (slow down) or
    below 1 (speed up). The bound then holds with equality at the worst instant. A dense sampling (200
    points per segment) gives, in closed form, the factor that is exact on the samples; bisection on
    ``s`` to 1e-9 relative with the exact per-segment maximum (roots of a polynomial) then finishes it.
    The returned factor is on the feasible side of the bisection bracket.

    Parameters
    ----------
    traj : MinSnapTrajectory
        The trajectory to rescale.
    accel_max : float
        Thrust bound (m/s²); must exceed ``‖gravity‖`` (else no slowing down suffices).
    gravity : ArrayLike
        (3,) gravity (m/s²); stored in the returned trajectory.

    Returns
    -------
    MinSnapTrajectory
        ``traj`` with segment times multiplied by ``s``.
    """
    if not isinstance(traj, MinSnapTrajectory):
        raise InvalidInputError(f"traj must be a MinSnapTrajectory, got {type(traj).__name__}")
    amax = finite_float("accel_max", accel_max)
    g = finite_array(gravity, "gravity", (3,))
    gn = float(np.linalg.norm(g))
    if amax <= gn:
        raise InvalidInputError(f"accel_max ({amax!r}) must exceed ‖gravity‖ ({gn!r})")
    tau = np.linspace(0.0, 1.0, _SAMPLES_PER_SEGMENT + 1)
    times = (traj.waypoint_times[:-1, None] + traj.segment_durations[:, None] * tau[None, :]).ravel()
    times = np.minimum(times, traj.duration)
    acc = traj.evaluate(times, 2)
    # With u = 1/s², ‖u a − g‖ ≤ amax holds for u in [0, u_k] at every sample k, where u_k is the
    # positive root of u²|a|² − 2u a·g + |g|² − amax² = 0.
    a2 = np.sum(acc * acc, axis=1)
    ag = acc @ g
    moving = a2 > 0
    if not np.any(moving):
        return replace(traj, gravity=g)  # hovering in place: any scaling works
    u = (ag[moving] + np.sqrt(ag[moving] ** 2 + a2[moving] * (amax**2 - gn**2))) / a2[moving]
    lo = 1.0 / math.sqrt(float(np.min(u)))  # infeasible or exactly feasible: the samples are a subset
    if _peak_thrust(traj, lo, g) <= amax:
        s = lo
    else:
        hi = lo * 1.01
        for _ in range(200):
            if _peak_thrust(traj, hi, g) <= amax:
                break
            lo, hi = hi, hi * 2.0
        else:
            raise SolverError("fit_to_thrust could not bracket the time scaling factor")
        while (hi - lo) > 1e-9 * hi:
            mid = 0.5 * (lo + hi)
            if _peak_thrust(traj, mid, g) <= amax:
                hi = mid
            else:
                lo = mid
        s = hi
    return replace(traj, segment_durations=traj.segment_durations * s, gravity=g)


# --------------------------------------------------------------------------------------------------
# 4. Everything together


def min_snap_plan(
    waypoints: ArrayLike,
    *,
    accel_max: float,
    gravity: ArrayLike = GRAVITY,
    iterations: int = 1000,
    speed_cap: float | ArrayLike | None = None,
) -> tuple[MinSnapTrajectory, str]:
    """Minimum-snap baseline: allocate segment times, solve, and scale time to touch the thrust bound.

    Parameters
    ----------
    waypoints : ArrayLike
        (N, 3) positions (m); consecutive waypoints must differ.
    accel_max : float
        Thrust bound ``‖a − g‖ ≤ accel_max`` (m/s²), above ``‖gravity‖``.
    gravity : ArrayLike
        (3,) gravity (m/s²).
    iterations : int
        Largest number of Mellinger–Kumar iterations (:func:`allocate_times`).
    speed_cap : float or ArrayLike, optional
        Largest speed at each waypoint (m/s), met by slowing the whole trajectory uniformly: the same
        constraint tofly's methods obey at the waypoints.

    Returns
    -------
    tuple[MinSnapTrajectory, str]
        The fastest thrust-feasible trajectory among the allocation's iterates, and a note on how its
        segment times were allocated.
    """
    w = _waypoints(waypoints)
    g = finite_array(gravity, "gravity", (3,))
    amax = finite_float("accel_max", accel_max)
    caps = None if speed_cap is None else np.broadcast_to(np.asarray(speed_cap, dtype=float), (len(w),))
    if caps is not None and (np.any(np.isnan(caps)) or np.any(caps <= 0)):
        raise InvalidInputError("speed_cap must be > 0 (np.inf for none) at every waypoint")

    def flyable(times: np.ndarray) -> MinSnapTrajectory:
        """The smallest uniform time scaling that meets the thrust bound and the waypoint caps."""
        fitted = fit_to_thrust(minimum_snap(w, times, gravity=g), amax, g)
        if caps is not None:
            speeds = np.linalg.norm(fitted.evaluate(fitted.waypoint_times, 1), axis=1)
            ratio = float(np.max(speeds / caps))
            if ratio > 1.0:
                # Slower in time by `ratio`: speeds fall by it, and ‖a/ratio² − g‖ stays within the
                # bound (the feasible set of 1/scale² is an interval containing 0, as ‖g‖ < accel_max).
                fitted = replace(fitted, segment_durations=fitted.segment_durations * ratio)
        return fitted

    # Mellinger & Kumar minimise the snap cost over the relative times. Run to convergence, that
    # allocation is a poor one for flight time (docs/benchmarks.md, "The paper's comparison"), and
    # the iterates on the way are better: the baseline gets its best shot, the iterate whose flyable
    # trajectory is fastest (checked every 5th iteration up to 200 and every 50th after;
    # the descent stops 300 iterations after the best one, which has come early on every case tried).
    best: list[tuple[float, int, MinSnapTrajectory]] = []

    def consider(k: int, times: np.ndarray) -> bool:
        if k % (5 if k <= 200 else 50) == 0:
            fitted = flyable(times)
            if not best or fitted.duration < best[0][0]:
                best[:] = [(fitted.duration, k, fitted)]
        return bool(best) and k - best[0][1] >= 300

    allocation = allocate_times(w, iterations=iterations, callback=consider)
    final = flyable(allocation.segment_times)
    if not best or final.duration < best[0][0]:
        best[:] = [(final.duration, allocation.iterations, final)]
    duration, k, fitted = best[0]
    capped = "" if caps is None else " and the waypoint speed caps"
    note = (
        f"{allocation.note}; of its iterates (every 5th to 200, every 50th after, and the last) the "
        f"fastest after the smallest uniform time scaling that meets ‖a − g‖ ≤ accel_max{capped} is "
        f"iteration {k}, {duration:.4f} s; the last iterate flies {final.duration:.4f} s"
    )
    return fitted, note
