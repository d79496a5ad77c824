"""The direct method: minimum time under :class:`~tofly.Limits`, where the exact solve breaks a limit.

Model: ``r' = v``, ``v' = u + g`` with ``‖u‖ ≤ A``, the tilt cone ``u·e ≥ ‖u‖ cos θ`` (``e = −g/‖g‖``),
``‖v‖ ≤ V``, ``v·e ≤ c``, ``−v·e ≤ d``, ``‖u̇‖ ≤ J`` and, with ``hover_ends``, ``u(0) = u(T) = −g``.
None of the limits involves the position and the dynamics are linear, so with the flight's time grid
fixed, feasibility is a second-order cone programme (math.md, "Limits beyond the ball"). Only the
durations are non-convex; they are found by an outer search.

The restriction
---------------
The thrust is continuous and piecewise linear in time, with nodes ``u_j`` at the grid times. Every
feasible point of the cone programme is then a trajectory that meets every limit at every instant:

- the thrust ball and the tilt cone are convex, so nodes inside them keep every ramp inside;
- the thrust rate of a ramp is constant, ``‖u_{j+1} − u_j‖ / h``;
- on a ramp the velocity is a quadratic curve, inside the convex hull of its Bézier control points
  ``v_j``, ``v_j + h (u_j + g)/2`` and ``v_{j+1}``; the speed ball and the climb and descent half-spaces
  are convex, so bounding those three points bounds the whole curve.

So its time is an upper bound on the true minimum, which it approaches as the grid is refined.

Least peak
----------
At a fixed time grid the programme minimises a scale ``t`` with ``‖u_j‖ ≤ t A``, thrust rates
``≤ t J`` and, inside the flight, speeds ``≤ t V``, climb ``≤ t c``, descent ``≤ t d`` and waypoint
speeds ``≤ t`` cap. The tilt cone, the hover ends, the boundary states and the velocity limits at the
two boundary nodes (and the first and last ramps' mid points) are hard: the boundary velocities are
data that may sit exactly on a limit, where a scaled limit would pin ``m`` at 1. The limits can be
met on that grid exactly when ``m = min t ≤ 1``; a grid that cannot meet the hard ones at all is
reported infeasible (``m = inf``). A pure feasibility programme fails numerically near the boundary
(math.md, "An independent reference for tests"), and so do hard limits where they are what binds.

Scaling
-------
With a time unit ``τ`` (the flight time for two points), the acceleration unit ``A`` and a velocity
unit ``V_s`` (:func:`velocity_unit`), the variables are ``W = u/A``, ``Ṽ = v/V_s`` and
``R̃ = (r − r_0)/(V_s τ)``; the thrust enters the scaled dynamics with the weight ``c = A τ / V_s``.
Every entry is then O(1) at any physical size, on quick flights and on long slow cruises alike.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from .errors import SolverError
from .limits import Limits
from .tracking import SETTLE_TIMES
from .trajectory import RampThrustTrajectory
from .verify import verify, verify_limits

__all__ = ["Certificate", "Grid", "LeastPeak", "least_peak", "min_time", "relaxed_peak", "steer_direct"]

#: Clarabel's gap and feasibility tolerances. The least-peak value is used to 1e-6 (the search's
#: margin, below), so 1e-9 leaves three orders to spare; tighter tolerances end ``AlmostSolved``.
_SOLVER_TOL = 1e-9
#: Interior-point iterations at most (a solve takes 15–30).
_SOLVER_MAX_ITER = 200


@dataclass(frozen=True)
class Grid:
    """A flight's time grid and what it must meet.

    Attributes
    ----------
    piece_durations : numpy.ndarray, shape (K,)
        Duration of each thrust ramp, s.
    waypoint_nodes : numpy.ndarray of int, shape (M,)
        Index of the node (0..K) at which each waypoint after the first is passed; the last is K.
    waypoints : numpy.ndarray, shape (M + 1, 3)
        The start and then the waypoint at each of ``waypoint_nodes``, m.
    start_velocity, end_velocity : numpy.ndarray, shape (3,)
    caps : numpy.ndarray, shape (M + 1,)
        Largest speed at each waypoint, m/s (``inf`` for none).
    """

    piece_durations: np.ndarray
    waypoint_nodes: np.ndarray
    waypoints: np.ndarray
    start_velocity: np.ndarray
    end_velocity: np.ndarray
    caps: np.ndarray


@dataclass(frozen=True)
class LeastPeak:
    """The least-peak programme's answer on one grid.

    Attributes
    ----------
    peak : float
        ``m``: the smallest scale of the limits that the grid can meet (feasible when ``m ≤ 1``).
    thrust : numpy.ndarray, shape (K + 1, 3)
        The thrust at each node, m/s² (None when the solver failed).
    status : str
        Clarabel's status.
    """

    peak: float
    thrust: np.ndarray | None
    status: str


class _Rows:
    """Triplets of ``A`` and entries of ``b`` for ``A x + s = b``, one cone after the other."""

    def __init__(self) -> None:
        self.r: list[np.ndarray] = []
        self.c: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.b: list[np.ndarray] = []
        self.n = 0

    def add(self, n_rows: int, entries: list[tuple], b: object) -> int:
        """Append ``n_rows`` rows; each entry is ``(local row, column, value)``, arrays that broadcast
        together. Returns the first row."""
        first = self.n
        for rows, cols, vals in entries:
            rows, cols, vals = np.broadcast_arrays(
                np.asarray(rows), np.asarray(cols), np.asarray(vals, float)
            )
            self.r.append(rows.ravel() + first)
            self.c.append(cols.ravel())
            self.v.append(vals.ravel())
        self.b.append(np.broadcast_to(np.asarray(b, float), (n_rows,)).copy())
        self.n += n_rows
        return first

    def matrix(self, n_cols: int) -> tuple[sp.csc_matrix, np.ndarray]:
        a = sp.csc_matrix(
            (np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.c))), shape=(self.n, n_cols)
        )
        return a, np.concatenate(self.b)


@dataclass(frozen=True)
class _Programme:
    a: sp.csc_matrix
    b: np.ndarray
    cones: list
    k: int


def velocity_unit(grid: Grid, amax: float, unit: float) -> float:
    """The velocity unit of the scaling: the largest of the boundary speeds and the mean speed over
    the path (floored at 1e-3 accel_max · unit). Scaling velocities by ``accel_max · unit`` instead
    leaves them tiny on a slow, long cruise, where the solver's absolute accuracy then is a relative
    error of 1e-5 on the speed, more than the limits' slack."""
    path = float(np.sum(np.linalg.norm(np.diff(grid.waypoints, axis=0), axis=1)))
    total = float(np.sum(grid.piece_durations))
    speeds = [float(np.linalg.norm(grid.start_velocity)), float(np.linalg.norm(grid.end_velocity))]
    return max(*speeds, path / total if total > 0 else 0.0, 1e-3 * amax * unit)


