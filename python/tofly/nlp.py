"""The paper's discretised waypoint NLP (Problem 2), solved with CasADi and IPOPT.

Each of the ``N - 1`` segments between consecutive waypoints is flown with ``K + 1`` pieces of constant
specific thrust ``u_k`` (eq. (discreteinput)) whose durations ``dt_k`` are free (eq. (discretetimestep)).
The paper's update (eq. (discreteintegral)) omits gravity; here the acceleration of a piece is
``u_k + g``, and a piece is integrated exactly:

    v_{k+1} = v_k + (u_k + g) dt_k
    r_{k+1} = r_k + v_k dt_k + (u_k + g) dt_k^2 / 2

Problem 2 minimises ``sum_k dt_k`` subject to these updates, to ``r = w_i`` at every waypoint and to
``||u_k|| = accel_max``. The norm equality is relaxed to ``||u_k||^2 <= accel_max^2``: the optimum sits
on the bound, and the relaxed feasible set is much kinder to an interior-point method. The result is the
set of waypoint velocities that the PMP interpolation (eq. (interpolate cont)) then uses as boundary
conditions; the returned pieces are themselves a flyable plan (eq. (interpolate)).

Formulation
-----------
The intermediate states of a segment are eliminated: with ``T = sum_j dt_j`` and
``tail_j = sum_{l > j} dt_l``, the segment's end state is

    v_{i+1} = v_i + sum_j u_j dt_j + g T
    r_{i+1} = r_i + v_i T + sum_j u_j (dt_j^2 / 2 + dt_j tail_j) + g T^2 / 2

so the decision variables are the piece durations, the piece thrusts and the waypoint velocities, with
six equality constraints per segment. Everything is non-dimensionalised by ``accel_max`` and a length
scale ``L`` (the geometric mean of the segment lengths): lengths by ``L``, times by ``sqrt(L/accel_max)``,
velocities by ``sqrt(L accel_max)``. Each segment's residuals are further divided by its own length (and
the square root of it for velocities), so the problem is equally well conditioned from millimetres to
kilometres.

The initial guess matters: a hover guess with one piece per segment makes IPOPT fail. See
:func:`_initial_guess`.

Bounded work
------------
``K`` is at most :data:`MAX_SWITCHING_POINTS`, the NLP has at most :data:`MAX_PIECES` constant-thrust
pieces ``(N - 1)(K + 1)`` and IPOPT runs at most :data:`MAX_IPOPT_ITERATIONS` iterations per attempt
(five attempts at most, see :func:`solve_waypoint_nlp`). Ctrl-C stops IPOPT at its next iteration and
raises KeyboardInterrupt; the CasADi build of a new NLP structure (before IPOPT starts, up to about a
second at the bound) cannot be interrupted, so the interrupt is raised when it ends.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ._validate import is_integer, is_real, waypoint_problem
from .defaults import GRAVITY, MAX_IPOPT_ITERATIONS, MAX_PIECES, MAX_SWITCHING_POINTS
from .errors import InvalidInputError

__all__ = [
    "MAX_IPOPT_ITERATIONS",
    "MAX_PIECES",
    "MAX_SWITCHING_POINTS",
    "NlpResult",
    "NlpSettings",
    "ProgressCallback",
    "check_nlp_size",
    "nlp_pieces",
    "solve_waypoint_nlp",
]

#: ``progress(iteration, objective, inf_pr)``: see :func:`solve_waypoint_nlp`.
ProgressCallback = Callable[[int, float, float], Any]

# IPOPT return statuses that mean "converged" (to `tol`, or to its acceptable tolerances).
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
# Lower bound on a scaled piece duration: IPOPT's bound relaxation (bound_relax_factor = 1e-8) makes it 0.
_DT_MIN = 1e-8
# The initial guess keeps every thrust within this fraction of the bound, strictly inside the constraint.
_PEAK = 0.95
#: The initial guess's search for each segment's fastest time: multiples of a reference time, from 0.02
#: to 200 of it on a geometric grid of 241 points (2 % steps), then refined by bisection (2^-40 of a
#: step). A guess, so its accuracy only affects IPOPT's start.
_TIME_GRID = (0.02, 200.0, 241)
#: The initial guess's waypoint speeds stay within this fraction of their caps (strictly inside).
_CAP_FRACTION = 0.95
_BISECTIONS = 40
#: Smallest scaled acceleration (and braking) of the speed heuristic, of accel_max: keeps it finite
#: when the thrust can barely hover.
_ACCEL_FLOOR = 1e-2
# Splits of a segment tried by the initial guess: piece durations grow geometrically by this overall ratio.
_SPLITS = (1.0, 4.0, 0.25, 20.0, 0.05)
# The initial guesses and IPOPT variants tried in turn until one converges: (speed factor of the guess,
# cautious). From a consistent guess, IPOPT's filter may accept a long first step that trades a large
# constraint violation for a much lower objective, and then never regain feasibility ("local
# infeasibility"). A cautious run caps the violation the filter tolerates (theta_max_fact = 1 instead of
# 1e4), which keeps the iterates near the feasible set. It is not the default because it converges
# more slowly on large surveys (4x the iterations on 100 waypoints) and to slightly worse local optima.
_ATTEMPTS = ((1.0, False), (1.0, True), (0.5, False), (0.5, True), (0.0, True))
#: Largest relative waypoint miss (of the segment's length, and of its square root for velocities, in
#: scaled units) of a converged IPOPT run's re-integrated pieces, unless 10 × the tolerance is larger.
_ACCEPT_MISS = 1e-6
_CAUTIOUS_OPTIONS: dict[str, Any] = {"theta_max_fact": 1.0}



@dataclass(frozen=True)
class NlpSettings:
    """Settings of :func:`solve_waypoint_nlp`, validated on construction.

    Attributes
    ----------
    switching_points : int, default 1
        ``K``, the number of thrust switches per segment: each segment is flown with ``K + 1`` pieces of
        constant thrust. The paper uses ``K = 1``. From 1 to :data:`MAX_SWITCHING_POINTS`; with ``N``
        waypoints, ``(N - 1)(K + 1)`` is at most :data:`MAX_PIECES`.
    tol : float, default 1e-9
        IPOPT's ``tol``: the convergence tolerance on the scaled KKT error. Must be positive.
    max_iter : int, default 3000
        IPOPT's ``max_iter``: the iteration limit of one IPOPT run, 1 to :data:`MAX_IPOPT_ITERATIONS`.
    print_level : int, default 0
        IPOPT's ``print_level``, from 0 (silent) to 12.
    """

    switching_points: int = 1
    tol: float = 1e-9
    max_iter: int = 3000
    print_level: int = 0

    def __post_init__(self) -> None:
        check_switching_points(self.switching_points)
        if not is_real(self.tol) or not np.isfinite(self.tol) or self.tol <= 0:
            raise InvalidInputError(f"tol must be a positive finite number, got {self.tol!r}")
        if not is_integer(self.max_iter) or not 1 <= self.max_iter <= MAX_IPOPT_ITERATIONS:
            raise InvalidInputError(
                f"max_iter must be an integer from 1 to {MAX_IPOPT_ITERATIONS}, got {self.max_iter!r}"
            )
        if not is_integer(self.print_level) or not 0 <= self.print_level <= 12:
            raise InvalidInputError(f"print_level must be an integer in 0..12, got {self.print_level!r}")


def check_switching_points(k: object) -> None:
    """InvalidInputError unless ``k`` is an integer from 1 to :data:`~tofly.defaults.MAX_SWITCHING_POINTS`."""
    if not is_integer(k) or not 1 <= k <= MAX_SWITCHING_POINTS:  # type: ignore[operator]
        raise InvalidInputError(
            f"switching_points (K) must be an integer from 1 to {MAX_SWITCHING_POINTS}, got {k!r}"
        )


@dataclass(frozen=True)
class NlpResult:
    """The outcome of :func:`solve_waypoint_nlp`. Check :attr:`success` before using the plan.

    Attributes
    ----------
    success : bool
        True when IPOPT converged and the returned pieces pass an independent re-integration check
        (every waypoint hit and the end velocity met, to about ``max(1e-6, 10 tol)`` of each segment's
        length).
    status : str
        IPOPT's ``return_status`` message, for example ``"Solve_Succeeded"`` or
        ``"Infeasible_Problem_Detected"``. If IPOPT converged but the check failed, the reason is
        appended.
    iterations : int
        IPOPT iterations, summed over all initial guesses tried.
    segment_durations : numpy.ndarray, shape (N-1,)
        Flight time of each segment, s.
    piece_durations : numpy.ndarray, shape (N-1, K+1)
        Duration of each constant-thrust piece, s (``dt_k`` of eq. (discretetimestep)).
    thrust : numpy.ndarray, shape (N-1, K+1, 3)
        Specific thrust of each piece, m/s² (``u_k`` of eq. (discreteinput)); the acceleration is
        ``thrust + gravity``. Norms are at most ``accel_max`` up to IPOPT's bound relaxation (~1e-8
        relative).
    waypoint_velocities : numpy.ndarray, shape (N, 3)
        Velocity at each waypoint, m/s.
    waypoints : numpy.ndarray, shape (N, 3)
        The waypoints, m, as given.
    total_time : float
        Total flight time, s.
    solve_seconds : float
        Wall-clock time of the call, s, including building the NLP on a cache miss.
    """

    success: bool
    status: str
    iterations: int
    segment_durations: np.ndarray
    piece_durations: np.ndarray
    thrust: np.ndarray
    waypoint_velocities: np.ndarray
    waypoints: np.ndarray
    total_time: float
    solve_seconds: float


# --------------------------------------------------------------------------------------------------
# Validation


def nlp_pieces(n_waypoints: int, switching_points: int) -> int:
    """The number of constant-thrust pieces ``(N - 1)(K + 1)`` of the NLP, bounded by :data:`MAX_PIECES`."""
    return (n_waypoints - 1) * (switching_points + 1)


def check_nlp_size(n_waypoints: int, switching_points: int) -> None:
    """Raise InvalidInputError if ``N`` waypoints and ``K`` switching points exceed :data:`MAX_PIECES`."""
    pieces = nlp_pieces(n_waypoints, switching_points)
    if pieces > MAX_PIECES:
        raise InvalidInputError(
            f"{n_waypoints} waypoints with K = {switching_points} switching points make an NLP of {pieces} "
            f"constant-thrust pieces, more than the limit of {MAX_PIECES:,} on (N - 1)(K + 1): use fewer "
            "waypoints or switching points, or tofly.plan's method='optimal', which takes longer paths"
        )


def _validate(
    waypoints: ArrayLike,
    accel_max: float,
    gravity: ArrayLike,
    start_velocity: ArrayLike,
    end_velocity: ArrayLike,
    speed_cap: float | ArrayLike | None,
    settings: NlpSettings,
    progress: ProgressCallback | None,
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    out = waypoint_problem(waypoints, accel_max, gravity, start_velocity, end_velocity, speed_cap)
    if not isinstance(settings, NlpSettings):
        raise InvalidInputError(f"settings must be an NlpSettings, got {type(settings).__name__}")
    if progress is not None and not callable(progress):
        raise InvalidInputError("progress must be callable or None")
    check_nlp_size(out[0].shape[0], settings.switching_points)
    return out


# --------------------------------------------------------------------------------------------------
# The symbolic NLP, built once per structure


@dataclass(frozen=True)
class _Layout:
    """Index layout of the decision vector ``x`` and the constraint vector ``g``.

    ``x = [dt (M, P), u (M, P, 3), v (N, 3)]`` and ``g = [velocity residuals (M, 3),
    position residuals (M, 3), ||u||^2 (M, P), ||v_i||^2 / cap_i^2 (N) if capped]``, flattened in C
    order.
    """

    n: int
    p: int
    caps: bool

    @property
    def m(self) -> int:
        return self.n - 1

    @property
    def n_dt(self) -> int:
        return self.m * self.p

    @property
    def nx(self) -> int:
        return 4 * self.m * self.p + 3 * self.n

    @property
    def ng(self) -> int:
        return 6 * self.m + self.m * self.p + (self.n if self.caps else 0)

    def split_x(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m, p, k = self.m, self.p, self.n_dt
        return x[:k].reshape(m, p), x[k : 4 * k].reshape(m, p, 3), x[4 * k :].reshape(self.n, 3)

    def join_x(self, dt: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.concatenate([dt.ravel(), u.ravel(), v.ravel()])


def _c_order(vec: ca.SX, rows: int, cols: int) -> ca.SX:
    """Reshape a column into a (rows, cols) matrix read in C order, as numpy's ``reshape`` does."""
    return ca.reshape(vec, cols, rows).T


