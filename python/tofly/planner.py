"""Through many waypoints: :func:`plan` (paper, section III, and the open problem it ends with).

Three methods:

- ``"optimal"`` (default): exact two-point segments (:func:`tofly.steer`) with the waypoint
  velocities that minimise the total time. Newton's method in Rust on ``Σ T_i(v)`` with the exact
  gradient (the velocity-costate jumps) and Hessian (``crates/tofly-core/src/waypoints/``). At a
  smooth optimum the velocity costate, and with it the thrust direction, is continuous through every
  waypoint (math.md, "Through many waypoints"). It starts from a cheap guess computed in Rust, or
  from the NLP's velocities with ``init="nlp"``.
- ``"pmp"``: the exact segments with the NLP's waypoint velocities ("PMP extension",
  eq. (interpolate cont)). Each segment is then the fastest possible for its boundary velocities, so
  the total is at most the NLP's up to the NLP's discretisation.
- ``"nlp"``: the paper's NLP (Problem 2, :mod:`tofly.nlp`), its piecewise-constant thrust
  integrated exactly ("direct interpolation", eq. (interpolate)).

Every returned :class:`~tofly.Trajectory` has been verified (:mod:`tofly.verify`): it passes each
waypoint to 1e-6 m, its thrust norm is at most ``accel_max (1 + 1e-9)``, its velocity is continuous
and its waypoint speeds respect the caps. A failure raises :class:`~tofly.SolverError`; an IPOPT
failure is reported with IPOPT's message, never returned as a plan.

Bounded work (:mod:`tofly.defaults`): at most ``MAX_WAYPOINTS`` waypoints and
``MAX_NEWTON_ITERATIONS`` Newton iterations; the NLP's own bounds (``MAX_PIECES``,
``MAX_SWITCHING_POINTS``) apply wherever it runs; :meth:`Trajectory.sample` takes at most
``MAX_SAMPLES`` times. Ctrl-C raises KeyboardInterrupt within a few milliseconds in the Rust optimiser
and within an IPOPT iteration in the NLP, and nothing is returned.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from . import verify as _verify
from ._validate import is_integer, positive_float, waypoint_problem
from .defaults import (
    GRAVITY,
    MAX_NEWTON_ITERATIONS,
    MAX_PIECES,
    MAX_WAYPOINTS,
    NLP_MARGIN,
    OPTIMIZER_MAX_ITERATIONS,
    OPTIMIZER_TOLERANCE,
)
from .direct import kinematic_bound
from .direct_plan import plan_direct
from .errors import InvalidInputError, SolverError
from .limits import Limits
from .nlp import (
    NlpResult,
    NlpSettings,
    ProgressCallback,
    check_nlp_size,
    check_switching_points,
    nlp_pieces,
    solve_waypoint_nlp,
)
from .steering import check_up, check_velocity, limits_from
from .trajectory import ExactTrajectory, OptimizerReport, PiecewiseThrustTrajectory, StopReason, Trajectory
from .verify import limit_violation, verify, verify_as_made

__all__ = ["plan"]

#: How much slower than the NLP's segment a PMP segment may be (relative; plus 1e-12 s) before the
#: NLP's pieces are taken to overstep the thrust bound: the NLP flies at ``accel_max (1 − NLP_MARGIN)``,
#: so an exact segment is faster unless those pieces break the full bound.
_PMP_SLACK = NLP_MARGIN


def plan(
    waypoints: ArrayLike,
    *,
    accel_max: float | None = None,
    gravity: ArrayLike = GRAVITY,
    start_velocity: ArrayLike = (0.0, 0.0, 0.0),
    end_velocity: ArrayLike = (0.0, 0.0, 0.0),
    speed_cap: float | ArrayLike | None = None,
    method: Literal["optimal", "pmp", "nlp"] = "optimal",
    init: Literal["heuristic", "nlp"] = "heuristic",
    switching_points: int = 1,
    tolerance: float = OPTIMIZER_TOLERANCE,
    max_iterations: int = OPTIMIZER_MAX_ITERATIONS,
    progress: ProgressCallback | None = None,
    hint: Trajectory | None = None,
    limits: Limits | None = None,
) -> Trajectory:
    """Minimum-time flight through an ordered list of waypoints, without stopping at them.

    Parameters
    ----------
    waypoints : array_like, shape (N, 3)
        2 ≤ N ≤ :data:`~tofly.defaults.MAX_WAYPOINTS` waypoints, m. Consecutive duplicates raise
        :class:`~tofly.InvalidInputError`.
    accel_max : float
        Bound on the specific thrust, m/s². Give it or ``limits``.
    gravity : array_like, shape (3,)
    start_velocity, end_velocity : array_like, shape (3,)
        Velocities at the first and last waypoint (default: at rest).
    speed_cap : float or array_like (N,), optional
        Largest speed at each waypoint (the paper's motion-blur bound); ``inf`` for none.
    method : {"optimal", "pmp", "nlp"}
        ``"optimal"``: exact segments with the waypoint velocities that minimise the total time;
        ``"pmp"``: exact segments with the NLP's waypoint velocities; ``"nlp"``: the NLP's
        piecewise-constant thrust.
    init : {"heuristic", "nlp"}
        Start of the ``"optimal"`` method: Rust's cheap guess (real time) or the NLP's velocities. If
        the cheap start does not converge, the NLP's velocities are tried too, when the NLP fits its
        bound (``(N - 1)(K + 1) ≤`` :data:`~tofly.defaults.MAX_PIECES`); otherwise the plan from the cheap
        start is returned, and its :attr:`Trajectory.optimizer` says how it stopped.
    switching_points : int
        K switching points per segment in the NLP (K + 1 constant-thrust pieces); the paper uses 1. At
        most :data:`~tofly.defaults.MAX_SWITCHING_POINTS`, and ``(N - 1)(K + 1) ≤``
        :data:`~tofly.defaults.MAX_PIECES`
        for the methods that run the NLP (``"nlp"``, ``"pmp"``, ``init="nlp"``).
    tolerance : float
        ``"optimal"`` stops when its optimality measure (:attr:`OptimizerReport.stationarity`: the
        largest normalised costate jump ``accel_max ‖Δq‖``, net of active caps and of the costate
        families of segments at full thrust) is below this.
    max_iterations : int
        Newton iterations of ``"optimal"`` at most, 0 to :data:`~tofly.defaults.MAX_NEWTON_ITERATIONS`.
        Each solves every segment at most 41 times (a line search of up to 40 trials, and the
        Hessian), for each of the two cheap starts.
    progress : callable, optional
        ``progress(iteration, objective, inf_pr)`` per IPOPT iteration.
    hint : Trajectory, optional
        A previous plan (``"optimal"`` or ``"pmp"``), for a warm replan in a real-time loop: plan from
        the vehicle's state now (``waypoints[0]`` = its position, ``start_velocity`` = its velocity)
        through the previous plan's remaining waypoints, which must be ``waypoints[1:]``, exactly.
        Newton starts from the hint's velocities at those waypoints. If it does not converge from
        there, the cold starts run as well and the faster plan is returned, so the result is never
        slower than a cold plan's; :attr:`OptimizerReport.init` is ``"hint"`` when the hint's run is
        the one returned.
    limits : Limits, optional
        Bounds beyond the thrust ball (speed, climb and descent rates, tilt, thrust rate, hover ends),
        with ``method="optimal"``. The plan without them is made first; if it meets every limit
        (:func:`tofly.verify.limit_violation`) it is returned as it is. Otherwise the direct method
        (:func:`tofly.direct_plan.plan_direct`) optimises the segment durations on continuous thrust ramps,
        starting from that plan's durations stretched until they fit, and returns a
        :class:`~tofly.RampThrustTrajectory` (``method == "direct"``) whose
        :attr:`~tofly.Trajectory.optimizer` says how it converged (a stationary point of the total time
        within the limits) and whose :attr:`~tofly.Trajectory.certificate` holds a proven lower bound:
        the larger of the exact two-point minimum from the start to the end state (the waypoints
        ignored) and the path's length over ``max_speed`` (and its rises and drops over the climb and
        descent rates).

    Raises
    ------
    InvalidInputError
        Malformed input, or work beyond the bounds above.
    SolverError
        IPOPT failed (its message is included) or the result failed verification.
    KeyboardInterrupt
        On Ctrl-C (SIGINT), within milliseconds in the Rust optimiser and within an IPOPT iteration in
        the NLP (after CasADi's build of a new NLP, up to about a second at the NLP's bound).
    """
    _check_options(method, init, max_iterations, switching_points, progress)
    tol = positive_float("tolerance", tolerance)
    lim = limits_from(accel_max, limits)
    if not lim.is_ball and (method != "optimal" or hint is not None):
        raise InvalidInputError(
            "limits= beyond accel_max works with method='optimal' and without hint= (the direct method "
            f"optimises the durations itself), got method={method!r}"
            + (" and a hint" if hint is not None else "")
        )
    wp, amax, g, v0, vf, caps = waypoint_problem(
        waypoints, lim.accel_max, gravity, start_velocity, end_velocity, speed_cap
    )
    if not lim.is_ball:  # the ball has no direction up to need, and no velocity limits
        check_up(lim, g)
        check_velocity(lim, v0, g, "start_velocity")
        check_velocity(lim, vf, g, "end_velocity")
    n = len(wp)
    if n > MAX_WAYPOINTS:
        raise InvalidInputError(
            f"{n:,} waypoints, more than the limit of {MAX_WAYPOINTS:,} of tofly.plan: split the path into "
            f"plans of at most {MAX_WAYPOINTS:,} waypoints (for a survey, fewer capture points or several "
            "flights)"
        )
    if method != "optimal" or init == "nlp":
        check_nlp_size(n, switching_points)
    problem = _Problem(wp, amax, g, v0, vf, caps, switching_points, progress)
    guess = _hint_velocities(hint, wp, method)
    near = _hint_segments(hint, wp) if guess is not None else None
    traj: Trajectory
    if method == "optimal":
        traj, native = _plan_optimal(problem, init, int(max_iterations), tol, guess, near)
        # The chosen plan's check: verify()'s of exact segments, on the segments as the optimiser holds
        # them (not converted to Python and back), made in Rust as the plan was returned.
        verify_as_made(native, None if speed_cap is None else caps)
    else:
        traj = _plan_pmp(problem) if method == "pmp" else _plan_nlp(problem)
        verify(traj, caps)
    if lim.is_ball:
        return traj if limits is None else dataclasses.replace(traj, limits=lim)
    return _within_limits(traj, lim, caps)


def _within_limits(traj: Trajectory, lim: Limits, caps: np.ndarray) -> Trajectory:
    """``traj`` if it meets ``lim``, else the direct method's plan from its durations."""
    if lim.tracking is None and limit_violation(traj, lim) is None:
        return dataclasses.replace(traj, limits=lim)
    wp = traj.waypoints
    v0, vf = traj.waypoint_velocities[0], traj.waypoint_velocities[-1]
    direct_time = _core.steer(wp[0], v0, wp[-1], vf, accel_max=lim.accel_max, gravity=traj.gravity).duration
    lower = max(direct_time, kinematic_bound(np.diff(wp, axis=0), lim, traj.gravity))
    return plan_direct(wp, lim, traj.gravity, v0, vf, caps, traj.segment_durations, lower)