def _assemble(
    grid: Grid, limits: Limits, gravity: np.ndarray, unit: float, frozen: np.ndarray | None = None
) -> _Programme:
    """The least-peak programme on ``grid`` in clarabel's form; with ``limits.tracking``, the tracking
    error's model and cone appended (:func:`_with_tracking`, the thrust directions frozen at ``frozen``)."""
    amax = limits.accel_max
    delta = grid.piece_durations / unit
    k = len(delta)
    n = k + 1
    gam = gravity / amax
    gnorm = float(np.linalg.norm(gravity))
    up = -gravity / gnorm if gnorm > 0 else np.zeros(3)
    # Columns: t, then W (3n), then Ṽ (3n), then R̃ (3n).
    n_cols = 1 + 9 * n
    j3 = np.arange(3)

    def w(j: np.ndarray) -> np.ndarray:  # (len(j), 3) columns of W_j
        return 1 + 3 * np.asarray(j)[:, None] + j3

    def vv(j: np.ndarray) -> np.ndarray:
        return 1 + 3 * n + 3 * np.asarray(j)[:, None] + j3

    def rr(j: np.ndarray) -> np.ndarray:
        return 1 + 6 * n + 3 * np.asarray(j)[:, None] + j3

    vscale = velocity_unit(grid, amax, unit)
    rscale = vscale * unit
    c = amax * unit / vscale  # the thrust's weight in the scaled dynamics
    rows = _Rows()
    cones: list = []
    pk = np.arange(k)
    loc = np.arange(3 * k).reshape(k, 3)  # local row of each piece's 3 equations
    d = delta[:, None]

    # --- Equalities ---
    eq_start = rows.n
    rows.add(3, [(j3, vv([0])[0], 1.0)], grid.start_velocity / vscale)
    rows.add(3, [(j3, rr([0])[0], 1.0)], 0.0)
    # Velocity over each ramp: Ṽ_{k+1} − Ṽ_k − c δ (W_k + W_{k+1})/2 = c δ γ.
    rows.add(
        3 * k,
        [
            (loc, vv(pk + 1), 1.0),
            (loc, vv(pk), -1.0),
            (loc, w(pk), -c * d / 2),
            (loc, w(pk + 1), -c * d / 2),
        ],
        (c * d * gam).ravel(),
    )
    # Position: R̃_{k+1} − R̃_k − δ Ṽ_k − c δ² (W_k/3 + W_{k+1}/6) = c δ² γ / 2.
    rows.add(
        3 * k,
        [
            (loc, rr(pk + 1), 1.0),
            (loc, rr(pk), -1.0),
            (loc, vv(pk), -d),
            (loc, w(pk), -c * d**2 / 3),
            (loc, w(pk + 1), -c * d**2 / 6),
        ],
        (c * d**2 * gam / 2).ravel(),
    )
    nodes = np.asarray(grid.waypoint_nodes)
    m = len(nodes)
    rows.add(
        3 * m,
        [(np.arange(3 * m).reshape(m, 3), rr(nodes), 1.0)],
        ((grid.waypoints[1:] - grid.waypoints[0]) / rscale).ravel(),
    )
    rows.add(3, [(j3, vv([k])[0], 1.0)], grid.end_velocity / vscale)
    if limits.hover_ends:
        rows.add(3, [(j3, w([0])[0], 1.0)], -gam)
        rows.add(3, [(j3, w([k])[0], 1.0)], -gam)
    cones.append(clarabel.ZeroConeT(rows.n - eq_start))

    # Bézier control points of the velocity: the nodes, and one mid point per ramp,
    # P_k = Ṽ_k + c δ_k (W_k + γ)/2. Each: terms (cols, coefficient) and the constant.
    velocity_points = [
        ([(vv(np.arange(n)), 1.0)], np.zeros((n, 3))),
        ([(vv(pk), 1.0), (w(pk), c * d / 2)], c * d * gam / 2),
    ]
    # The velocity limits scale with t in the interior, so that m crosses 1 smoothly where a velocity
    # limit is what binds (hard limits there leave the search at a feasibility edge where the solver
    # degrades). At the boundary nodes the velocities are data that may sit exactly on a limit (a
    # drone cruising at its top speed), and scaled limits would pin m at 1: there, and at the first
    # and last mid points (which equal them with hover ends), the limits are hard.
    scaled_nodes = np.ones(n)
    scaled_nodes[[0, -1]] = 0.0
    scaled_mids = np.ones(k)
    scaled_mids[[0, -1]] = 0.0
    scaled = [scaled_nodes, scaled_mids]

    # --- Linear inequalities (nonnegative cone): climb, descent, a 90° tilt. ---
    lin_start = rows.n
    for bound, sign in ((limits.max_climb, 1.0), (limits.max_descent, -1.0)):
        if bound is None:
            continue
        for (terms, const), on in zip(velocity_points, scaled, strict=True):
            cnt = const.shape[0]
            at = np.arange(cnt)[:, None]
            # s = bound/vscale (t where scaled, 1 where hard) − sign·e·P ≥ 0.
            ent = [(at, np.zeros((cnt, 1), int), -(bound / vscale) * on[:, None])]
            ent += [(np.repeat(at, 3, 1), cols, sign * np.asarray(coef) * up) for cols, coef in terms]
            rows.add(cnt, ent, (1 - on) * bound / vscale - sign * const @ up)
    if limits.max_tilt is not None and limits.max_tilt >= 90.0:
        rows.add(n, [(np.repeat(np.arange(n)[:, None], 3, 1), w(np.arange(n)), -up)], 0.0)
    if rows.n > lin_start:
        cones.append(clarabel.NonnegativeConeT(rows.n - lin_start))

    # --- Second-order cones, 4 rows each: s = (scale, vector). ---
    def socs(count: int, head: list, body: list, b_body: np.ndarray, b_head: object = 0.0) -> None:
        """``count`` cones; head entries act on row 0, body entries on rows 1..3 (local (count, 3))."""
        loc4 = 4 * np.arange(count)[:, None]
        ent = [(loc4, *e) for e in head] + [(loc4 + 1 + j3, *e) for e in body]
        b = np.zeros((count, 4))
        b[:, 0] = b_head
        b[:, 1:] = b_body
        rows.add(4 * count, ent, b.ravel())
        cones.extend(clarabel.SecondOrderConeT(4) for _ in range(count))

    allj = np.arange(n)
    zcol = np.zeros((n, 1), int)
    zero_b = np.zeros((n, 3))
    socs(n, [(zcol, -1.0)], [(w(allj), -1.0)], zero_b)  # ‖W_j‖ ≤ t
    if limits.max_tilt is not None and limits.max_tilt < 90.0:
        cos_t = math.cos(math.radians(limits.max_tilt))
        socs(n, [(w(allj), -up / cos_t)], [(w(allj), -1.0)], zero_b)  # ‖W‖ ≤ e·W / cos θ
    if limits.max_speed is not None:
        beta = limits.max_speed / vscale
        for (terms, const), on in zip(velocity_points, scaled, strict=True):
            cnt = const.shape[0]
            body = [(cols, -np.asarray(coef)) for cols, coef in terms]
            # ‖P‖ ≤ β t where scaled, ≤ β where hard.
            socs(cnt, [(np.zeros((cnt, 1), int), -beta * on[:, None])], body, const, (1 - on) * beta)
    finite = np.isfinite(grid.caps)
    if np.any(finite):
        cap_nodes = np.concatenate([[0], nodes])[finite]
        cnt = len(cap_nodes)
        on = np.where((cap_nodes == 0) | (cap_nodes == k), 0.0, 1.0)
        cap = grid.caps[finite] / vscale
        socs(
            cnt,
            [(np.zeros((cnt, 1), int), -(cap * on)[:, None])],
            [(vv(cap_nodes), -1.0)],
            np.zeros((cnt, 3)),
            (1 - on) * cap,
        )
    if limits.max_thrust_rate is not None:
        rho = limits.max_thrust_rate * unit / amax * d
        socs(
            k,
            [(np.zeros((k, 1), int), -rho)],
            [(w(pk + 1), -1.0), (w(pk), 1.0)],
            np.zeros((k, 3)),
        )
    a, b = rows.matrix(n_cols)
    prog = _Programme(a, b, cones, k)
    if limits.tracking is not None:
        return _with_tracking(prog, grid, limits, gravity, unit, frozen)
    return prog


