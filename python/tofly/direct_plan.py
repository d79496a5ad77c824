"""Through waypoints under :class:`~tofly.Limits`: the segment durations by IPOPT, the answer by the
cone programme.

With the durations fixed, the limits are a cone programme (:mod:`tofly.direct`); the durations are
the only non-convex part. They are optimised by IPOPT (CasADi) on the same restriction, written out:
the thrust ramps, their exact dynamics with the ramp durations ``τ_i / n`` as variables, every limit at
the nodes and at the velocity's Bézier mid points, and ``Σ τ`` as the objective. IPOPT starts from the
plan without limits, its durations stretched by one factor until the cone programme can meet the
limits, and from that programme's own trajectory.

IPOPT's answer is not taken on trust: at its durations the cone programme is solved again, stretched by
the least factor that meets the limits if IPOPT ended a hair outside, and its thrust, polished and
re-integrated, is the trajectory returned (:func:`tofly.direct.ramp_trajectory`). So the answer
always meets every limit; its optimality is IPOPT's, a KKT point of the discretised problem (a local
minimum: the durations are non-convex), which :attr:`~tofly.Trajectory.optimizer` reports.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import casadi as ca
import numpy as np
from scipy.linalg import expm

from .direct import (
    PEAK_MARGIN,
    Certificate,
    Grid,
    LeastPeak,
    check_status,
    least_peak,
    ramp_trajectory,
)
from .errors import SolverError
from .limits import Limits
from .nlp import _Progress, _SigintDuringSolve
from .tracking import CHECK_ATOL, CHECK_RTOL, SETTLE_TIMES, TrackingModel
from .trajectory import OptimizerReport, RampThrustTrajectory, StopReason
from .verify import limit_violation, tracking_violation, verify, verify_limits

__all__ = ["PLAN_PIECES", "plan_direct"]

#: Ramps per segment of a plan under limits.
PLAN_PIECES = 12
#: IPOPT works inside the limits by twice the cone programme's margin, so that the programme at
#: IPOPT's durations has room to meet them.
_IPOPT_MARGIN = 2 * PEAK_MARGIN
#: IPOPT's tolerance and iterations at most.
_IPOPT_TOL, _IPOPT_MAX_ITER = 1e-8, 1000
#: Stretches of the start at most (each by 5 % to 50 %).
_MAX_STRETCH = 400


def plan_direct(
    waypoints: np.ndarray,
    limits: Limits,
    gravity: np.ndarray,
    start_velocity: np.ndarray,
    end_velocity: np.ndarray,
    caps: np.ndarray,
    durations: np.ndarray,
    lower_bound: float,
    pieces_per_segment: int = PLAN_PIECES,
) -> RampThrustTrajectory:
    """The least total time through ``waypoints`` on thrust ramps within ``limits``, verified.

    ``durations``: the segment times of the plan without limits (the start); ``lower_bound``: a proven
    lower bound on the total, kept in the certificate.
    """
    if limits.tracking is not None:
        args = (start_velocity, end_velocity, caps, durations, lower_bound)
        try:
            return _plan_tracked(waypoints, limits, gravity, *args, pieces_per_segment)
        except _TrackingCheckFailed as first:
            # Twice the ramps: the model's directions, frozen per ramp, then vary less along each.
            try:
                return _plan_tracked(waypoints, limits, gravity, *args, 2 * pieces_per_segment)
            except _TrackingCheckFailed:
                raise SolverError(str(first)) from None
    m_seg = len(waypoints) - 1
    ns = pieces_per_segment
    unit = float(np.mean(durations))  # a segment's time: every scaled variable is O(1)
    nodes = ns * np.arange(1, m_seg + 1)
    target = 1.0 - PEAK_MARGIN
    count = 0

    def grid(x: np.ndarray) -> Grid:
        return Grid(np.repeat(x * unit / ns, ns), nodes, waypoints, start_velocity, end_velocity, caps)

    def solve(x: np.ndarray) -> LeastPeak:
        nonlocal count
        res = least_peak(grid(x), limits, gravity, unit)
        count += 1
        # A numerical failure counts as "not feasible here": the stretches go on past it, and what is
        # returned comes from a solved programme, verified.
        return res if not math.isnan(res.peak) else dataclasses.replace(res, peak=math.inf)

    # The start: the plan without limits, stretched until the programme meets them. IPOPT shrinks
    # it again, so the first stretch that fits will do.
    x0 = np.asarray(durations, float) / unit
    start, best = _stretched(x0, solve, "the limits")
    assert best.thrust is not None
    guess = ramp_trajectory(grid(start), best.thrust, limits, gravity, None)

    x_opt, _, status, iterations, inf_du = _ipopt(guess, start, unit, ns, limits, gravity, caps)
    final_x, kept = _restore(x_opt, lambda x: solve(x).peak <= target), False
    if final_x is None or np.sum(final_x) > np.sum(start):
        final_x, kept = start, True  # IPOPT's answer could not be brought inside: the start stands
    final = solve(final_x)
    check_status(final, "a plan's durations")
    assert final.thrust is not None
    stop = _stop_reason(status, kept)
    label = "stretched plan without limits" + (" (IPOPT's answer not kept)" if kept else "")
    report = OptimizerReport(label, iterations, count, inf_du, stop, _IPOPT_TOL, inf_du)
    cert = Certificate(lower_bound=lower_bound, infeasible_at=None, pieces=ns * m_seg)
    traj = dataclasses.replace(
        ramp_trajectory(grid(final_x), final.thrust, limits, gravity, cert), optimizer=report
    )
    verify(traj, caps)
    verify_limits(traj, limits)
    return traj


def _stretched(
    x0: np.ndarray, solve: Callable[[np.ndarray], LeastPeak], what: str
) -> tuple[np.ndarray, LeastPeak]:
    """``x0`` stretched by one factor, grown by the root of the least peak, until the programme meets
    ``what``: the durations and the programme's answer there."""
    target = 1.0 - PEAK_MARGIN
    scale, best = 1.0, solve(x0)
    for _ in range(_MAX_STRETCH):
        if best.peak <= target:
            return x0 * scale, best
        m = best.peak
        scale *= min(max(math.sqrt(m), 1.05), 1.5) if math.isfinite(m) else 1.5
        best = solve(x0 * scale)
    raise SolverError(f"the direct method found no durations that meet {what}")