class _Problem(NamedTuple):
    """A validated waypoint problem and the NLP options, as the three methods take it (a named tuple: a
    quarter of a frozen dataclass's 0.8 µs to make)."""

    waypoints: np.ndarray
    accel_max: float
    gravity: np.ndarray
    start_velocity: np.ndarray
    end_velocity: np.ndarray
    caps: np.ndarray
    switching_points: int
    progress: ProgressCallback | None


def _check_options(
    method: object, init: object, max_iterations: object, switching_points: object, progress: object
) -> None:
    if method not in ("optimal", "pmp", "nlp"):
        raise InvalidInputError(f"method must be 'optimal', 'pmp' or 'nlp', got {method!r}")
    if init not in ("heuristic", "nlp"):
        raise InvalidInputError(f"init must be 'heuristic' or 'nlp', got {init!r}")
    if not is_integer(max_iterations) or not 0 <= max_iterations <= MAX_NEWTON_ITERATIONS:  # type: ignore[operator]
        raise InvalidInputError(
            f"max_iterations must be an integer in 0..{MAX_NEWTON_ITERATIONS}, got {max_iterations!r}"
        )
    check_switching_points(switching_points)  # even when no NLP runs
    if progress is not None and not callable(progress):
        raise InvalidInputError("progress must be callable or None")