def _with_tracking(
    prog: _Programme,
    grid: Grid,
    limits: Limits,
    gravity: np.ndarray,
    unit: float,
    frozen: np.ndarray | None,
) -> _Programme:
    """``prog`` with the tracking error's model (:class:`tofly.tracking.TrackingModel`) and its cone.

    New columns: the model's state ``(e, ė, φ)`` at every node, scaled as ``(e, τ ė, φ/A)`` (``τ`` =
    ``tau_across``, ``A`` = accel_max: every entry O(1)), from the vehicle at hover at the start
    (``e = ė = 0``, ``φ = −(A W_0 + g)``, :mod:`tofly.tracking`); per ramp, the exact
    propagator of the model frozen at the mid thrust of ``frozen`` ((K + 1, 3), m/s²; default hover)
    carries it, with the reference's velocity, acceleration (``A W + g``) and constant jerk, as
    equalities. The cone ``‖e‖ ≤ t · max_tracking_error`` (scaled like the programme's other limits)
    holds at every node, at the middle of every ramp and at :data:`tofly.tracking.SETTLE_TIMES` after the
    end, where the model is frozen at hover and the reference at rest (the error's rate and the thrust's error
    jump by the reference's last velocity and acceleration there).
    """
    model = limits.tracking
    bound = limits.max_tracking_error
    assert model is not None and bound is not None
    amax, k = limits.accel_max, prog.k
    n = k + 1
    vs = velocity_unit(grid, amax, unit)
    h = np.asarray(grid.piece_durations, float)
    hover = -np.asarray(gravity, float)
    if frozen is None:
        frozen = np.tile(hover, (n, 1))
    mids = 0.5 * (frozen[:-1] + frozen[1:])
    first = prog.a.shape[1]
    scale = np.repeat([1.0, model.tau_across, 1.0 / amax], 3)

    def xi(s: int, j: int) -> int:
        return first + 9 * j + s

    def w(ax: int, j: int) -> int:  # the programme's columns: t, W (3n), Ṽ (3n), R̃ (3n)
        return 1 + 3 * j + ax

    def v(ax: int, j: int) -> int:
        return 1 + 3 * n + 3 * j + ax

    rows: list[list[tuple[int, float]]] = []
    rhs: list[float] = []

    def affine(m: np.ndarray, r: int, p: int, hp: float) -> tuple[list[tuple[int, float]], float]:
        """Row ``r`` of ``m (ξ_p, v_p, a_p, j_p)`` in the programme's variables, and its constant."""
        e = [(xi(s, p), m[r, s] / scale[s]) for s in range(9)]
        const = 0.0
        if hp > 0:
            for ax in range(3):
                jm = m[r, 15 + ax] / hp
                e += [(v(ax, p), m[r, 9 + ax] * vs), (w(ax, p), amax * (m[r, 12 + ax] - jm))]
                e += [(w(ax, p + 1), amax * jm)]
                const += m[r, 12 + ax] * gravity[ax]  # a_ref = A W + g
        return e, const

    for s in range(9):  # e = ė = 0; φ/A + W_0 = −g/A (the vehicle's thrust at hover)
        rows.append([(xi(s, 0), 1.0)] + ([(w(s - 6, 0), 1.0)] if s >= 6 else []))
        rhs.append(-gravity[s - 6] / amax if s >= 6 else 0.0)
    for p in range(k):
        m = model.step(mids[p], float(h[p]))
        for s in range(9):
            e, const = affine(m, s, p, float(h[p]))
            rows.append([(xi(s, p + 1), 1.0)] + [(c, -scale[s] * x) for c, x in e])
            rhs.append(scale[s] * const)
    n_eq = len(rows)
    cones = 0

    def cone(parts: list[tuple[list[tuple[int, float]], float]]) -> None:
        nonlocal cones
        rows.append([(0, -bound)])
        rhs.append(0.0)
        for e, const in parts:
            rows.append([(c, -x) for c, x in e])
            rhs.append(const)
        cones += 1

    for j in range(n):
        cone([([(xi(ax, j), 1.0)], 0.0) for ax in range(3)])
    for p in range(k):
        m = model.step(mids[p], float(h[p]) / 2)
        cone([affine(m, ax, p, float(h[p])) for ax in range(3)])
    # After the end the reference is at rest at hover: ė = v − v_ref and φ (the thrust's error) jump by
    # the reference's last velocity and acceleration, ``Ṽ_K`` and ``A W_K + g``.
    for after in SETTLE_TIMES:
        m = model.step(hover, float(after))
        parts = []
        for ax in range(3):
            e, _ = affine(m, ax, k, 0.0)
            e += [(v(a2, k), m[ax, 3 + a2] * vs) for a2 in range(3)]
            e += [(w(a2, k), m[ax, 6 + a2] * amax) for a2 in range(3)]
            parts.append((e, float(m[ax, 6:9] @ gravity)))
        cone(parts)
    r = [i for i, row in enumerate(rows) for _ in row]
    c = [col for row in rows for col, _ in row]
    x = [val for row in rows for _, val in row]
    extra = sp.csc_matrix((x, (r, c)), shape=(len(rows), first + 9 * n))
    a = sp.vstack([sp.hstack([prog.a, sp.csc_matrix((prog.a.shape[0], 9 * n))]), extra]).tocsc()
    b = np.concatenate([prog.b, np.array(rhs)])
    more = [clarabel.ZeroConeT(n_eq)] + [clarabel.SecondOrderConeT(4) for _ in range(cones)]
    return _Programme(a, b, list(prog.cones) + more, k)