@lru_cache(maxsize=16)
def _symbolic(n: int, p: int, caps: bool) -> tuple[_Layout, dict[str, ca.SX]]:
    """Build the scaled NLP of eq. (discreteintegral) with gravity, for ``n`` waypoints and ``p`` pieces.

    Parameters (the ``p`` input of the solver): waypoints (N, 3), gravity (3), per-segment residual
    scales for positions (M) and velocities (M), and if ``caps``, ``1 / cap^2`` per waypoint (N).
    """
    lay = _Layout(n, p, caps)
    m = lay.m
    x = ca.SX.sym("x", lay.nx)
    par = ca.SX.sym("p", 3 * n + 3 + 2 * m + (n if caps else 0))
    k = lay.n_dt
    dt = _c_order(x[:k], m, p)
    xu = x[k : 4 * k]
    xv = x[4 * k :]
    pr = par[: 3 * n]
    grav = par[3 * n : 3 * n + 3]
    s_pos = par[3 * n + 3 : 3 * n + 3 + m]
    s_vel = par[3 * n + 3 + m : 3 * n + 3 + 2 * m]
    inv_cap2 = par[3 * n + 3 + 2 * m :]  # 1 / cap^2, 0 where uncapped

    seg_t = ca.sum2(dt)
    tail = ca.horzcat(*[ca.sum2(dt[:, j + 1 :]) if j + 1 < p else ca.SX.zeros(m, 1) for j in range(p)])
    weight = dt * dt / 2 + dt * tail  # each piece's lever arm on the end position

    vel_res, pos_res, usq = [], [], 0
    for c in range(3):
        uc = _c_order(xu[c::3], m, p)
        vc = xv[c::3]
        rc = pr[c::3]
        dv = vc[1:] - vc[:-1] - ca.sum2(uc * dt) - grav[c] * seg_t
        dr = rc[1:] - rc[:-1] - vc[:-1] * seg_t - ca.sum2(uc * weight) - grav[c] * seg_t**2 / 2
        vel_res.append(dv * s_vel)
        pos_res.append(dr * s_pos)
        usq = usq + uc * uc
    parts = [
        ca.reshape(ca.horzcat(*vel_res).T, -1, 1),
        ca.reshape(ca.horzcat(*pos_res).T, -1, 1),
        ca.reshape(usq.T, -1, 1),
    ]
    if caps:
        # ||v||^2 / cap^2 <= 1: IPOPT relaxes bounds by 1e-8 absolutely, so the bound must be of order 1.
        parts.append((xv[0::3] ** 2 + xv[1::3] ** 2 + xv[2::3] ** 2) * inv_cap2)
    return lay, {"x": x, "p": par, "f": ca.sum1(x[:k]), "g": ca.vertcat(*parts)}