def _stop_reason(status: str, kept: bool) -> StopReason:
    """How IPOPT stopped (``status``), as the optimizer report says it; not converged if its answer was not
    kept."""
    if status == "Solve_Succeeded" and not kept:
        return StopReason.CONVERGED
    return StopReason.MAX_ITERATIONS if status == "Maximum_Iterations_Exceeded" else StopReason.NO_DESCENT


def _restore(x: np.ndarray, feasible: Callable[[np.ndarray], bool], most: float = 1.01) -> np.ndarray | None:
    """The smallest stretch ``s x`` (``s ≥ 1``, to 1e-7) that is feasible: IPOPT's answer may sit a
    hair outside the programme's limits. None if no stretch up to ``most`` helps."""
    if feasible(x):
        return x
    lo, hi = 1.0, 1.0 + 1e-7
    while not feasible(x * hi):
        if hi >= most:
            return None
        lo, hi = hi, min(1.0 + 10 * (hi - 1.0), most)
    while hi - lo > 1e-7:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(x * mid) else (mid, hi)
    return x * hi


def _ipopt(
    guess: RampThrustTrajectory,
    x_start: np.ndarray,
    unit: float,
    ns: int,
    limits: Limits,
    gravity: np.ndarray,
    caps: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, str, int, float]:
    """IPOPT on the scaled durations and ramps; returns (durations, node thrust (K + 1, 3) m/s², status,
    iterations, dual infeasibility).

    Scaled as the cone programme (:mod:`tofly.direct`): ``W = u/A``, ``Ṽ = v/(A τ)``,
    ``R̃ = (r − r_0)/(A τ²)`` with ``τ = unit``; ramp ``k`` of segment ``i`` lasts ``δ_k = x_i / n``.
    With ``limits.tracking``, the model's state and its bound too (:func:`_tracking_nlp`).
    """
    amax = limits.accel_max
    m_seg = len(x_start)
    k = m_seg * ns
    n = k + 1
    gam = gravity / amax
    gnorm = float(np.linalg.norm(gravity))
    up = ca.DM(-gravity / gnorm if gnorm > 0 else np.zeros(3))
    vscale, rscale = amax * unit, amax * unit * unit
    s = 1.0 - _IPOPT_MARGIN

    sym = ca.MX if limits.tracking is not None else ca.SX
    x = sym.sym("x", m_seg)
    w = sym.sym("W", 3, n)
    v = sym.sym("V", 3, n)
    r = sym.sym("R", 3, n)
    # (1, k): each ramp's duration, x_i / n, on its own segment only (a sparse selection: a dense one
    # couples every ramp with every segment in the derivatives).
    pattern = ca.Sparsity.triplet(k, m_seg, list(range(k)), np.repeat(np.arange(m_seg), ns).tolist())
    delta = ca.mtimes(ca.DM(pattern, 1.0 / ns), x).T
    d = ca.repmat(delta, 3, 1)
    g3 = ca.repmat(ca.DM(gam), 1, k)
    w0, w1, v0, r0 = w[:, :-1], w[:, 1:], v[:, :-1], r[:, :-1]
    eqs = [
        ca.vec(v[:, 1:] - v0 - d * (w0 + w1) / 2 - d * g3),
        ca.vec(r[:, 1:] - r0 - d * v0 - d**2 * (w0 / 3 + w1 / 6) - d**2 * g3 / 2),
    ]
    ineqs: list[ca.SX] = [ca.sum1(w**2).T - s**2]  # ‖W‖ ≤ 1
    if limits.max_tilt is not None:
        ineqs.append(-ca.mtimes(up.T, w).T)  # thrust upwards
        if limits.max_tilt < 90.0:
            cos2 = math.cos(math.radians(limits.max_tilt)) ** 2
            ineqs.append(cos2 * ca.sum1(w**2).T - ca.mtimes(up.T, w).T ** 2)
    mids = v0 + d * (w0 + g3) / 2
    # The boundary nodes' velocities are fixed data (checked before), possibly on a limit: IPOPT's
    # margin s there would make the problem infeasible. Interior nodes and every mid point only.
    points = ca.horzcat(v[:, 1:-1], mids)
    if limits.max_speed is not None:
        beta = limits.max_speed / vscale
        ineqs.append(ca.sum1(points**2).T / beta**2 - s**2)
    if limits.max_climb is not None:
        ineqs.append(ca.mtimes(up.T, points).T / (limits.max_climb / vscale) - s)
    if limits.max_descent is not None:
        ineqs.append(-ca.mtimes(up.T, points).T / (limits.max_descent / vscale) - s)
    if limits.max_thrust_rate is not None:
        rho = limits.max_thrust_rate * unit / amax
        ineqs.append(ca.sum1((w1 - w0) ** 2).T - (s * rho) ** 2 * delta.T**2)
    cap_nodes = np.concatenate([[0], ns * np.arange(1, m_seg + 1)])
    inner = np.isfinite(caps)
    inner[[0, -1]] = False  # the boundary velocities are fixed
    if np.any(inner):
        cap_v = v[:, cap_nodes[inner].tolist()]
        # ‖v‖² ≤ (s cap)²: a zero cap stays a finite constraint.
        ineqs.append(ca.sum1(cap_v**2).T - ca.DM((s * caps[inner] / vscale) ** 2))
    extra, extra0 = sym(0, 1), np.zeros(0)
    if limits.tracking is not None:
        parts = _tracking_nlp(guess, x_start, unit, ns, limits, gravity, w, v, delta, s)
        extra, extra0, t_eqs, t_ineqs = parts
        eqs += t_eqs
        ineqs += t_ineqs
    g_eq = ca.vertcat(*eqs)
    g_in = ca.vertcat(*ineqs)
    z = ca.vertcat(x, ca.vec(w), ca.vec(v), ca.vec(r), extra)
    nlp = {"x": z, "f": ca.sum1(x), "g": ca.vertcat(g_eq, g_in)}
    opts = {
        "print_time": False,
        "ipopt": {
            "tol": _IPOPT_TOL,
            "max_iter": _IPOPT_MAX_ITER,
            "print_level": 0,
            "sb": "yes",
            "honor_original_bounds": "no",
        },
    }
    cb = _Progress(z.numel(), g_eq.numel() + g_in.numel(), 0)
    opts["iteration_callback"] = cb
    solver = ca.nlpsol("tofly_limited_plan", "ipopt", nlp, opts)

    # Bounds: the boundary states and the hover ends as fixed variables; durations positive.
    big = np.inf
    lbx = np.full(z.numel(), -big)
    ubx = np.full(z.numel(), big)
    lbx[:m_seg] = 1e-3 * x_start
    off_w, off_v, off_r = m_seg, m_seg + 3 * n, m_seg + 6 * n

    def fix(offset: int, node: int, value: np.ndarray) -> None:
        lbx[offset + 3 * node : offset + 3 * node + 3] = value
        ubx[offset + 3 * node : offset + 3 * node + 3] = value

    wp = guess.waypoints
    fix(off_v, 0, guess.waypoint_velocities[0] / vscale)
    fix(off_r, 0, np.zeros(3))
    for i, node in enumerate(cap_nodes[1:], start=1):
        fix(off_r, int(node), (wp[i] - wp[0]) / rscale)
    fix(off_v, k, guess.waypoint_velocities[-1] / vscale)
    if limits.hover_ends:
        fix(off_w, 0, -gam)
        fix(off_w, k, -gam)
    lbg = np.concatenate([np.zeros(g_eq.numel()), np.full(g_in.numel(), -big)])
    ubg = np.zeros(g_eq.numel() + g_in.numel())
    pos, vel = guess.node_states()
    z0 = np.concatenate(
        [
            x_start,
            (guess.node_thrust / amax).ravel(),
            (vel / vscale).ravel(),
            ((pos - wp[0]) / rscale).ravel(),
            extra0,
        ]
    )
    counter = [0]
    with _SigintDuringSolve() as sigint:
        cb.arm(None, counter, lbg, ubg, unit, sigint)
        try:
            sol = solver(x0=z0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        finally:
            cb.disarm()
    if sigint.requested:
        sigint.reraise()
        raise KeyboardInterrupt
    stats = solver.stats()
    iters = stats.get("iterations", {})
    inf_du = float(iters["inf_du"][-1]) if iters and iters.get("inf_du") else math.nan
    z_opt = np.asarray(sol["x"]).ravel()
    thrust = z_opt[off_w : off_w + 3 * n].reshape(n, 3) * amax
    status = str(stats.get("return_status", "unknown"))
    return z_opt[:m_seg], thrust, status, int(stats.get("iter_count", 0)), inf_du


# --- Under a bound on the predicted tracking error (Limits.tracking) ------------------------------

#: Refrozen rounds at most after IPOPT (below), while the returned plan fails the check below, and the
#: largest stretch of the durations each may make.
TRACKING_EXTRA_ROUNDS, _TRACKING_MOST_STRETCH = 2, 1.1
#: Longest Runge–Kutta (4th order) step of IPOPT's model of the error, s, at the start's durations; an
#: even number of steps per ramp (its middle is a step's end). The model's fastest rate is about
#: 1/tau_along ≈ 9 1/s on the Crazyflie, so ``|λ h| ≤ 0.72`` and RK4's local error ``|λ h|⁵/120`` is under
#: 2e-3 of the state (tests/planner/test_plan_tracking.py measures 8e-4 over a ramp of 0.1 s in two steps).
#: The survey's longest start ramp, 0.154 s, takes two; four gave the same plan (18.0664 s) and doubled
#: IPOPT's time (4 → 9.6 s). IPOPT only proposes the durations: the cone programme at them holds the exact
#: propagator (:func:`tofly.direct.least_peak`).
_TRACKING_RK_STEP = 0.08
#: Added in quadrature to the mid thrust's norm in IPOPT's model, m/s²: a thrust through zero has no
#: direction (the rates and drag are then those along an arbitrary one, as ``TrackingModel``'s at zero).
_TINY_THRUST = 1e-6


def _error_ramp(model: TrackingModel, gravity: np.ndarray, steps: int) -> ca.Function:
    """The model's state ``(e, ė, ψ)`` (``ψ = φ + a_ref``, as :meth:`TrackingModel.predicted_error`) over
    one thrust ramp by RK4, physical units: ``(y0, u0, u1, v0, h) → (y at the ramp's middle, y at its
    end)``, the reference's thrust ramping from ``u0`` to ``u1`` from the velocity ``v0`` over ``h`` s.
    The lag rates and the rotor drag are those at the ramp's mid thrust, as in the cone programme."""
    y0, u0, u1, v0 = (ca.SX.sym(name, n) for name, n in (("y0", 9), ("u0", 3), ("u1", 3), ("v0", 3)))
    h = ca.SX.sym("h")
    g = ca.DM(gravity)
    um = (u0 + u1) / 2
    mag = ca.sqrt(ca.sumsqr(um) + _TINY_THRUST**2)  # no 0/0 (nor an infinite derivative) at zero thrust
    nv = um / mag
    lo, hi = model.rotor_speed_range
    omega = ca.fmin(ca.fmax(ca.sqrt(mag * model.mass / (model.num_rotors * model.k_eta)), lo), hi)
    drag = -model.drag_gain * model.num_rotors * omega / model.mass
    kp, kd = ca.DM(model.kp), ca.DM(model.kd)

    def rhs(sig: ca.SX, y: ca.SX) -> ca.SX:
        u = u0 + (u1 - u0) * sig
        a = u + g
        vel = v0 + h * ((u0 + g) * sig + (u1 - u0) * sig**2 / 2)
        e, de, psi = y[0:3], y[3:6], y[6:9]
        par = nv * ca.dot(nv, vel)
        dde = psi - a - model.drag_error * de + drag * (model.k_d * (vel - par) + model.k_z * par)
        cmd = a - kp * e - kd * de - psi
        dpsi = cmd / model.tau_across + (1 / model.tau_along - 1 / model.tau_across) * nv * ca.dot(nv, cmd)
        return ca.vertcat(de, dde, dpsi)

    assert steps % 2 == 0, "the ramp's middle is a step's end"
    ys, y, dsig = [], y0, 1.0 / steps
    for i in range(steps):
        sig = i * dsig
        k1 = rhs(sig, y)
        k2 = rhs(sig + dsig / 2, y + h * dsig / 2 * k1)
        k3 = rhs(sig + dsig / 2, y + h * dsig / 2 * k2)
        k4 = rhs(sig + dsig, y + h * dsig * k3)
        y = y + h * dsig / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ys.append(y)
    return ca.Function("tofly_error_ramp", [y0, u0, u1, v0, h], [ys[steps // 2 - 1], ys[-1]])


def _tracking_nlp(
    guess: RampThrustTrajectory,
    x_start: np.ndarray,
    unit: float,
    ns: int,
    limits: Limits,
    gravity: np.ndarray,
    w: ca.MX,
    v: ca.MX,
    delta: ca.MX,
    s: float,
) -> tuple[ca.MX, np.ndarray, list[ca.MX], list[ca.MX]]:
    """The tracking model in :func:`_ipopt`: the new variables (the model's state at nodes 1..K, scaled
    by ``(E, E/τ, A)``), their start (the model run along ``guess``), the equalities (one RK4 ramp,
    :func:`_error_ramp`, each) and ``‖e‖ ≤ s E`` at the nodes, the ramps' middles and over
    :data:`tofly.tracking.SETTLE_TIMES` after the end (the reference at rest at hover: ``ė`` jumps by
    its last velocity, and the model is linear with constant matrices, so its propagator is exact)."""
    model, bound = limits.tracking, limits.max_tracking_error
    assert model is not None and bound is not None
    amax = limits.accel_max
    n = w.shape[1]
    k = n - 1
    scale = np.repeat([bound, bound / unit, amax], 3)
    h0 = np.repeat(np.asarray(x_start, float) * unit / ns, ns)
    ramp = _error_ramp(model, gravity, 2 * max(1, math.ceil(float(np.max(h0)) / (2 * _TRACKING_RK_STEP))))
    y = ca.MX.sym("Y", 9, k)
    u = amax * w
    vel = amax * unit * v
    hs = unit * delta
    sc = ca.DM(scale)
    dsc = ca.DM(np.diag(scale))

    # The state at each ramp's start; at the first, the vehicle at hover: e = ė = 0 and ψ = 0.
    before = ca.horzcat(ca.DM.zeros(9), ca.mtimes(dsc, y[:, :-1]))
    mid, end = ramp.map(k)(before, u[:, :-1], u[:, 1:], vel[:, :-1], hs)
    eqs = [ca.vec(ca.mtimes(ca.DM(np.diag(1 / scale)), end) - y)]
    ineqs = [ca.sum1((mid[0:3, :] / bound) ** 2).T - s**2, ca.sum1(y[0:3, :] ** 2).T - s**2]
    # At rest ψ = φ, and the model on (e, ė, φ) is the top left of its generator.
    a9 = model.generator(-np.asarray(gravity, float))[:9, :9]
    after = y[:, -1] * sc + ca.vertcat(ca.DM.zeros(3), vel[:, k], ca.DM.zeros(3))
    rows = np.stack([expm(a9 * t)[0:3] for t in SETTLE_TIMES]).reshape(-1, 9) / bound
    settle = ca.mtimes(ca.DM(rows), after)
    ineqs.append(ca.sum1(ca.reshape(settle, 3, len(SETTLE_TIMES)) ** 2).T - s**2)

    # The start: the same ramps, evaluated along the guess (one after the other).
    thrust = guess.node_thrust
    _, node_vel = guess.node_states()
    y0 = np.zeros((k, 9))
    cur = np.zeros(9)
    for p in range(k):
        cur = np.asarray(ramp(cur, thrust[p], thrust[p + 1], node_vel[p], h0[p])[1]).ravel()
        y0[p] = cur / scale
    return ca.vec(y), y0.ravel(), eqs, ineqs


def _plan_tracked(
    waypoints: np.ndarray,
    limits: Limits,
    gravity: np.ndarray,
    start_velocity: np.ndarray,
    end_velocity: np.ndarray,
    caps: np.ndarray,
    durations: np.ndarray,
    lower_bound: float,
    ns: int,
) -> RampThrustTrajectory:
    """:func:`plan_direct` with ``limits.tracking``.

    The plan within the other limits (:func:`plan_direct`) is the answer if its own-thrust error is within
    the bound. Else it is the start, stretched until the cone
    programme holds the model's bound with the thrust's directions frozen at that plan's. IPOPT then
    optimises the durations with the model in the problem (its state at every node, RK4 over each ramp,
    :func:`_tracking_nlp`; its lag rates and drag at each ramp's mid thrust, which IPOPT varies). The
    cone programme at IPOPT's durations, frozen at IPOPT's thrust and with the exact propagator, gives
    the answer (stretched by the least factor that holds, as :func:`plan_direct`). It is verified as
    every plan, and its error is predicted again with the trajectory's own thrust
    (:meth:`TrackingModel.largest_error`, :data:`tofly.tracking.CHECK_RTOL`); where that fails, the
    programme is refrozen at its own thrust, its bound tightened by the ratio of the two errors and the
    durations stretched to meet it (:data:`TRACKING_EXTRA_ROUNDS`), and then IPOPT's own thrust is the
    answer if it passes every check; else :func:`plan_direct` plans it again on twice the ramps.
    """
    model, bound = limits.tracking, limits.max_tracking_error
    assert model is not None and bound is not None
    plain = dataclasses.replace(limits, tracking=None, max_tracking_error=None)
    m_seg = len(waypoints) - 1
    nodes = ns * np.arange(1, m_seg + 1)
    target = 1.0 - PEAK_MARGIN
    args = (start_velocity, end_velocity, caps, durations, lower_bound, ns)
    base = plan_direct(waypoints, plain, gravity, *args)
    if model.largest_error(base) <= bound:
        # The bound does not bind: the plan within the other limits is the answer, checked as it is.
        return dataclasses.replace(base, limits=limits)
    x0 = np.asarray(base.segment_durations, float)
    unit = float(np.mean(x0))
    x0 = x0 / unit
    count = 0

    def grid(x: np.ndarray) -> Grid:
        return Grid(np.repeat(x * unit / ns, ns), nodes, waypoints, start_velocity, end_velocity, caps)

    def solve(x: np.ndarray, at: np.ndarray, programme: Limits = limits) -> LeastPeak:
        nonlocal count
        count += 1
        res = least_peak(grid(x), programme, gravity, unit, frozen=at)
        return res if not math.isnan(res.peak) else dataclasses.replace(res, peak=math.inf)

    start, best = _stretched(x0, lambda x: solve(x, base.node_thrust), "the tracking bound")
    assert best.thrust is not None
    guess = ramp_trajectory(grid(start), best.thrust, limits, gravity, None)
    x_opt, thrust, status, iterations, inf_du = _ipopt(guess, start, unit, ns, limits, gravity, caps)

    cert = Certificate(lower_bound=lower_bound, infeasible_at=None, pieces=ns * m_seg)
    allowed = bound * (1.0 + CHECK_RTOL) + CHECK_ATOL
    final_x, frozen, kept = _restore(x_opt, lambda x: solve(x, thrust).peak <= target), thrust, False
    if final_x is None or np.sum(final_x) > np.sum(start):
        final_x, frozen, kept = start, base.node_thrust, True  # as the start was found feasible
    programme = limits
    for rounds in range(TRACKING_EXTRA_ROUNDS + 1):
        final = solve(final_x, frozen, programme)
        if final.thrust is None or final.peak > target:  # pragma: no cover - final_x was found feasible
            raise SolverError(f"the direct method's cone programme failed (a tracked plan): {final.status}")
        traj = ramp_trajectory(grid(final_x), final.thrust, limits, gravity, cert)
        peak = model.largest_error(traj)
        if peak <= allowed or rounds == TRACKING_EXTRA_ROUNDS:
            break
        # The frozen model was optimistic by peak / its bound: refreeze it at the answer's own thrust and
        # tighten the programme's bound by that ratio, stretching the durations as little as that needs.
        frozen = final.thrust
        tighter = programme.max_tracking_error * bound / peak  # type: ignore[operator]
        programme = dataclasses.replace(programme, max_tracking_error=tighter)
        restored = _restore(
            final_x, lambda x, at=frozen, p=programme: solve(x, at, p).peak <= target, _TRACKING_MOST_STRETCH
        )
        if restored is None:
            break
        final_x = restored
    stop = _stop_reason(status, kept)
    label = "plan within the other limits, stretched to the tracking bound"
    label += " (IPOPT's answer not kept)" if kept else ""
    label += f" ({rounds} tightened round{'s' if rounds > 1 else ''} after IPOPT)" if rounds else ""
    if peak > allowed and not kept:
        # The programme's answer swings between refreezes (its thrust is not unique where the bound
        # binds); IPOPT's own thrust, which met the model unfrozen, is the answer if it verifies.
        own = ramp_trajectory(grid(x_opt), thrust, limits, gravity, cert)
        own_peak = model.largest_error(own)
        if own_peak <= allowed and limit_violation(own, plain) is None:
            traj, peak = own, own_peak
            label += " (IPOPT's own thrust)"
    report = OptimizerReport(label, iterations, count, inf_du, stop, _IPOPT_TOL, inf_du)
    traj = dataclasses.replace(traj, optimizer=report)
    verify(traj, caps)
    verify_limits(traj, plain)  # and the bound, whose check is done above (it takes a second)
    if peak > allowed:
        raise _TrackingCheckFailed(f"verification failed: {tracking_violation(peak, bound)}")
    return traj


class _TrackingCheckFailed(SolverError):
    """A tracked plan's own-thrust error is over the allowance (:func:`plan_direct` retries it once on
    twice the ramps)."""