def _nlp(p: _Problem) -> NlpResult:
    res = solve_waypoint_nlp(
        p.waypoints,
        accel_max=p.accel_max * (1.0 - NLP_MARGIN),
        gravity=p.gravity,
        start_velocity=p.start_velocity,
        end_velocity=p.end_velocity,
        speed_cap=p.caps,
        settings=NlpSettings(switching_points=p.switching_points),
        progress=p.progress,
    )
    if not res.success:
        raise SolverError(f"the waypoint NLP failed: IPOPT status {res.status}")
    return res


#: Each :class:`StopReason` by its value (the enum's own lookup, ``StopReason(value)``, costs 0.5 µs).
_STOP_REASONS = {s.value: s for s in StopReason}

#: A plan of the ``"optimal"`` method: the trajectory and the optimiser's own plan (``_core.OptimizedPlan``),
#: which :func:`tofly.verify.verify_as_made` checks.
_Candidate = tuple[ExactTrajectory, Any]


def _optimise(
    p: _Problem,
    guess: np.ndarray | None,
    label: str,
    max_iterations: int,
    tol: float,
    nlp: NlpResult | None = None,
    near: list | None = None,
) -> _Candidate:
    """Newton in Rust on Σ T_i from the waypoint velocities ``guess`` (or Rust's cheap starts), its first
    evaluation warm-started from the segments ``near`` if given (a warm replan's): the trajectory, and the
    optimiser's plan for its verification."""
    plan = _core.optimize_velocities(
        p.waypoints,
        p.start_velocity,
        p.end_velocity,
        accel_max=p.accel_max,
        gravity=p.gravity,
        speed_caps=p.caps,
        init=guess,
        max_iterations=max_iterations,
        tolerance=tol,
        hint_segments=near,
        check=_verify.SEGMENT_CHECK,
    )
    report = OptimizerReport(
        label,
        plan.iterations,
        plan.evaluations,
        plan.projected_gradient,
        _STOP_REASONS[plan.stop],
        tol,
        plan.stationarity,
    )
    segs = plan.segments
    traj = ExactTrajectory(
        method="optimal",
        waypoints=p.waypoints,
        segment_durations=plan.durations,
        waypoint_velocities=plan.velocities,
        accel_max=p.accel_max,
        gravity=p.gravity,
        nlp=nlp,
        segments=tuple(segs),
        optimizer=report,
    )
    return traj, plan