class _SigintDuringSolve:
    """Holds SIGINT (Ctrl-C) during one IPOPT run, so that CasADi cannot swallow it.

    With Python's default handler, the KeyboardInterrupt raised inside IPOPT is caught by CasADi and
    becomes a failed attempt: the next attempt starts and the call may return as if nothing happened.
    While a run is on, this handler only records the signal; the iteration callback (:class:`_Progress`)
    sees the record and asks IPOPT to stop at its next iteration, and :meth:`reraise`, after the run,
    hands the signal to the handler it was held from (Python's default raises KeyboardInterrupt).

    It is installed only in the main thread, the only one where Python runs signal handlers, and only
    over a Python-level handler: SIG_IGN and SIG_DFL are left alone.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Callable[[int, Any], Any] | None = None
        self._frame: Any = None

    def __enter__(self) -> _SigintDuringSolve:
        if threading.current_thread() is threading.main_thread():
            previous = signal.getsignal(signal.SIGINT)
            if callable(previous):
                signal.signal(signal.SIGINT, self._record)
                self._previous = previous
        return self

    def _record(self, signum: int, frame: Any) -> None:
        self.requested = True
        self._frame = frame

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)

    def reraise(self) -> None:
        """Call the held handler for a recorded SIGINT: by default it raises KeyboardInterrupt."""
        if self.requested and self._previous is not None:
            self.requested = False
            self._previous(signal.SIGINT, self._frame)


class _Progress(ca.Callback):
    """IPOPT's per-iteration hook (casadi's ``iteration_callback``): Ctrl-C and the user's callable.

    One instance lives with each cached solver; :meth:`arm` points it at a call's callable, data and
    SIGINT record, and :meth:`disarm` detaches it again and hands back any exception the callable raised.
    A recorded SIGINT asks IPOPT to stop.
    """

    def __init__(self, nx: int, ng: int, npar: int) -> None:
        ca.Callback.__init__(self)
        self._sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "lam_p": npar, "f": 1}
        self._names = list(ca.nlpsol_out())
        self._user: ProgressCallback | None = None
        self._error: BaseException | None = None
        self._sigint: _SigintDuringSolve | None = None
        self._counter = [0]
        self._lbg = self._ubg = np.zeros(ng)
        self._time_scale = 1.0
        self.construct("tofly_nlp_progress", {})

    def arm(
        self,
        user: ProgressCallback | None,
        counter: list[int],
        lbg: np.ndarray,
        ubg: np.ndarray,
        time_scale: float,
        sigint: _SigintDuringSolve,
    ) -> None:
        self._user, self._error, self._counter, self._sigint = user, None, counter, sigint
        self._lbg, self._ubg, self._time_scale = lbg, ubg, time_scale

    def disarm(self) -> BaseException | None:
        error, self._user, self._error, self._sigint = self._error, None, None, None
        return error

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return self._names[i]

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._sizes[self._names[i]], 1)

    def eval(self, arg: list) -> list:
        if self._sigint is not None and self._sigint.requested:
            return [1]  # non-zero asks IPOPT to stop
        if self._user is None or self._error is not None:
            return [0]
        gv = np.asarray(arg[self._names.index("g")]).ravel()
        viol = np.concatenate([self._lbg - gv, gv - self._ubg, [0.0]])
        inf_pr = float(np.max(viol[np.isfinite(viol)]))
        objective = float(arg[self._names.index("f")]) * self._time_scale
        iteration = self._counter[0]
        self._counter[0] += 1
        try:
            self._user(iteration, objective, inf_pr)
        except BaseException as exc:  # noqa: BLE001 - handed back by disarm() and re-raised by the caller
            self._error = exc
            return [1]  # non-zero asks IPOPT to stop
        return [0]


@lru_cache(maxsize=16)
def _solver(
    n: int,
    p: int,
    caps: bool,
    tol: float,
    max_iter: int,
    print_level: int,
    cautious: bool,
) -> tuple[_Layout, ca.Function, _Progress]:
    lay, nlp = _symbolic(n, p, caps)
    opts: dict[str, Any] = {
        "print_time": False,
        "ipopt": {
            "tol": tol,
            "max_iter": max_iter,
            "print_level": print_level,
            "sb": "yes",
            # IPOPT relaxes bounds by 1e-8 and by default projects the result back onto them. Projecting a
            # duration from -1e-8 to 0 moves a fast segment's end point by speed * 1e-8, enough to miss a
            # waypoint. So durations get the lower bound _DT_MIN, which the relaxation turns into 0, and the
            # final iterate is kept as is: the constraints hold there.
            "honor_original_bounds": "no",
            **(_CAUTIOUS_OPTIONS if cautious else {}),
        },
    }
    # Always there: it is how Ctrl-C stops IPOPT (see _SigintDuringSolve).
    cb = _Progress(lay.nx, lay.ng, nlp["p"].numel())
    opts["iteration_callback"] = cb
    return lay, ca.nlpsol("tofly_waypoint_nlp", "ipopt", nlp, opts), cb


# --------------------------------------------------------------------------------------------------
# Initial guess


def _pieces_for_time(
    t: np.ndarray, frac: np.ndarray, dr: np.ndarray, v0: np.ndarray, v1: np.ndarray, g: np.ndarray
) -> np.ndarray:
    """Least-norm thrusts of pieces of durations ``frac * t`` that fly each segment in time ``t``.

    Scaled units. ``t`` has shape (..., M), ``frac`` (P,) sums to 1, the boundary data are (M, 3);
    returns (..., M, P, 3). The end conditions are linear in the thrusts,
    ``sum_j f_j u_j = (dv - g t)/t`` and
    ``sum_j (f_j^2/2 + f_j sum_{l>j} f_l) u_j = (dr - v0 t - g t^2/2)/t^2``; of the solutions, the
    one of least ``sum_j f_j ||u_j||^2`` is taken, which spreads the thrust evenly.
    """
    tail = np.concatenate([np.cumsum(frac[::-1])[::-1][1:], [0.0]])
    a0 = np.stack([frac, frac**2 / 2 + frac * tail])  # (2, P)
    # Weighted least norm: u = F^-1 A0^T (A0 F^-1 A0^T)^-1 b with F = diag(frac).
    gain = (a0 / frac).T @ np.linalg.inv((a0 / frac) @ a0.T)  # (P, 2)
    tt = t[..., None]
    bv = (v1 - v0 - g * tt) / tt
    br = (dr - v0 * tt - g * tt**2 / 2) / tt**2
    return gain[:, 0, None] * bv[..., None, :] + gain[:, 1, None] * br[..., None, :]


def _fastest_time(
    dr: np.ndarray, v0: np.ndarray, v1: np.ndarray, g: np.ndarray, p: int, t_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment, the smallest time whose least-norm thrusts (:func:`_pieces_for_time`) fit the bound.

    Several splits of the segment into pieces are tried (equal, and geometrically growing or shrinking
    durations), each on a time grid refined by bisection. The thrusts must fit in a ball of radius
    ``_PEAK < 1`` so that the guess is strictly inside the norm constraints. Returns the piece durations
    (M, P), thrusts (M, P, 3) and a flag (M,) that is False where no grid time fitted: there the time with
    the smallest peak thrust is kept and its thrusts are clipped, so the guess is not consistent.
    """
    m = dr.shape[0]
    cols = np.arange(m)
    grid = t_ref[None, :] * np.geomspace(*_TIME_GRID)[:, None]  # (G, M)
    best_t = np.full(m, np.inf)
    best_peak = np.full(m, np.inf)
    best_dt = np.zeros((m, p))
    best_u = np.zeros((m, p, 3))
    for ratio in _SPLITS:
        frac = ratio ** (np.arange(p) / (p - 1))
        frac /= frac.sum()
        peak = np.linalg.norm(_pieces_for_time(grid, frac, dr, v0, v1, g), axis=-1).max(axis=-1)  # (G, M)
        ok = peak <= _PEAK
        fits_any = ok.any(axis=0)
        first = np.where(fits_any, ok.argmax(axis=0), peak.argmin(axis=0))
        hi = grid[first, cols]
        refine = fits_any & (first > 0)
        lo = np.where(refine, grid[np.maximum(first - 1, 0), cols], hi)
        for _ in range(_BISECTIONS):  # between the last grid time that fails and the first that fits
            mid = 0.5 * (lo + hi)
            fits = np.linalg.norm(_pieces_for_time(mid, frac, dr, v0, v1, g), axis=-1).max(axis=-1) <= _PEAK
            hi = np.where(refine & fits, mid, hi)
            lo = np.where(refine & ~fits, mid, lo)
        u = _pieces_for_time(hi, frac, dr, v0, v1, g)
        pk = np.where(fits_any, 0.0, peak[first, cols])  # rank: fitting first, then by time
        better = (pk < best_peak) | ((pk == best_peak) & (hi < best_t))
        best_t = np.where(better, hi, best_t)
        best_peak = np.where(better, pk, best_peak)
        best_dt = np.where(better[:, None], hi[:, None] * frac, best_dt)
        best_u = np.where(better[:, None, None], u, best_u)
    norm = np.linalg.norm(best_u, axis=-1, keepdims=True)
    return best_dt, best_u / np.maximum(norm, 1.0), best_peak == 0.0