def least_peak(
    grid: Grid, limits: Limits, gravity: np.ndarray, unit: float, frozen: np.ndarray | None = None
) -> LeastPeak:
    """Solve the least-peak programme on ``grid`` (``unit``: the time unit of the scaling, s; ``frozen``:
    with ``limits.tracking``, the (K + 1, 3) thrust the model's directions are frozen at, default hover)."""
    # Without a frozen thrust, the four arguments of old (benches/probe_error_cone.py wraps _assemble).
    if frozen is None:
        prog = _assemble(grid, limits, gravity, unit)
    else:
        prog = _assemble(grid, limits, gravity, unit, frozen)
    q = np.zeros(prog.a.shape[1])
    q[0] = 1.0
    sol = _solver(prog.a, prog.b, prog.cones, q).solve()
    status = str(sol.status)
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        # The tilt cone and the hover ends are not scaled by t: the grid cannot meet them at all.
        return LeastPeak(math.inf, None, status)
    if not _accurate(sol):
        return LeastPeak(math.nan, None, status)
    x = np.asarray(sol.x)
    thrust = x[1 : 1 + 3 * (prog.k + 1)].reshape(prog.k + 1, 3) * limits.accel_max
    return LeastPeak(float(x[0]), thrust, status)


def check_status(result: LeastPeak, what: str) -> None:
    """Raise SolverError unless clarabel solved the programme or proved it infeasible."""
    if math.isnan(result.peak):
        raise SolverError(
            f"the direct method's cone programme failed ({what}): clarabel says {result.status}"
        )


# --- Two points: the least time with m ≤ 1 ---------------------------------------------------------

#: The search aims at ``m ≤ 1 − PEAK_MARGIN``, so that every t-scaled limit keeps this relative slack
#: for the exact polish of the boundary states (a correction of the solver's ~1e-9 residuals). It
#: costs about half of it in time.
PEAK_MARGIN = 1e-6
#: Ramps of the coarse scan and of the fine grid (a multiple of it, so that the fine grid contains
#: the coarse one and a coarse-feasible time stays feasible), and the rounds of refinement at the
#: thrust's kinks after it (:func:`refine`).
COARSE_PIECES, PIECES, REFINEMENTS = 12, 48, 2
#: The final bracket's relative width, and how close to the target a feasible end's peak may stop it
#: (``m`` changes by O(1) per unit of ``ln T``, so either puts the time within about 1e-7 of the
#: grid's least).
TIME_RTOL, PEAK_TOL = 1e-7, 1e-7
#: The widths of the bracket before each refinement (the kinks need only be roughly placed).
_ROUGH_RTOL = (1e-3, 1e-4)
#: Scan steps at most (each grows T by 3 % to 50 %: from the lower bound to at least 7000 times it).
_MAX_SCAN = 300


