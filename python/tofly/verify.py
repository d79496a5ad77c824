"""Verification of every plan before it is returned: waypoints, velocity continuity, the thrust bound
and the speed caps.

Independent of how the plan was made: exact segments are sampled from the segments themselves
(ends included), and the NLP's pieces are integrated exactly from each segment's own waypoint. A
failure is a :class:`~tofly.SolverError` that names the segment and the miss.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
from .defaults import THRUST_TOL, WAYPOINT_TOL
from .errors import SolverError
from .limits import Limits
from .tracking import CHECK_ATOL, CHECK_RTOL
from .trajectory import ExactTrajectory, PiecewiseThrustTrajectory, RampThrustTrajectory, Trajectory

__all__ = [
    "LIMIT_RTOL",
    "limit_violation",
    "tracking_violation",
    "verify",
    "verify_limits",
    "verify_optimized",
]

#: Samples of each exact segment checked against the thrust bound, its two ends included.
_SAMPLES_PER_SEGMENT = 21
#: Relative slack on a speed cap (the optimiser projects onto the caps to rounding).
_CAP_RTOL = 1e-6
#: Waypoint tolerance relative to the segment's length, where that exceeds WAYPOINT_TOL: the end state
#: of a long segment is a sum of terms of its length's size, each rounded to ~1e-16 of it.
_WAYPOINT_RTOL = 1e-12
#: Velocity tolerance at the waypoints, relative to the segment's speed scale ``‖v‖ + accel_max T``
#: (the same relative accuracy the two-point solve guarantees), with an absolute floor in m/s; the core's,
#: which its optimiser also holds a polished plan to.
_VELOCITY_RTOL, _VELOCITY_FLOOR = _core.PLAN_VELOCITY_RTOL, _core.PLAN_VELOCITY_FLOOR


def verify(traj: Trajectory, caps: np.ndarray) -> None:
    """Raise SolverError unless ``traj`` meets its waypoints, the thrust bound, continuity and ``caps``.

    Waypoints within :data:`~tofly.defaults.WAYPOINT_TOL` (or 1e-12 of the segment's length, if
    larger); thrust norm at most ``accel_max (1 +`` :data:`~tofly.defaults.THRUST_TOL` ``)``.
    """
    if isinstance(traj, ExactTrajectory):
        speeds = _verify_segments(traj)
    elif isinstance(traj, PiecewiseThrustTrajectory):
        speeds = _verify_pieces(traj, _position_tol(traj.waypoints))
    elif isinstance(traj, RampThrustTrajectory):
        speeds = _verify_ramps(traj, _position_tol(traj.waypoints))
    else:
        raise TypeError(f"cannot verify a {type(traj).__name__}")
    _check_caps(speeds, caps)


def verify_optimized(
    plan: _core.OptimizedPlan, waypoints: np.ndarray, accel_max: float, caps: np.ndarray | None
) -> None:
    """:func:`verify` of the optimiser's ``plan`` through ``waypoints`` as it comes from Rust: the
    same check of its exact segments (:meth:`tofly._core.OptimizedPlan.check`, which is
    :func:`tofly._core.check_segments` on the plan's own segments and velocities), and the caps
    (None: no caps, whose check of every speed against infinity would only cost time)."""
    _check_flown(plan.check(waypoints, accel_max=accel_max, tolerances=SEGMENT_CHECK), caps)


def verify_as_made(plan: _core.OptimizedPlan, caps: np.ndarray | None) -> None:
    """:func:`verify_optimized` of a plan made with ``check=SEGMENT_CHECK``
    (:func:`tofly._core.optimize_velocities`), against its own waypoints and ``accel_max``: the same
    check, made in Rust as the plan was returned (a second call into Rust cost about 4 µs of a 130 µs
    plan). SolverError if the plan was made without it."""
    found = plan.checked
    if found is None:
        raise SolverError("verification failed: the plan was made without its check")
    _check_flown(found, caps)


def _check_flown(found: tuple[str, Any], caps: np.ndarray | None) -> None:
    speeds = _flown_speeds(*found)
    if caps is not None:
        _check_caps(speeds, caps)


def _check_caps(speeds: np.ndarray, caps: np.ndarray) -> None:
    # Over a cap beyond its allowance only if over it at all: the cheap test first (no cap: never).
    if not np.any(speeds > caps):
        return
    over = speeds - caps
    if np.any(over > _CAP_RTOL * np.maximum(caps, 1.0)):
        i = int(np.argmax(over))
        raise SolverError(f"verification failed: speed {speeds[i]:.6g} m/s at waypoint {i} exceeds its cap")


def _position_tol(waypoints: np.ndarray) -> np.ndarray:
    """Each segment's waypoint tolerance: WAYPOINT_TOL, or 1e-12 of its length if larger."""
    return np.maximum(WAYPOINT_TOL, _WAYPOINT_RTOL * _norms(np.diff(waypoints, axis=0)))


def _norms(x: np.ndarray) -> np.ndarray:
    """Row norms of an (M, 3) array (one einsum: cheaper than ``np.linalg.norm`` on short arrays)."""
    return np.sqrt(np.einsum("ij,ij->i", x, x))


def _check_thrust(thrust: np.ndarray, accel_max: float) -> None:
    worst = float(np.max(_norms(thrust.reshape(-1, 3))) / accel_max - 1.0)
    if worst > THRUST_TOL:
        raise SolverError(f"verification failed: thrust exceeds accel_max by {worst:.3e} (relative)")


#: The tolerances of every check of exact segments (:func:`tofly._core.check_segments`,
#: :meth:`tofly._core.OptimizedPlan.check`, ``check=`` of :func:`tofly._core.optimize_velocities`).
SEGMENT_CHECK = _core.CheckTolerances(
    samples=_SAMPLES_PER_SEGMENT,
    thrust_tol=THRUST_TOL,
    position_tol=WAYPOINT_TOL,
    position_rtol=_WAYPOINT_RTOL,
    velocity_rtol=_VELOCITY_RTOL,
    velocity_floor=_VELOCITY_FLOOR,
)


def _verify_segments(traj: ExactTrajectory) -> np.ndarray:
    """Exact segments, sampled from themselves in Rust (:func:`tofly._core.check_segments`): the thrust at
    :data:`_SAMPLES_PER_SEGMENT` instants of each, ends included, then both end states of each against
    its waypoints; the waypoint speeds as flown."""
    found = _core.check_segments(
        list(traj.segments),
        traj.waypoints,
        traj.waypoint_velocities,
        accel_max=traj.accel_max,
        tolerances=SEGMENT_CHECK,
    )
    return _flown_speeds(*found)


def _flown_speeds(kind: str, found: Any) -> np.ndarray:
    """The waypoint speeds as flown from what the segment check found, or SolverError naming the miss."""
    if kind == "thrust":
        raise SolverError(f"verification failed: thrust exceeds accel_max by {found:.3e} (relative)")
    if kind == "missed":
        seg, side, miss, dv = found
        raise SolverError(
            f"verification failed: segment {seg} misses waypoint {side} by {miss:.3e} m "
            f"and its velocity by {dv:.3e} m/s"
        )
    return found


def _verify_pieces(traj: PiecewiseThrustTrajectory, tol: np.ndarray) -> np.ndarray:
    """The NLP's pieces: every piece's thrust, each segment integrated from its waypoint; the speeds."""
    _check_thrust(traj.piece_thrust, traj.accel_max)  # every piece, however short
    at = traj.sample(traj.waypoint_times)
    miss = float(np.linalg.norm(at.position[0] - traj.waypoints[0]))
    if miss > WAYPOINT_TOL:
        raise SolverError(f"verification failed: the start is missed by {miss:.3e} m")
    r, v = traj.integrate_segments()
    miss_all = _norms(r - traj.waypoints[1:])
    jump = _norms(v - traj.waypoint_velocities[1:])
    if np.any(miss_all > tol) or np.any(jump > WAYPOINT_TOL):
        i = int(np.argmax(miss_all + jump))
        raise SolverError(
            f"verification failed: NLP segment {i} ends {miss_all[i]:.3e} m from its waypoint "
            f"with a velocity jump of {jump[i]:.3e} m/s"
        )
    return _norms(at.velocity)


def _verify_ramps(traj: RampThrustTrajectory, tol: np.ndarray) -> np.ndarray:
    """The direct method's ramps: the thrust ball at every node (ramps between them stay inside), and
    the waypoints and the end velocity, the whole flight integrated exactly from its start."""
    _check_thrust(traj.node_thrust, traj.accel_max)
    r, v = traj.node_states()
    nodes = traj.waypoint_nodes
    miss = _norms(r[nodes] - traj.waypoints)
    dv = _norms(v[nodes] - traj.waypoint_velocities)
    scale = _norms(traj.waypoint_velocities) + traj.accel_max * traj.duration
    bad = (miss > np.concatenate([[WAYPOINT_TOL], tol])) | (
        dv > np.maximum(_VELOCITY_RTOL * scale, _VELOCITY_FLOOR)
    )
    if np.any(bad):
        i = int(np.argmax(bad))
        raise SolverError(
            f"verification failed: the direct method misses waypoint {i} by {miss[i]:.3e} m and its velocity "
            f"by {dv[i]:.3e} m/s"
        )
    return _norms(v[nodes])


# --- Limits ----------------------------------------------------------------------------------------

#: Relative slack on every limit of a verified trajectory. The direct method aims 1e-6 inside the
#: scaled limits and its cone solver is accurate to 1e-9; the exact polish of the boundary states
#: moves the thrust by about the solver's residual, so 1e-7 holds with two orders to spare. The tilt
#: cone is checked as ``u·e ≥ ‖u‖ (cos θ − 1e-7) − 1e-7 accel_max`` (a thrust of 1e-7 accel_max, as at a
#: coasting node, may point anywhere: it is the solver's rounding).
LIMIT_RTOL = 1e-7
#: Samples of each exact segment for the speed and climb limits (with the Lipschitz margin of
#: :func:`limit_violation`), tried in turn while the verdict is undecided.
_LIMIT_SAMPLES = (65, 1025, 16385)


def limit_violation(traj: Trajectory, limits: Limits) -> str | None:
    """The first limit that ``traj`` breaks, as a sentence, or None when it meets all of them.

    Exact segments (:meth:`tofly.Segment.extremes`, in Rust): the speed and vertical speed at samples
    plus the largest change between samples, ``(accel_max + ‖g‖) Δt/2`` (so a pass is a proof), on 65
    samples per segment, then 1025 and 16385 while a bound is undecided (met at the samples, not with
    the margin); the tilt at the samples, which is a proof too, since the thrust is along a line
    ``d(t)`` and the segment between two points of the convex tilt cone stays in it; the thrust rate
    in closed form, ``accel_max ‖b × a‖ / min ‖d‖²`` (math.md, "Limits beyond the ball"). Ramps
    (:class:`~tofly.trajectory.RampThrustTrajectory`): every node for the ball and the tilt, every ramp
    for the rate, and the nodes' velocities and each ramp's Bézier mid point (re-integrated from the
    thrust, not taken from the solver) for the speed, climb and descent. With ``limits.tracking``, the
    error the model predicts along the trajectory's own thrust
    (:meth:`~tofly.tracking.TrackingModel.largest_error`, within :data:`~tofly.tracking.CHECK_RTOL`).
    """
    if isinstance(traj, RampThrustTrajectory):
        problem = _first_violation(_ramp_peaks(traj, limits), limits)[0]
    elif isinstance(traj, ExactTrajectory):
        problem = None
        for k in _LIMIT_SAMPLES:
            problem, undecided = _first_violation(_exact_peaks(traj, k, limits), limits)
            if not undecided:
                break
    else:
        raise TypeError(f"cannot check the limits of a {type(traj).__name__}")
    if problem is None and limits.tracking is not None and limits.max_tracking_error is not None:
        peak = limits.tracking.largest_error(traj)
        if peak > limits.max_tracking_error * (1.0 + CHECK_RTOL) + CHECK_ATOL:
            return tracking_violation(peak, limits.max_tracking_error)
    return problem


def tracking_violation(peak: float, bound: float) -> str:
    """The sentence for a predicted tracking error ``peak`` over ``bound`` beyond the check's allowance."""
    return (
        f"the predicted tracking error {peak:.4g} m exceeds max_tracking_error {bound:.4g} m by more than "
        f"the frozen model's allowance of {CHECK_RTOL:.0%}"
    )


def verify_limits(traj: Trajectory, limits: Limits) -> None:
    """Raise SolverError if ``traj`` breaks a limit (:func:`limit_violation`)."""
    problem = limit_violation(traj, limits)
    if problem is not None:
        raise SolverError(f"verification failed: {problem}")


@dataclass(frozen=True)
class _Peaks:
    """The largest values along a trajectory that the limits bound; ``margin`` is how far the
    velocity's may exceed the sampled ones (0 where they are bounds already)."""

    thrust: float
    speed: float
    climb: float
    descent: float
    margin: float
    tilt: float  # deg, of the worst node or sample
    tilt_ok: bool
    rate: float
    hover_miss: float  # m/s², the ends' distance from hover


def _first_violation(pk: _Peaks, limits: Limits) -> tuple[str | None, bool]:
    """The first limit broken, and whether the verdict is undecided (the samples meet that bound, and
    only the between-samples margin breaks it)."""
    amax = limits.accel_max
    tol = 1.0 + LIMIT_RTOL

    def over(value: float, bound: float) -> str:
        return f"{value / bound - 1:+.2e} relative" if math.isfinite(value) else "unbounded: the thrust jumps"

    if pk.thrust > amax * tol:
        return f"thrust {pk.thrust:.6g} m/s² exceeds accel_max {amax:.6g} ({over(pk.thrust, amax)})", False
    for what, name, bound, top in (
        ("speed", "max_speed", limits.max_speed, pk.speed),
        ("climb rate", "max_climb", limits.max_climb, pk.climb),
        ("descent rate", "max_descent", limits.max_descent, pk.descent),
    ):
        if bound is not None and top + pk.margin > bound * tol:
            value = top + pk.margin
            text = f"{what} reaches {value:.6g} m/s, above {name} {bound:.6g} ({over(value, bound)})"
            return text, top <= bound * tol
    if limits.max_tilt is not None and not pk.tilt_ok:
        return f"tilt reaches {pk.tilt:.6g}°, above max_tilt {limits.max_tilt:.6g}°", False
    rate_bound = limits.max_thrust_rate
    if rate_bound is not None and pk.rate > rate_bound * tol:
        return (
            f"thrust rate reaches {pk.rate:.6g} m/s³, above max_thrust_rate {rate_bound:.6g} "
            f"({over(pk.rate, rate_bound)})",
            False,
        )
    if limits.hover_ends and pk.hover_miss > LIMIT_RTOL * amax:
        return f"the thrust is {pk.hover_miss:.3g} m/s² from hover at an end (hover_ends)", False
    return None, False


def _up(gravity: np.ndarray) -> np.ndarray:
    gnorm = float(np.linalg.norm(gravity))
    return -gravity / gnorm if gnorm > 0 else np.zeros(3)


def _exact_peaks(traj: ExactTrajectory, k: int, limits: Limits) -> _Peaks:
    """From each segment's extremes (Rust, ``k`` samples), and the thrust at the segments' ends: where
    it jumps between two segments (a speed cap active at a waypoint), no thrust rate is finite.
    (Plain floats where it can: this runs on every limited solve that the exact path serves.)"""
    segs = [seg for seg in traj.segments if seg.duration > 0]
    if not segs:  # no flight at all: every limit holds (the boundary velocities are checked apart)
        return _Peaks(0.0, 0.0, -math.inf, -math.inf, 0.0, 0.0, True, 0.0, 0.0)
    ext = [seg.extremes(k) for seg in segs]
    speed, climb, descent, margin = (max(e[i] for e in ext) for i in range(4))
    cos_min = min(e[4] for e in ext)
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, cos_min))))
    # Slack LIMIT_RTOL relative and LIMIT_RTOL of accel_max absolute, as for the ramps (‖u‖ = A here).
    ok = limits.max_tilt is None or cos_min >= math.cos(math.radians(limits.max_tilt)) - 2 * LIMIT_RTOL
    rate = max(e[5] for e in ext)
    hover = 0.0
    if (limits.max_thrust_rate is not None and len(segs) > 1) or limits.hover_ends:
        n = len(segs)
        idx = np.concatenate([np.arange(n), np.arange(n)]).astype(np.int64)
        local = np.concatenate([np.zeros(n), [seg.duration for seg in segs]])
        u = _core.sample_segments(segs, idx, local).thrust
        starts, ends = u[:n], u[n:]
        jump = float(np.max(_norms(starts[1:] - ends[:-1]), initial=0.0))
        if jump > LIMIT_RTOL * traj.accel_max:
            rate = math.inf
        g = np.asarray(traj.gravity, float)
        hover = float(max(np.linalg.norm(starts[0] + g), np.linalg.norm(ends[-1] + g)))
    return _Peaks(traj.accel_max, speed, climb, descent, margin, tilt, ok, rate, hover)