def _initial_guess(
    w: np.ndarray,
    g: np.ndarray,
    v_start: np.ndarray,
    v_end: np.ndarray,
    cap: np.ndarray,
    p: int,
    speed_factor: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A dynamically consistent guess in scaled units (``accel_max = 1``).

    1. Per segment, the rest-to-rest bang-bang along the chord: with ``e`` the chord direction, the largest
       accelerations along ``+e`` and ``-e`` that the thrust bound allows while cancelling gravity are
       ``a, b = ±e.g + sqrt((e.g)^2 + 1 - |g|^2)``; the peak speed of the move is ``sqrt(2 d a b/(a+b))``.
    2. The velocity at an interior waypoint points along the bisector of the chords either side, with a
       speed of ``speed_factor`` times the smaller neighbouring peak speed, scaled by ``(1 + cos θ)/2``
       for a turn through ``θ`` (full speed straight on, zero on a reversal), and clipped to the cap.
    3. Per segment, the smallest time for which least-norm piecewise-constant thrusts exist within
       ``_PEAK`` of the bound, over a few splits of the segment into pieces (:func:`_fastest_time`).
       The guess then satisfies every constraint of the NLP, strictly inside the inequalities.

    ``speed_factor = 0`` gives a stop at every interior waypoint, which is always consistent when the
    thrust can hover (``accel_max > |g|``).
    """
    dr = np.diff(w, axis=0)
    d = np.linalg.norm(dr, axis=1)
    e = dr / d[:, None]
    eg = e @ g
    disc = np.sqrt(np.maximum(eg**2 + 1.0 - g @ g, 0.0))
    acc = np.maximum(eg + disc, _ACCEL_FLOOR)  # floors keep the heuristic finite when the bound cannot hover
    dec = np.maximum(-eg + disc, _ACCEL_FLOOR)
    t_rest = np.sqrt(2 * d * (1 / acc + 1 / dec))
    v_peak = np.sqrt(2 * d * acc * dec / (acc + dec))

    n = w.shape[0]
    v = np.zeros((n, 3))
    v[0], v[-1] = v_start, v_end
    if n > 2:
        bis = e[:-1] + e[1:]
        bn = np.linalg.norm(bis, axis=1)
        cos_turn = np.sum(e[:-1] * e[1:], axis=1)
        speed = speed_factor * np.minimum(v_peak[:-1], v_peak[1:]) * (1 + cos_turn) / 2
        speed = np.minimum(speed, _CAP_FRACTION * cap[1:-1])  # stay strictly inside a cap
        direction = np.where(bn[:, None] > 1e-9, bis / np.maximum(bn, 1e-300)[:, None], 0.0)
        v[1:-1] = direction * speed[:, None]
    dt, u, _ = _fastest_time(dr, v[:-1], v[1:], g, p, t_rest)
    return dt, u, v


# --------------------------------------------------------------------------------------------------
# The solve


def _segment_residuals(
    w: np.ndarray, g: np.ndarray, dt: np.ndarray, u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity misses at each segment's end, integrating the pieces one by one."""
    r_end = w[:-1].copy()
    v_end = v[:-1].copy()
    for j in range(dt.shape[1]):
        h = dt[:, j, None]
        acc = u[:, j] + g
        r_end = r_end + v_end * h + acc * h**2 / 2
        v_end = v_end + acc * h
    return np.linalg.norm(r_end - w[1:], axis=1), np.linalg.norm(v_end - v[1:], axis=1)


def solve_waypoint_nlp(
    waypoints: ArrayLike,
    *,
    accel_max: float,
    gravity: ArrayLike = GRAVITY,
    start_velocity: ArrayLike = (0.0, 0.0, 0.0),
    end_velocity: ArrayLike = (0.0, 0.0, 0.0),
    speed_cap: float | ArrayLike | None = None,
    settings: NlpSettings = NlpSettings(),  # noqa: B008 - frozen, so a shared default is safe
    progress: ProgressCallback | None = None,
) -> NlpResult:
    """Solve the paper's Problem 2 (with gravity) for the waypoint velocities and a piecewise-constant plan.

    Minimises the total flight time through the waypoints, in order, over ``K + 1`` constant-thrust
    pieces per segment with free durations, ``||thrust|| <= accel_max``, exact integration of
    ``r' = v, v' = thrust + gravity``, the given start and end velocities and optional speed caps at the
    waypoints (the paper's motion-blur bound).

    Parameters
    ----------
    waypoints : array_like, shape (N, 3)
        Positions to pass through, in order, m. ``N >= 2``. Consecutive duplicates raise
        :class:`~tofly.errors.InvalidInputError` (a zero-length segment is ill posed: remove them).
    accel_max : float
        Bound on the specific thrust ``||u||`` (max thrust / mass), m/s², > 0.
    gravity : array_like, shape (3,), default :data:`tofly.defaults.GRAVITY`
        Gravitational acceleration, m/s².
    start_velocity, end_velocity : array_like, shape (3,), default (0, 0, 0)
        Velocities imposed at the first and last waypoints, m/s.
    speed_cap : None, float or array_like of shape (N,), default None
        Bound on the speed ``||v_i||`` at each waypoint, m/s; ``np.inf`` means no cap and 0 forces a stop.
        A scalar applies to every waypoint. The start and end velocities must respect their caps.
    settings : NlpSettings
        ``K`` and IPOPT options.
    progress : callable, optional
        ``progress(iteration, objective, inf_pr)``, called at every IPOPT iteration (through casadi's
        ``iteration_callback``): ``iteration`` counts from 0 over the whole call (it keeps counting if
        another initial guess is tried, see Notes), ``objective`` is the iterate's total time in seconds and
        ``inf_pr`` the largest violation of the scaled constraints. Its return value is ignored; an
        exception it raises stops IPOPT and is re-raised here.

    Work is bounded: ``K <= MAX_SWITCHING_POINTS``, ``(N - 1)(K + 1) <= MAX_PIECES`` and at most five
    IPOPT runs of ``settings.max_iter <= MAX_IPOPT_ITERATIONS`` iterations. Ctrl-C (SIGINT, in the main
    thread) stops IPOPT at its next iteration and raises KeyboardInterrupt, with no result; while CasADi
    builds a new NLP structure (about a second at the bound) it takes effect when the build ends.

    Returns
    -------
    NlpResult
        If IPOPT fails from every initial guess, ``success`` is False, ``status`` holds IPOPT's message
        and the arrays hold the last iterate, which is not a plan. The caller decides whether to raise.

    Raises
    ------
    InvalidInputError
        For NaN or inf, wrong shapes, ``N < 2``, ``accel_max <= 0``, negative caps, a start or end
        velocity above its cap, consecutive duplicate waypoints, or more than :data:`MAX_PIECES` pieces.
    KeyboardInterrupt
        On Ctrl-C, within an IPOPT iteration.

    Notes
    -----
    IPOPT is local: the answer is a local minimum of Problem 2 and depends on the start. It starts from
    the dynamically consistent guess of :func:`_initial_guess`. If that run does not converge (or its
    result fails the re-integration check), it is retried with IPOPT's filter held close to feasibility
    (``theta_max_fact = 1``), then from a slower guess (half the speeds) both ways, then from a stop at
    every waypoint. The symbolic NLP and the IPOPT instances are cached per ``(N, K, caps present,
    IPOPT options)``, so repeated solves of the same size skip the build (about 0.1 s for 100
    waypoints).

    IPOPT runs with ``honor_original_bounds = no`` and durations bounded below by ``1e-8`` (scaled),
    which its bound relaxation turns into 0: projecting a relaxed duration back onto its bound would
    move a fast segment's end point off its waypoint.
    """
    t_start = time.perf_counter()
    w, amax, g, v_start, v_end, cap = _validate(
        waypoints, accel_max, gravity, start_velocity, end_velocity, speed_cap, settings, progress
    )
    n = w.shape[0]
    p = settings.switching_points + 1
    sc = _Scaled.of(w, amax, g, cap)
    box = _Box.of(sc, p, v_start / sc.vel_scale, v_end / sc.vel_scale)

    iterations = 0
    status = "not run"
    ok = False
    counter = [0]  # progress iterations, counted across attempts
    for factor, cautious in _ATTEMPTS:
        lay, solver, cb = _solver(
            n, p, box.has_caps, float(settings.tol), int(settings.max_iter), int(settings.print_level),
            cautious,
        )
        guess = _initial_guess(sc.ws, sc.gs, v_start / sc.vel_scale, v_end / sc.vel_scale, sc.caps, p, factor)
        sol = _run_interruptibly(solver, cb, lay.join_x(*guess), box, progress, counter, sc.tau)
        stats = solver.stats()
        iterations += int(stats.get("iter_count", 0))
        status = str(stats.get("return_status", "unknown"))
        dt_s, u_s, v_s = lay.split_x(np.asarray(sol["x"]).ravel())
        dt_s = np.maximum(dt_s, 0.0)  # rounding in the relaxed bound can leave -1e-24
        ok, status = _accept(status, sc, dt_s, u_s, v_s, float(settings.tol))
        if ok:
            break

    piece_durations = dt_s * sc.tau
    seg_t = piece_durations.sum(axis=1)
    return NlpResult(
        success=ok,
        status=status,
        iterations=iterations,
        segment_durations=seg_t,
        piece_durations=piece_durations,
        thrust=u_s * amax,
        waypoint_velocities=v_s * sc.vel_scale,
        waypoints=w,
        total_time=float(seg_t.sum()),
        solve_seconds=time.perf_counter() - t_start,
    )


@dataclass(frozen=True)
class _Scaled:
    """The problem non-dimensionalised: accel_max → 1 and the typical (geometric-mean) segment
    length → 1, so that times scale by ``tau``, speeds by ``vel_scale``."""

    tau: float
    vel_scale: float
    ws: np.ndarray  # waypoints relative to the first
    gs: np.ndarray  # gravity
    caps: np.ndarray  # speed caps
    d: np.ndarray  # segment lengths

    @staticmethod
    def of(w: np.ndarray, amax: float, g: np.ndarray, cap: np.ndarray) -> _Scaled:
        seg_len = np.linalg.norm(np.diff(w, axis=0), axis=1)
        length = float(np.exp(np.mean(np.log(seg_len))))
        vel_scale = np.sqrt(length * amax)
        return _Scaled(
            tau=np.sqrt(length / amax),
            vel_scale=vel_scale,
            ws=(w - w[0]) / length,
            gs=g / amax,
            caps=cap / vel_scale,
            d=seg_len / length,
        )


@dataclass(frozen=True)
class _Box:
    """The NLP's parameters and bounds on its variables and constraints.

    Durations ≥ ``_DT_MIN``; thrust components in [-1, 1] (implied by the norm, but it keeps IPOPT's
    steps sane); waypoint velocities free except the fixed ends and the stops (cap 0), which are fixed
    by bounds rather than by a degenerate ``‖v‖² ≤ 0``.
    """

    has_caps: bool
    params: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray

    @staticmethod
    def of(sc: _Scaled, p: int, v_start: np.ndarray, v_end: np.ndarray) -> _Box:
        n = len(sc.ws)
        m = n - 1
        interior_caps = sc.caps[1:-1]
        has_caps = bool(np.any(np.isfinite(interior_caps) & (interior_caps > 0)))
        params = np.concatenate([sc.ws.ravel(), sc.gs, 1.0 / sc.d, 1.0 / np.sqrt(sc.d)])
        vlo = np.full((n, 3), -np.inf)
        vhi = np.full((n, 3), np.inf)
        vlo[0] = vhi[0] = v_start
        vlo[-1] = vhi[-1] = v_end
        stop = np.flatnonzero(sc.caps == 0)
        stop = stop[(stop > 0) & (stop < n - 1)]
        vlo[stop] = vhi[stop] = 0.0
        lay = _Layout(n, p, has_caps)
        lbx = lay.join_x(np.full((m, p), _DT_MIN), -np.ones((m, p, 3)), vlo)
        ubx = lay.join_x(np.full((m, p), np.inf), np.ones((m, p, 3)), vhi)
        lbg = np.concatenate([np.zeros(6 * m), np.full(m * p, -np.inf)])
        ubg = np.concatenate([np.zeros(6 * m), np.ones(m * p)])
        if has_caps:
            capped = np.isfinite(sc.caps) & (sc.caps > 0)
            capped[0] = capped[-1] = False  # the ends are fixed by bounds
            inv_cap2 = np.where(capped, 1.0 / np.where(capped, sc.caps, 1.0) ** 2, 0.0)
            params = np.concatenate([params, inv_cap2])
            lbg = np.concatenate([lbg, np.full(n, -np.inf)])
            ubg = np.concatenate([ubg, np.where(capped, 1.0, np.inf)])
        return _Box(has_caps, params, lbx, ubx, lbg, ubg)


def _run_interruptibly(
    solver: Any,
    cb: _Progress,
    x0: np.ndarray,
    box: _Box,
    progress: ProgressCallback | None,
    counter: list[int],
    tau: float,
) -> Any:
    """One IPOPT run from ``x0``, with the progress callback armed and Ctrl-C honoured."""
    while True:
        with _SigintDuringSolve() as sigint:
            cb.arm(progress, counter, box.lbg, box.ubg, tau, sigint)
            try:
                sol = solver(x0=x0, p=box.params, lbx=box.lbx, ubx=box.ubx, lbg=box.lbg, ubg=box.ubg)
            finally:
                error = cb.disarm()
        if error is not None:
            raise error
        if not sigint.requested:
            return sol
        # Ctrl-C during the run: the default handler raises KeyboardInterrupt here, and no result is
        # returned. A handler that returns did not ask for an interruption: run the attempt again.
        sigint.reraise()


def _accept(
    status: str, sc: _Scaled, dt_s: np.ndarray, u_s: np.ndarray, v_s: np.ndarray, tol: float
) -> tuple[bool, str]:
    """Whether IPOPT converged and its pieces, re-integrated, meet the waypoints (never trust a
    converged flag blindly): relative misses at most ``max(_ACCEPT_MISS, 10 tol)``."""
    if status not in _CONVERGED:
        return False, status
    pos_miss, vel_miss = _segment_residuals(sc.ws, sc.gs, dt_s, u_s, v_s)
    worst_pos = float(np.max(pos_miss / sc.d))
    worst_vel = float(np.max(vel_miss / np.sqrt(sc.d)))
    if max(worst_pos, worst_vel) > max(_ACCEPT_MISS, 10 * tol):
        rejected = f"; rejected: relative waypoint miss {worst_pos:.3g}, velocity miss {worst_vel:.3g}"
        return False, status + rejected
    return True, status