def _from_nlp(p: _Problem, label: str, max_iterations: int, tol: float) -> _Candidate:
    start = _nlp(p)
    return _optimise(p, start.waypoint_velocities, label, max_iterations, tol, nlp=start)


def _plan_optimal(
    p: _Problem,
    init: str,
    max_iterations: int,
    tol: float,
    hint: np.ndarray | None = None,
    near: list | None = None,
) -> _Candidate:
    if init == "nlp":
        return _from_nlp(p, "nlp", max_iterations, tol)
    if hint is not None:
        # A warm replan: the previous plan's velocities at the waypoints still ahead. Newton from
        # there reaches the optimum in a few iterations when little has changed; if it does not
        # converge, the cold starts run too and the better plan is returned, so a hint never makes
        # the answer worse than a cold plan's.
        warm = _optimise(p, hint, "hint", max_iterations, tol, near=near)
        if warm[0].optimizer is not None and warm[0].optimizer.converged:
            return warm
        cold = _plan_optimal(p, init, max_iterations, tol)
        return warm if warm[0].duration < cold[0].duration else cold
    cheap = _optimise(p, None, "heuristic", max_iterations, tol)
    traj = cheap[0]
    fits = nlp_pieces(len(p.waypoints), p.switching_points) <= MAX_PIECES
    if fits and traj.optimizer is not None and not traj.optimizer.converged:
        # The cheap starts can lead Newton into a corner of Σ T (a segment whose end velocity is the
        # fastest it can reach has a one-sided, unbounded gradient) that is not the optimum, as on
        # collinear waypoints across gravity. Retry from the NLP's velocities; if IPOPT fails, or the
        # NLP would exceed its bound, the plan from the cheap start stands (it is verified like any
        # other; its report says how it stopped).
        try:
            retry = _from_nlp(p, "nlp (fallback)", max_iterations, tol)
        except SolverError:
            return cheap
        if retry[0].duration < traj.duration:
            return retry
    return cheap