@dataclass(frozen=True)
class Certificate:
    """How close a limited trajectory's time is to the true minimum.

    Attributes
    ----------
    lower_bound : float
        A proven lower bound on the minimum time, s: the exact, certified minimum with the thrust ball
        alone (every trajectory within the limits is also one within the ball).
    infeasible_at : float or None
        A time proven unreachable within the limits by the relaxation (:func:`relaxed_peak`), s, or
        None. Unless the reachable times have a gap below it, the minimum lies in
        ``[infeasible_at, duration]``.
    pieces : int
        Ramps of the final grid.
    """

    lower_bound: float
    infeasible_at: float | None
    pieces: int


def kinematic_bound(displacements: np.ndarray, limits: Limits, gravity: np.ndarray) -> float:
    """A proven lower bound on the time to fly the (M, 3) ``displacements`` one after the other: each
    takes at least its length over ``max_speed``, its rise over ``max_climb`` and its drop over
    ``max_descent`` (a mean velocity is within every convex velocity limit)."""
    d = np.atleast_2d(displacements)
    gnorm = float(np.linalg.norm(gravity))
    rise = d @ (-gravity / gnorm) if gnorm > 0 else np.zeros(len(d))
    each = np.zeros(len(d))
    if limits.max_speed is not None:
        each = np.maximum(each, np.linalg.norm(d, axis=1) / limits.max_speed)
    if limits.max_climb is not None:
        each = np.maximum(each, rise / limits.max_climb)
    if limits.max_descent is not None:
        each = np.maximum(each, -rise / limits.max_descent)
    return float(np.sum(each))


def _two_point_grid(
    r0: np.ndarray, v0: np.ndarray, rf: np.ndarray, vf: np.ndarray, T: float, fractions: np.ndarray
) -> Grid:
    """Ramps of durations ``T · fractions`` (the fractions sum to 1) from ``(r0, v0)`` to ``(rf, vf)``."""
    k = len(fractions)
    return Grid(T * fractions, np.array([k]), np.stack([r0, rf]), v0, vf, np.full(2, math.inf))


def uniform(k: int) -> np.ndarray:
    """``k`` equal fractions of the flight."""
    return np.full(k, 1.0 / k)