def _ramp_peaks(traj: RampThrustTrajectory, limits: Limits) -> _Peaks:
    _, v = traj.node_states()
    h = traj.piece_durations[:, None]
    u = traj.node_thrust
    points = np.concatenate([v, v[:-1] + h * (u[:-1] + traj.gravity) / 2])
    up = _up(np.asarray(traj.gravity, float))
    vz = points @ up
    norms = _norms(u)
    tilt, ok = 0.0, True
    if limits.max_tilt is not None:
        cos_t = math.cos(math.radians(limits.max_tilt))
        # Slack LIMIT_RTOL relative to the thrust and absolute in accel_max: a coasting node's thrust
        # is a rounding error whose direction means nothing.
        short = u @ up - norms * (cos_t - LIMIT_RTOL) + LIMIT_RTOL * limits.accel_max
        i = int(np.argmin(short))
        ok = bool(short[i] >= 0)
        tilt = (
            math.degrees(math.acos(max(-1.0, min(1.0, float(u[i] @ up) / norms[i])))) if norms[i] > 0 else 0.0
        )
    rate = float(np.max(_norms(traj.piece_jerk), initial=0.0))
    hover = float(np.max(_norms(u[[0, -1]] + traj.gravity)))
    return _Peaks(
        float(np.max(norms)),
        float(np.max(_norms(points))),
        float(np.max(vz)),
        float(-np.min(vz)),
        0.0,
        tilt,
        ok,
        rate,
        hover,
    )