def _hint_velocities(hint: object, waypoints: np.ndarray, method: str) -> np.ndarray | None:
    """The waypoint velocities a previous plan ``hint`` gives for ``waypoints``, or None without one.

    ``waypoints[1:]`` must be the last ``N − 1`` waypoints of the hint, exactly: the plan starts from
    the vehicle's state now (``waypoints[0]``, ``start_velocity``) towards the waypoints still ahead.
    """
    if hint is None:
        return None
    if method != "optimal":
        raise InvalidInputError(f"hint is for method='optimal' (a warm replan), got method={method!r}")
    if not isinstance(hint, ExactTrajectory):
        raise InvalidInputError(
            f"hint must be a previous plan of method 'optimal' or 'pmp' (an ExactTrajectory), got "
            f"{type(hint).__name__}"
        )
    ahead = waypoints[1:]
    known = hint.waypoints
    if len(ahead) > len(known) - 1 or not (known[len(known) - len(ahead) :] == ahead).all():
        raise InvalidInputError(
            "hint does not end with these waypoints: a warm replan flies from the vehicle's state now "
            "(waypoints[0]) through the previous plan's remaining waypoints, so waypoints[1:] must equal "
            "the last len(waypoints) - 1 waypoints of the hint"
        )
    guess = np.empty_like(waypoints)
    guess[1:] = hint.waypoint_velocities[len(known) - len(ahead) :]
    guess[0] = 0.0  # replaced by start_velocity in Rust
    return guess


def _hint_segments(hint: object, waypoints: np.ndarray) -> list | None:
    """The hint's segments aligned with the replan's (see :func:`_hint_velocities`): the one the vehicle
    is on for the first (a warm start only), then the hint's own through the waypoints still ahead (reused
    by the optimiser where the problem is the same, bit for bit)."""
    if not isinstance(hint, ExactTrajectory):
        return None
    first = len(hint.waypoints) - len(waypoints)
    return list(hint.segments[first:])


def _plan_pmp(p: _Problem) -> ExactTrajectory:
    """Exact segments at the NLP's waypoint velocities (the paper's PMP extension)."""
    res = _nlp(p)
    wp, vel = p.waypoints, res.waypoint_velocities
    batch = _core.steer_many(wp[:-1], vel[:-1], wp[1:], vel[1:], accel_max=p.accel_max, gravity=p.gravity)
    segments = _segments(batch, len(wp) - 1)
    durations = np.array([s.duration for s in segments])
    # Each PMP segment is the proven minimum for boundary velocities that the NLP's pieces also
    # reach: if it is slower, those pieces broke the thrust bound beyond NLP_MARGIN.
    slower = durations > res.segment_durations * (1 + _PMP_SLACK) + 1e-12
    if np.any(slower):
        i = int(np.argmax(durations - res.segment_durations))
        raise SolverError(
            f"segment {i}: the exact minimum ({durations[i]:.6g} s) exceeds the NLP's time "
            f"({res.segment_durations[i]:.6g} s), so the NLP's pieces overstep the thrust bound"
        )
    return ExactTrajectory(
        method="pmp",
        waypoints=wp,
        segment_durations=durations,
        waypoint_velocities=vel,
        accel_max=p.accel_max,
        gravity=p.gravity,
        nlp=res,
        segments=segments,
    )


def _plan_nlp(p: _Problem) -> PiecewiseThrustTrajectory:
    """The NLP's piecewise-constant thrust, integrated exactly (direct interpolation)."""
    res = _nlp(p)
    return PiecewiseThrustTrajectory(
        method="nlp",
        waypoints=p.waypoints,
        segment_durations=res.segment_durations.copy(),
        waypoint_velocities=res.waypoint_velocities,
        accel_max=p.accel_max,
        gravity=p.gravity,
        nlp=res,
        piece_durations=res.piece_durations.copy(),
        piece_thrust=res.thrust.copy(),
    )


def _segments(batch: Any, n: int) -> tuple[Any, ...]:
    segments = []
    for i in range(n):
        seg = batch.segment(i)
        if seg is None:
            raise SolverError(f"segment {i}: {batch.message(i)}")
        segments.append(seg)
    return tuple(segments)