def refine(fractions: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    """Split the ramps next to the thrust's sharpest kinks into three (a grid that contains the old one).

    A kink at node j is the change of the thrust's slope there, weighted by the local spacing: about
    how far the true thrust strays from a straight ramp. The ramps on either side of every kink above
    5 % of the largest one are split, at most half of all ramps; a smooth thrust is left as it is.
    """
    h = fractions
    slope = np.diff(thrust, axis=0) / h[:, None]
    kink = np.linalg.norm(np.diff(slope, axis=0), axis=1) * (h[:-1] + h[1:]) / 2
    if kink.size == 0 or not np.any(kink > 0):
        return fractions
    score = np.zeros(len(h))
    score[:-1] = np.maximum(score[:-1], kink)
    score[1:] = np.maximum(score[1:], kink)
    chosen = np.argsort(-score)[: len(h) // 2]
    chosen = chosen[score[chosen] >= 0.05 * score.max()]
    split = np.zeros(len(h), bool)
    split[chosen] = True
    parts = np.where(split, 3, 1)
    return np.repeat(h / parts, parts)


def _illinois(
    lo: float,
    f_lo: float,
    hi: float,
    f_hi: float,
    res_hi: LeastPeak,
    peak: Callable[[float], LeastPeak],
    rtol: float = 0.0,
) -> tuple[float, LeastPeak]:
    """Narrow ``[lo, hi]`` (infeasible, feasible) by the Illinois method on ``f = m − target``
    (regula falsi, halving the weight of an end kept twice) until it is ``rtol`` (default
    :data:`TIME_RTOL`) of ``hi`` wide, or ``m(hi)`` is within :data:`PEAK_TOL` of the target."""
    target = 1.0 - PEAK_MARGIN
    rtol = rtol or TIME_RTOL
    side = 0
    while hi - lo > rtol * hi and f_hi < -PEAK_TOL:
        mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if math.isfinite(f_lo) else 0.5 * (lo + hi)
        mid = min(max(mid, lo + 0.01 * (hi - lo)), hi - 0.01 * (hi - lo))
        res = peak(mid)
        f = res.peak - target
        if f <= 0:
            hi, f_hi, res_hi = mid, f, res
            if side == 1:
                f_lo /= 2
            side = 1
        else:
            lo, f_lo = mid, f
            if side == -1:
                f_hi /= 2
            side = -1
    return hi, res_hi


def min_time(
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    limits: Limits,
    gravity: np.ndarray,
    lower_bound: float,
    pieces: int = PIECES,
    refinements: int = REFINEMENTS,
) -> tuple[float, LeastPeak, np.ndarray]:
    """The least time at which the ramps meet the limits, the programme's answer there, and the grid
    (fractions of the flight).

    A scan on :data:`COARSE_PIECES` ramps from ``lower_bound`` upwards, with steps of 3 % to 50 %
    (larger while ``m`` is far above 1), finds the first feasible time; the set of reachable times
    need not be an interval, so the scan starts at the proven bound and never bisects across a wide
    bracket. The bracket is then narrowed on ``pieces`` equal ramps by the Illinois method on
    ``m(T) − 1``. Each of ``refinements`` rounds then splits the ramps at the thrust's kinks
    (:func:`refine`; the finer grid contains the coarser, so the time found stays feasible), steps
    back until infeasible and narrows again.
    """
    target = 1.0 - PEAK_MARGIN

    def peak(T: float, frac: np.ndarray) -> LeastPeak:
        res = least_peak(_two_point_grid(r0, v0, rf, vf, T, frac), limits, gravity, T)
        # A numerical failure is taken as "not feasible here": the search goes on, and whatever it
        # returns is verified.
        return res if not math.isnan(res.peak) else dataclasses.replace(res, peak=math.inf)

    coarse = uniform(min(COARSE_PIECES, pieces))
    lo, hi = 0.0, lower_bound
    for _ in range(_MAX_SCAN):
        m = peak(hi, coarse).peak
        if m <= target:
            break
        # An infeasible grid says nothing of how far the next window is: 3 % steps. A finite m far
        # above 1 allows longer ones.
        lo, hi = hi, hi * (min(max(math.sqrt(m), 1.03), 1.5) if math.isfinite(m) else 1.03)
    else:
        raise SolverError(f"the direct method found no feasible time up to {hi:.6g} s")
    frac = uniform(pieces)
    fine_hi = peak(hi, frac)
    if fine_hi.peak > target:  # not nested (pieces not a multiple of the coarse grid): scan on
        for _ in range(_MAX_SCAN):
            lo, hi = hi, hi * 1.03
            fine_hi = peak(hi, frac)
            if fine_hi.peak <= target:
                break
    # The fine grid may meet the limits earlier than the coarse scan did: step back.
    while lo > 0:
        fine_lo = peak(lo, frac)
        if fine_lo.peak > target:
            break
        hi, fine_hi = lo, fine_lo
        lo = lo / 1.03 if lo / 1.03 > lower_bound else 0.0
    if lo == 0:
        lo = lower_bound
        at_bound = peak(lo, frac)
        if at_bound.peak <= target:
            return lo, at_bound, frac
    f_lo = peak(lo, frac).peak - target
    rough = _ROUGH_RTOL[0] if refinements else 0.0
    hi, res = _illinois(lo, f_lo, hi, fine_hi.peak - target, fine_hi, lambda T: peak(T, frac), rough)

    def narrow(hi: float, res: LeastPeak, frac: np.ndarray, rtol: float) -> tuple[float, LeastPeak]:
        """From a feasible ``hi``: step back until infeasible, then Illinois to ``rtol``."""
        step = 1e-4 * hi
        lo = max(hi - step, lower_bound)
        at_lo = peak(lo, frac)
        while at_lo.peak <= target and lo > lower_bound:
            hi, res, step = lo, at_lo, 4 * step
            lo = max(hi - step, lower_bound)
            at_lo = peak(lo, frac)
        if at_lo.peak <= target:
            return lo, at_lo
        return _illinois(lo, at_lo.peak - target, hi, res.peak - target, res, lambda T: peak(T, frac), rtol)

    precise = not refinements
    for round_ in range(refinements):
        assert res.thrust is not None
        finer = refine(frac, res.thrust)
        if len(finer) == len(frac):
            break
        at_hi = peak(hi, finer)
        if at_hi.peak > target:  # pragma: no cover - nested grids keep feasibility
            break
        frac = finer
        precise = round_ == refinements - 1
        rough = 0.0 if precise else _ROUGH_RTOL[min(round_ + 1, len(_ROUGH_RTOL) - 1)]
        hi, res = narrow(hi, at_hi, frac, rough)
    if not precise:
        hi, res = narrow(hi, res, frac, 0.0)
    return hi, res, frac


# --- A proof that a time is too short: the relaxation --------------------------------------------

#: A relaxed peak above ``1 + RELAXED_MARGIN`` proves the time infeasible: a thousand times the
#: solver's tolerance, so that its inaccuracy cannot fake the proof.
RELAXED_MARGIN = 1e-6
#: Fractions below the found time tried in turn for the proof.
PROOF_FRACTIONS = (1e-3, 1e-2, 1e-1)


def relaxed_peak(
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    T: float,
    limits: Limits,
    gravity: np.ndarray,
    k: int,
) -> float:
    """A lower bound on the least peak of ANY thrust history over ``[0, T]`` (not only ramps).

    On each of ``k`` equal pieces of (scaled) length ``δ``, whatever the thrust ``w(σ)`` in the scaled
    control set ``U_t = {‖w‖ ≤ t, tilt cone}`` (a convex cone cut by a ball), its moments
    ``m0 = ∫ w``, ``m1 = ∫ (δ − σ) w`` and ``δ m0 − m1 = ∫ σ w`` lie in ``δ U_t``, ``(δ²/2) U_t`` and
    ``(δ²/2) U_t``, and they alone fix the node states: ``Ṽ⁺ = Ṽ + m0 + δ γ``,
    ``R̃⁺ = R̃ + δ Ṽ + m1 + δ² γ/2``. A thrust rate of at most ``t J`` keeps consecutive piece means
    within ``t J δ`` (so ``‖m0⁺ − m0‖ ≤ t J δ²``), and hover ends keep the first and last means within
    ``t J δ/2`` of hover. The velocity limits are kept at the nodes only. Every one of these is a
    necessary condition, so the programme's ``m`` is at most the true least peak: ``m > 1`` proves
    that no trajectory within the limits takes exactly ``T``. (Scaled as the restriction, with the
    thrust's weight ``c`` in the dynamics.) Returns ``inf`` when even the relaxation
    is infeasible (the tilt cone or the hover ends alone cannot be met).
    """
    amax = limits.accel_max
    delta = 1.0 / k
    n = k + 1
    gam = gravity / amax
    gnorm = float(np.linalg.norm(gravity))
    up = -gravity / gnorm if gnorm > 0 else np.zeros(3)
    vscale = max(
        float(np.linalg.norm(v0)),
        float(np.linalg.norm(vf)),
        float(np.linalg.norm(rf - r0)) / T,
        1e-3 * amax * T,
    )  # as velocity_unit
    rscale = vscale * T
    c = amax * T / vscale
    j3 = np.arange(3)
    # Columns: t, M0 (3k), M1 (3k), Ṽ (3n), R̃ (3n).
    n_cols = 1 + 6 * k + 6 * n

    def col(base: int, j: np.ndarray) -> np.ndarray:
        return base + 3 * np.asarray(j)[:, None] + j3

    m0c, m1c, vc, rc = 1, 1 + 3 * k, 1 + 6 * k, 1 + 6 * k + 3 * n
    pk = np.arange(k)
    loc = np.arange(3 * k).reshape(k, 3)
    rows = _Rows()
    cones: list = []
    rows.add(3, [(j3, col(vc, [0])[0], 1.0)], v0 / vscale)
    rows.add(3, [(j3, col(rc, [0])[0], 1.0)], 0.0)
    # Scaled moments: μ0 = m0/δ and μ1 = 2 m1/δ², so that μ0, μ1 and 2 μ0 − μ1 lie in U_t.
    rows.add(
        3 * k,
        [(loc, col(vc, pk + 1), 1.0), (loc, col(vc, pk), -1.0), (loc, col(m0c, pk), -c * delta)],
        np.tile(c * delta * gam, k),
    )
    rows.add(
        3 * k,
        [
            (loc, col(rc, pk + 1), 1.0),
            (loc, col(rc, pk), -1.0),
            (loc, col(vc, pk), -delta),
            (loc, col(m1c, pk), -c * delta**2 / 2),
        ],
        np.tile(c * delta**2 * gam / 2, k),
    )
    rows.add(3, [(j3, col(rc, [k])[0], 1.0)], (rf - r0) / rscale)
    rows.add(3, [(j3, col(vc, [k])[0], 1.0)], vf / vscale)
    cones.append(clarabel.ZeroConeT(rows.n))
    lin = rows.n
    allv = np.arange(n)
    # The velocity limits at the nodes, and on each piece's mean velocity (R̃⁺ − R̃)/δ: the mean of
    # velocities inside a convex set is inside it.
    for bound, sign in ((limits.max_climb, 1.0), (limits.max_descent, -1.0)):
        if bound is not None:
            rows.add(
                n,
                [
                    (allv[:, None], np.zeros((n, 1), int), -bound / vscale),
                    (np.repeat(allv[:, None], 3, 1), col(vc, allv), sign * up),
                ],
                0.0,
            )
            rows.add(
                k,
                [
                    (pk[:, None], np.zeros((k, 1), int), -bound * delta / vscale),
                    (np.repeat(pk[:, None], 3, 1), col(rc, pk + 1), sign * up),
                    (np.repeat(pk[:, None], 3, 1), col(rc, pk), -sign * up),
                ],
                0.0,
            )
    moments = [[(col(m0c, pk), 1.0)], [(col(m1c, pk), 1.0)], [(col(m0c, pk), 2.0), (col(m1c, pk), -1.0)]]
    tilt = limits.max_tilt
    if tilt is not None and tilt >= 90.0:
        for terms in moments:
            rows.add(k, [(np.repeat(pk[:, None], 3, 1), c, -coef * up) for c, coef in terms], 0.0)
    if rows.n > lin:
        cones.append(clarabel.NonnegativeConeT(rows.n - lin))

    def socs(count: int, head: list, body: list, b_body: np.ndarray) -> None:
        loc4 = 4 * np.arange(count)[:, None]
        ent = [(loc4, c, v) for c, v in head] + [(loc4 + 1 + j3, c, v) for c, v in body]
        b = np.zeros((count, 4))
        b[:, 1:] = b_body
        rows.add(4 * count, ent, b.ravel())
        cones.extend(clarabel.SecondOrderConeT(4) for _ in range(count))

    zk = np.zeros((k, 1), int)
    for terms in moments:
        socs(k, [(zk, -1.0)], [(c, -coef) for c, coef in terms], np.zeros((k, 3)))
        if tilt is not None and tilt < 90.0:
            cos_t = math.cos(math.radians(tilt))
            socs(
                k,
                [(c, -coef * up / cos_t) for c, coef in terms],
                [(c, -coef) for c, coef in terms],
                np.zeros((k, 3)),
            )
    if limits.max_speed is not None:
        beta = limits.max_speed / vscale
        socs(n, [(np.zeros((n, 1), int), -beta)], [(col(vc, allv), -1.0)], np.zeros((n, 3)))
        socs(k, [(zk, -beta * delta)], [(col(rc, pk + 1), -1.0), (col(rc, pk), 1.0)], np.zeros((k, 3)))
    if limits.max_thrust_rate is not None:
        rho = limits.max_thrust_rate * T / amax
        if k > 1:
            socs(
                k - 1,
                [(zk[:-1], -rho * delta)],
                [(col(m0c, pk[1:]), -1.0), (col(m0c, pk[:-1]), 1.0)],
                np.zeros((k - 1, 3)),
            )
        if limits.hover_ends:
            ends = np.array([0, k - 1])
            socs(
                2, [(np.zeros((2, 1), int), -rho * delta / 2)], [(col(m0c, ends), -1.0)], np.tile(gam, (2, 1))
            )
    a, b = rows.matrix(n_cols)
    q = np.zeros(n_cols)
    q[0] = 1.0
    sol = _solver(a, b, cones, q).solve()
    status = str(sol.status)
    if status == "PrimalInfeasible":  # a certificate of infeasibility: a proof as good as m > 1
        return math.inf
    if not _accurate(sol, proof=True):
        return math.nan
    # The dual objective: a lower bound on the programme's minimum (weak duality), so a proof that
    # does not lean on the primal's side of the gap.
    return float(sol.obj_val_dual)


#: What an "AlmostSolved" answer must still reach to be used. clarabel's reduced tolerances (gaps
#: ~1e-5) are far too loose for the polish's 1e-6 of room, but an AlmostSolved that stopped just short
#: is fine: for the restriction (a trajectory), a primal residual of 1e-8 (the polish corrects it) and
#: a gap of 1e-7 (m to well inside its 1e-6 margin); for the relaxation (a proof from the dual
#: objective), a dual residual and gap of 1e-8. Seen on fine grids with every limit: 2e-10 primal,
#: 1.4e-8 dual, 9e-9 gap.
_ALMOST_PRIMAL, _ALMOST_GAP, _ALMOST_DUAL = 1e-8, 1e-7, 1e-8


def _accurate(sol: clarabel.DefaultSolution, proof: bool = False) -> bool:
    """Solved, or AlmostSolved within the tolerances above (the dual's too for a ``proof``)."""
    status = str(sol.status)
    if status == "Solved":
        return True
    if status != "AlmostSolved":
        return False
    gap = abs(sol.obj_val - sol.obj_val_dual)
    if proof:
        return sol.r_dual <= _ALMOST_DUAL and gap <= _ALMOST_DUAL
    return sol.r_prim <= _ALMOST_PRIMAL and gap <= _ALMOST_GAP


def _solver(a: sp.csc_matrix, b: np.ndarray, cones: list, q: np.ndarray) -> clarabel.DefaultSolver:
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = _SOLVER_TOL
    settings.max_iter = _SOLVER_MAX_ITER
    n = a.shape[1]
    return clarabel.DefaultSolver(sp.csc_matrix((n, n)), q, a, b, cones, settings)


def prove_too_short(
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    T: float,
    limits: Limits,
    gravity: np.ndarray,
    k: int,
) -> float | None:
    """The latest of ``T (1 − f)`` for f in :data:`PROOF_FRACTIONS` that :func:`relaxed_peak` proves
    unreachable, or None."""
    for f in PROOF_FRACTIONS:
        t_c = T * (1.0 - f)
        if relaxed_peak(r0, v0, rf, vf, t_c, limits, gravity, k) > 1.0 + RELAXED_MARGIN:
            return t_c
    return None


# --- From the programme's nodes to a verified trajectory -------------------------------------------


def _node_map(h: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """(len(nodes) + 1, K + 1): how each node's thrust (one axis) moves the position at ``nodes`` and the
    final velocity, integrating ramps from rest without gravity."""
    k = len(h)
    eye = np.eye(k + 1)
    v = np.zeros((k + 1, k + 1))  # row j: velocity at node j per unit thrust at each node
    r = np.zeros((k + 1, k + 1))
    for j in range(k):
        v[j + 1] = v[j] + h[j] * (eye[j] + eye[j + 1]) / 2
        r[j + 1] = r[j] + h[j] * v[j] + h[j] ** 2 * (eye[j] / 3 + eye[j + 1] / 6)
    return np.vstack([r[nodes], v[k]])


def ramp_trajectory(
    grid: Grid, thrust: np.ndarray, limits: Limits, gravity: np.ndarray, certificate: Certificate | None
) -> RampThrustTrajectory:
    """The trajectory of the programme's node thrusts, with the boundary states met exactly.

    The solver meets the boundary equations to its tolerance (~1e-9 relative), and the integration of
    its ramps must not inherit that: the smallest correction of the node thrusts (least squares,
    the hover ends held) that makes the exact integration pass every waypoint and end at the end
    velocity is added. It is of the solver's residual's size, well inside the 1e-6 the search keeps
    in hand (:data:`PEAK_MARGIN`).
    """
    h = grid.piece_durations
    nodes = np.concatenate([[0], grid.waypoint_nodes]).astype(np.int64)
    wp_times = np.concatenate([[0.0], np.cumsum(h)])[nodes]
    start_only = np.zeros_like(grid.waypoints)
    start_only[0] = grid.start_velocity  # node_states integrates from the first waypoint's velocity
    draft = RampThrustTrajectory(
        method="direct",
        waypoints=grid.waypoints,
        segment_durations=np.diff(wp_times),
        waypoint_velocities=start_only,
        accel_max=limits.accel_max,
        gravity=gravity,
        piece_durations=h,
        node_thrust=thrust,
        waypoint_nodes=nodes,
        limits=limits,
    )
    r, v = draft.node_states()
    residual = np.vstack([grid.waypoints[1:] - r[nodes[1:]], grid.end_velocity - v[-1]])
    s_map = _node_map(h, nodes[1:])
    free = np.ones(len(thrust), bool)
    if limits.hover_ends:
        free[[0, -1]] = False
    step = np.zeros_like(thrust)
    step[free] = np.linalg.lstsq(s_map[:, free], residual, rcond=None)[0]
    fixed = dataclasses.replace(draft, node_thrust=thrust + step)
    velocities = fixed.node_states()[1][nodes]
    velocities[0], velocities[-1] = grid.start_velocity, grid.end_velocity
    return dataclasses.replace(fixed, waypoint_velocities=velocities, certificate=certificate)


def steer_direct(
    r0: np.ndarray,
    v0: np.ndarray,
    rf: np.ndarray,
    vf: np.ndarray,
    limits: Limits,
    gravity: np.ndarray,
    lower_bound: float,
    pieces: int = PIECES,
    certify: bool = True,
) -> RampThrustTrajectory:
    """The least-time trajectory on ``pieces`` ramps within ``limits``, verified, with its certificate.

    ``lower_bound`` is the exact minimum with the thrust ball alone, which no limited trajectory beats.
    """
    T, res, frac = min_time(r0, v0, rf, vf, limits, gravity, lower_bound, pieces)
    proof = prove_too_short(r0, v0, rf, vf, T, limits, gravity, len(frac)) if certify else None
    if proof is not None and proof <= lower_bound:
        proof = None  # below the proven bound already: it adds nothing
    cert = Certificate(lower_bound=lower_bound, infeasible_at=proof, pieces=len(frac))
    assert res.thrust is not None  # min_time returns solved programmes only
    traj = ramp_trajectory(_two_point_grid(r0, v0, rf, vf, T, frac), res.thrust, limits, gravity, cert)
    # The start velocity is the integration's own start: check the end states and every limit.
    verify(traj, np.full(2, math.inf))
    verify_limits(traj, limits)
    return traj
