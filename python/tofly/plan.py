"""Through many waypoints: :func:`plan` (paper, section III, and the open problem it ends with).

Three methods:

- ``"optimal"`` (default): exact two-point segments (:func:`tofly.steer`) with the waypoint
  velocities that minimise the total time. Newton's method in Rust on ``Σ T_i(v)`` with the exact
  gradient (the velocity-costate jumps) and Hessian (``crates/tofly-core/src/waypoints.rs``). At a
  smooth optimum the velocity costate, and with it the thrust direction, is continuous through every
  waypoint (math.md, "Through many waypoints"). It starts from a cheap guess computed in Rust, or
  from the NLP's velocities with ``init="nlp"``.
- ``"pmp"``: the exact segments with the NLP's waypoint velocities ("PMP extension",
  eq. (interpolate cont)). Each segment is then the fastest possible for its boundary velocities, so
  the total is at most the NLP's up to the NLP's discretisation.
- ``"nlp"``: the paper's NLP (Problem 2, :mod:`tofly.nlp`), its piecewise-constant thrust
  integrated exactly ("direct interpolation", eq. (interpolate)).

Every returned :class:`Trajectory` has been verified: it passes each waypoint to 1e-6 m, its thrust
norm is at most ``accel_max (1 + 1e-9)``, its velocity is continuous and its waypoint speeds respect
the caps. A failure raises :class:`~tofly.SolverError`; an IPOPT failure is reported with IPOPT's
message, never returned as a plan.

Bounded work: at most :data:`MAX_WAYPOINTS` waypoints and :data:`MAX_NEWTON_ITERATIONS` Newton
iterations; the NLP's own bounds (:data:`tofly.nlp.MAX_PIECES`, :data:`tofly.nlp.MAX_SWITCHING_POINTS`)
apply wherever it runs; :meth:`Trajectory.sample` takes at most :data:`MAX_SAMPLES` times. Ctrl-C
raises KeyboardInterrupt within a few milliseconds in the Rust optimiser and within an IPOPT iteration
in the NLP, and nothing is returned.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from ._validate import as_float_array, as_scalar, positive_float, waypoint_problem
from .errors import InvalidInputError, SolverError
from .nlp import (
    MAX_PIECES,
    NlpResult,
    NlpSettings,
    ProgressCallback,
    check_nlp_size,
    nlp_pieces,
    solve_waypoint_nlp,
)

__all__ = ["MAX_NEWTON_ITERATIONS", "MAX_SAMPLES", "MAX_WAYPOINTS", "OptimizerReport", "Trajectory", "plan"]

#: Default stopping tolerance of the optimal method: the largest normalised costate jump
#: ``accel_max ‖Δq‖`` at a waypoint whose cap is not active (dimensionless).
OPTIMAL_TOL = 1e-8

# Bounds on the work of one call, each refused with InvalidInputError beyond it.
#: Largest number of waypoints of :func:`plan` (the Rust optimiser's ``MAX_WAYPOINTS``, which refuses
#: more too). A single flight rarely has more than a few thousand (a 30-minute survey at 10 m/s with
#: shots 30 m apart has 600). At the bound the optimal method takes 19–28 s on two cores for a random
#: 3D path (160–200 Newton iterations; a zig-zag survey converges in a few) and ~25 MB; the NLP takes
#: at most ~1,000 waypoints (:data:`tofly.nlp.MAX_PIECES`).
MAX_WAYPOINTS = 10_000
#: Largest ``max_iterations`` of the optimal method (the Rust optimiser's ``MAX_ITERATIONS``): 50 times
#: the default; the benchmarks' plans converge in 8 to 160.
MAX_NEWTON_ITERATIONS = 10_000
#: Largest number of times :meth:`Trajectory.sample` takes at once: its result holds 13 float64 a time,
#: 1.04 GB at the bound, and takes ~3 s (10^7 samples are 28 hours at 100 Hz). Sample longer flights in
#: slices.
MAX_SAMPLES = 10_000_000
#: Times sampled per slice within one :meth:`Trajectory.sample` call (~25 MB of intermediates).
_SAMPLE_CHUNK = 1 << 18


@dataclass(frozen=True)
class OptimizerReport:
    """How the ``"optimal"`` method converged.

    Attributes
    ----------
    init : str
        ``"heuristic"`` (Rust's cheap guess), ``"nlp"``, or ``"nlp (fallback)"`` when the heuristic
        start did not converge and the NLP's velocities gave the better plan.
    iterations, evaluations : int
        Newton iterations; evaluations of the total time (each solves every segment).
    projected_gradient : float
        ``accel_max · max_i ‖P(v − ∇T) − v‖_i`` over the interior waypoints, with ``P`` the projection
        onto the caps: the largest normalised costate jump net of active caps. Zero at a stationary
        point.
    stop : str
        ``"converged"`` (projected gradient below the tolerance), ``"no_descent"`` (no step decreases
        the total any more: a nonsmooth optimum, where a segment ends at the fastest velocity it can
        reach and its gradient is one-sided and unbounded) or ``"max_iterations"``.
    tolerance : float
    """

    init: str
    iterations: int
    evaluations: int
    projected_gradient: float
    stop: str
    tolerance: float

    @property
    def converged(self) -> bool:
        """Whether the costate jumps reached the tolerance."""
        return self.stop == "converged"

#: Waypoint tolerance of the verification, m (or 1e-12 of the segment's length, if larger).
WAYPOINT_TOL = 1e-6
#: Relative tolerance on the thrust bound.
THRUST_TOL = 1e-9
#: The NLP runs with ``accel_max (1 − NLP_MARGIN)``. Its optimum drives segments to the edge of
#: reachability (the goal velocity is often reachable only tangentially, at one instant), and IPOPT
#: relaxes bounds by ~1e-8, so at the full bound a PMP segment could find that instant out of reach
#: and fall back to a much slower extremal (a 0.83 s segment became 21.7 s on a 100-waypoint
#: survey). With the margin the NLP's pieces are strictly feasible at the full bound, so every PMP
#: segment is at least as fast as its NLP segment. It costs ~5e-8 of the total time.
NLP_MARGIN = 1e-7


@dataclass(frozen=True)
class Trajectory:
    """A verified trajectory through waypoints.

    Attributes
    ----------
    method : str
        ``"optimal"``, ``"pmp"`` or ``"nlp"``.
    waypoints : numpy.ndarray, shape (N, 3)
    segment_durations : numpy.ndarray, shape (N-1,)
        Flight time of each segment, s.
    waypoint_velocities : numpy.ndarray, shape (N, 3)
        Velocity at each waypoint, m/s.
    accel_max : float
    gravity : numpy.ndarray, shape (3,)
    nlp : NlpResult or None
        The NLP solve the plan started from (None for ``"optimal"`` from the heuristic start).
    segments : tuple of Segment
        The exact two-point segments (empty for ``"nlp"``).
    optimizer : OptimizerReport or None
        Convergence of the ``"optimal"`` method.
    """

    method: str
    waypoints: np.ndarray
    segment_durations: np.ndarray
    waypoint_velocities: np.ndarray
    accel_max: float
    gravity: np.ndarray
    nlp: NlpResult | None
    segments: tuple[Any, ...] = ()
    optimizer: OptimizerReport | None = None
    _piece_durations: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    _piece_thrust: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)), repr=False)

    @property
    def duration(self) -> float:
        """Total flight time, s."""
        return float(np.sum(self.segment_durations))

    @property
    def waypoint_times(self) -> np.ndarray:
        """(N,) time at which each waypoint is passed, s."""
        return np.concatenate([[0.0], np.cumsum(self.segment_durations)])

    @property
    def hamiltonians(self) -> np.ndarray:
        """(N-1,) each segment's Hamiltonian in the paper's normalisation (``‖η‖ = 1``, no κ).

        ``H = 1 + p·v + q·(u + g)`` with ``q(0) = −η``: constant on a segment, equal to
        ``1 − 1/(accel_max ‖q_κ(0)‖)`` where ``q_κ`` is the costate scaled so that H = 0, in the
        paper's units divided by ``accel_max`` (math.md, "Scaling"). It differs between segments
        even when the waypoint velocities are optimal: the paper's normalisation rescales the
        costate at each segment's start, so a continuous ``q_κ`` still gives different values. The
        optimality measure is :attr:`costate_jumps`. NaN for ``"nlp"`` and for zero-length
        segments.
        """
        if not self.segments:
            return np.full(len(self.segment_durations), np.nan)
        out = []
        for seg in self.segments:
            q0 = self.accel_max * np.linalg.norm(seg.sensitivities.start_velocity)
            out.append(1.0 - 1.0 / q0 if q0 > 0 else np.nan)
        return np.array(out)

    @property
    def costate_jumps(self) -> np.ndarray:
        """(N-2, 3) jump of the velocity costate at each interior waypoint, s²/m.

        ``q_{i+1}(0) − q_i(T_i)`` with the costates scaled so that H = 0 on every segment (math.md,
        "Through many waypoints"). It equals ``∂(T_i + T_{i+1})/∂v_i``, the gradient of the total time
        with respect to that waypoint's velocity: zero at a truly time-optimal plan. Multiply by
        ``accel_max`` for the dimensionless measure of math.md's scaled units. NaN for ``"nlp"``.
        """
        n = len(self.waypoints)
        if not self.segments:
            return np.full((max(n - 2, 0), 3), np.nan)
        sens = [s.sensitivities for s in self.segments]
        return np.array(
            [sens[i + 1].start_velocity + sens[i].end_velocity for i in range(n - 2)]
        ).reshape(-1, 3)

    def sample(self, times: ArrayLike) -> _core.Sample:
        """Position, velocity, acceleration and thrust at times in ``[0, duration]``.

        Returns the same :class:`~tofly.Sample` as :meth:`Segment.sample`; (N, 3) arrays. At most
        :data:`MAX_SAMPLES` times per call: sample a longer series in slices.

        Raises
        ------
        InvalidInputError
            If ``times`` is not a number or a 1-D array of finite numbers in ``[0, duration]``, or has
            more than :data:`MAX_SAMPLES` entries.
        """
        scalar = as_scalar(times)
        t = np.array([scalar]) if scalar is not None else as_float_array(times, "times", (None,))
        if not np.all(np.isfinite(t)):
            raise InvalidInputError("times must be a number or a 1-D array of finite numbers")
        if t.size > MAX_SAMPLES:
            raise InvalidInputError(
                f"{t.size} sample times, more than the limit of {MAX_SAMPLES:,} per call: sample in slices "
                "of at most that many (or use a coarser time step)"
            )
        total = self.duration
        slack = 1e-12 * max(total, 1e-300)
        if np.any((t < -slack) | (t > total + slack)):
            raise InvalidInputError(f"sample times must lie in [0, duration = {total}]")
        t = np.clip(t, 0.0, total)
        sampler = self._sample_pmp if self.segments else self._sample_pieces
        if t.size <= _SAMPLE_CHUNK:
            return sampler(t)
        # Slice by slice into the result: the peak memory is the result's, and Ctrl-C is handled
        # between slices.
        out = [np.empty((t.size, 3)) for _ in range(4)]
        for a in range(0, t.size, _SAMPLE_CHUNK):
            b = min(a + _SAMPLE_CHUNK, t.size)
            part = sampler(t[a:b])
            for o, x in zip(out, (part.position, part.velocity, part.acceleration, part.thrust), strict=True):
                o[a:b] = x
        return _core.Sample(t, *out)

    def _segment_index(self, t: np.ndarray) -> np.ndarray:
        edges = self.waypoint_times
        return np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(self.segment_durations) - 1)

    def _sample_pmp(self, t: np.ndarray) -> _core.Sample:
        idx = self._segment_index(t)
        return self._sample_segments(t, idx, t - self.waypoint_times[idx])

    def _sample_segments(self, t: np.ndarray, idx: np.ndarray, local: np.ndarray) -> _core.Sample:
        """Sample segment ``idx[j]`` at its own time ``local[j]`` (clipped to the segment)."""
        s = _core.sample_segments(list(self.segments), idx.astype(np.int64), local)
        return _core.Sample(t, s.position, s.velocity, s.acceleration, s.thrust)

    def _sample_pieces(self, t: np.ndarray) -> _core.Sample:
        # Each segment starts from its own waypoint and waypoint velocity, so that the NLP's small
        # constraint defects do not accumulate along the flight.
        seg = self._segment_index(t)
        tau = t - self.waypoint_times[seg]
        dts = self._piece_durations
        acc = self._piece_thrust + self.gravity
        r = self.waypoints[seg].copy()
        v = self.waypoint_velocities[seg].copy()
        a_now = np.zeros_like(r)
        u_now = np.zeros_like(r)
        left = tau.copy()
        for k in range(dts.shape[1]):
            dt = np.minimum(left, dts[seg, k])
            a = acc[seg, k]
            active = (left > 0) | (k == 0)
            r += v * dt[:, None] + 0.5 * a * dt[:, None] ** 2
            v += a * dt[:, None]
            a_now = np.where(active[:, None], a, a_now)
            u_now = np.where(active[:, None], self._piece_thrust[seg, k], u_now)
            left = left - dt
        return _core.Sample(t, r, v, a_now, u_now)


def _verify(traj: Trajectory, caps: np.ndarray) -> None:
    """Raise SolverError unless the trajectory meets the waypoints, the thrust bound, continuity and caps."""
    lengths = np.linalg.norm(np.diff(traj.waypoints, axis=0), axis=1)
    tol = np.maximum(WAYPOINT_TOL, 1e-12 * lengths)
    if traj.segments:
        speeds = _verify_segments(traj, tol)
    else:
        speeds = _verify_pieces(traj, tol)
    over = speeds - caps
    if np.any(over > 1e-6 * np.maximum(caps, 1.0)):
        i = int(np.argmax(over))
        raise SolverError(f"verification failed: speed {speeds[i]:.6g} m/s at waypoint {i} exceeds its cap")


def _check_thrust(thrust: np.ndarray, accel_max: float) -> None:
    worst = float(np.max(np.linalg.norm(thrust, axis=-1).ravel() / accel_max - 1.0))
    if worst > THRUST_TOL:
        raise SolverError(f"verification failed: thrust exceeds accel_max by {worst:.3e} (relative)")


def _verify_segments(traj: Trajectory, tol: np.ndarray) -> np.ndarray:
    """Exact segments: 21 samples of each, from the segment itself, ends included; the waypoint speeds."""
    n = len(traj.segments)
    k = 21
    seg_idx = np.repeat(np.arange(n), k)
    local = (np.linspace(0.0, 1.0, k)[None, :] * traj.segment_durations[:, None]).ravel()
    s = traj._sample_segments(local, seg_idx, local)
    _check_thrust(s.thrust, traj.accel_max)
    # Both ends of every segment against its waypoints, position and velocity.
    ends = np.column_stack([np.arange(n) * k, np.arange(n) * k + k - 1]).ravel()
    seg = np.repeat(np.arange(n), 2)
    side = seg + np.tile([0, 1], n)
    miss = np.linalg.norm(s.position[ends] - traj.waypoints[side], axis=1)
    dv = np.linalg.norm(s.velocity[ends] - traj.waypoint_velocities[side], axis=1)
    vs = np.linalg.norm(traj.waypoint_velocities[side], axis=1) + traj.accel_max * traj.segment_durations[seg]
    bad = (miss > tol[seg]) | (dv > np.maximum(1e-9 * vs, 1e-12))
    if np.any(bad):
        j = int(np.argmax(bad))
        raise SolverError(
            f"verification failed: segment {seg[j]} misses waypoint {side[j]} by {miss[j]:.3e} m "
            f"and its velocity by {dv[j]:.3e} m/s"
        )
    # Speed at each waypoint as flown: the larger of the two segment ends that meet there.
    speeds = np.zeros(n + 1)
    np.maximum.at(speeds, side, np.linalg.norm(s.velocity[ends], axis=1))
    return speeds


def _verify_pieces(traj: Trajectory, tol: np.ndarray) -> np.ndarray:
    """The NLP's pieces: every piece's thrust, each segment integrated from its waypoint; the speeds."""
    _check_thrust(traj._piece_thrust, traj.accel_max)  # every piece, however short
    at = traj.sample(traj.waypoint_times)
    miss = np.linalg.norm(at.position[0] - traj.waypoints[0])
    if miss > WAYPOINT_TOL:
        raise SolverError(f"verification failed: the start is missed by {miss:.3e} m")
    r, v = traj.waypoints[:-1].copy(), traj.waypoint_velocities[:-1].copy()
    acc = traj._piece_thrust + traj.gravity
    for k in range(traj._piece_durations.shape[1]):
        dt = traj._piece_durations[:, k, None]
        r, v = r + v * dt + 0.5 * acc[:, k] * dt**2, v + acc[:, k] * dt
    miss_all = np.linalg.norm(r - traj.waypoints[1:], axis=1)
    jump = np.linalg.norm(v - traj.waypoint_velocities[1:], axis=1)
    if np.any(miss_all > tol) or np.any(jump > WAYPOINT_TOL):
        i = int(np.argmax(miss_all + jump))
        raise SolverError(
            f"verification failed: NLP segment {i} ends {miss_all[i]:.3e} m from its waypoint "
            f"with a velocity jump of {jump[i]:.3e} m/s"
        )
    return np.linalg.norm(at.velocity, axis=1)


def _nlp(
    wp: np.ndarray,
    accel_max: float,
    g: np.ndarray,
    v0: np.ndarray,
    vf: np.ndarray,
    caps: np.ndarray,
    switching_points: int,
    progress: ProgressCallback | None,
) -> NlpResult:
    res = solve_waypoint_nlp(
        wp,
        accel_max=accel_max * (1.0 - NLP_MARGIN),
        gravity=g,
        start_velocity=v0,
        end_velocity=vf,
        speed_cap=caps,
        settings=NlpSettings(switching_points=switching_points),
        progress=progress,
    )
    if not res.success:
        raise SolverError(f"the waypoint NLP failed: IPOPT status {res.status}")
    return res


def _segments(batch: Any, n: int) -> tuple[Any, ...]:
    segments = []
    for i in range(n):
        seg = batch.segment(i)
        if seg is None:
            raise SolverError(f"segment {i}: {batch.message(i)}")
        segments.append(seg)
    return tuple(segments)


def plan(
    waypoints: ArrayLike,
    *,
    accel_max: float,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    start_velocity: ArrayLike = (0.0, 0.0, 0.0),
    end_velocity: ArrayLike = (0.0, 0.0, 0.0),
    speed_cap: float | ArrayLike | None = None,
    method: Literal["optimal", "pmp", "nlp"] = "optimal",
    init: Literal["heuristic", "nlp"] = "heuristic",
    switching_points: int = 1,
    tolerance: float = OPTIMAL_TOL,
    max_iterations: int = 200,
    progress: ProgressCallback | None = None,
) -> Trajectory:
    """Minimum-time flight through an ordered list of waypoints, without stopping at them.

    Parameters
    ----------
    waypoints : array_like, shape (N, 3)
        2 ≤ N ≤ :data:`MAX_WAYPOINTS` waypoints, m. Consecutive duplicates raise
        :class:`~tofly.InvalidInputError`.
    accel_max : float
        Bound on the specific thrust, m/s².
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
        bound (``(N - 1)(K + 1) ≤`` :data:`tofly.nlp.MAX_PIECES`); otherwise the plan from the cheap
        start is returned, and its :attr:`Trajectory.optimizer` says how it stopped.
    switching_points : int
        K switching points per segment in the NLP (K + 1 constant-thrust pieces); the paper uses 1. At
        most :data:`tofly.nlp.MAX_SWITCHING_POINTS`, and ``(N - 1)(K + 1) ≤`` :data:`tofly.nlp.MAX_PIECES`
        for the methods that run the NLP (``"nlp"``, ``"pmp"``, ``init="nlp"``).
    tolerance : float
        ``"optimal"`` stops when the largest normalised costate jump ``accel_max ‖Δq‖`` (net of active
        caps) is below this.
    max_iterations : int
        Newton iterations of ``"optimal"`` at most, 0 to :data:`MAX_NEWTON_ITERATIONS`. Each solves every
        segment at most 41 times (a line search of up to 40 trials, and the Hessian), for each of the
        two cheap starts.
    progress : callable, optional
        ``progress(iteration, objective, inf_pr)`` per IPOPT iteration.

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
    if method not in ("optimal", "pmp", "nlp"):
        raise InvalidInputError(f"method must be 'optimal', 'pmp' or 'nlp', got {method!r}")
    if init not in ("heuristic", "nlp"):
        raise InvalidInputError(f"init must be 'heuristic' or 'nlp', got {init!r}")
    tol = positive_float("tolerance", tolerance)
    is_int = isinstance(max_iterations, (int, np.integer)) and not isinstance(max_iterations, bool)
    if not is_int or not 0 <= max_iterations <= MAX_NEWTON_ITERATIONS:
        raise InvalidInputError(
            f"max_iterations must be an integer in 0..{MAX_NEWTON_ITERATIONS}, got {max_iterations!r}"
        )
    NlpSettings(switching_points=switching_points)  # checks K even when no NLP runs
    if progress is not None and not callable(progress):
        raise InvalidInputError("progress must be callable or None")
    wp, amax, g, v0, vf, caps = waypoint_problem(
        waypoints, accel_max, gravity, start_velocity, end_velocity, speed_cap
    )
    n = len(wp)
    if n > MAX_WAYPOINTS:
        raise InvalidInputError(
            f"{n:,} waypoints, more than the limit of {MAX_WAYPOINTS:,} of tofly.plan: split the path into "
            f"plans of at most {MAX_WAYPOINTS:,} waypoints (for a survey, fewer capture points or several "
            "flights)"
        )
    if method != "optimal" or init == "nlp":
        check_nlp_size(n, switching_points)
    if method == "optimal":

        def optimise(start: NlpResult | None, label: str) -> Trajectory:
            vel, segs, iterations, evaluations, pg, stop = _core.optimize_velocities(
                wp, v0, vf, accel_max=amax, gravity=g, speed_caps=caps,
                init=None if start is None else start.waypoint_velocities,
                max_iterations=int(max_iterations), tolerance=tol,
            )
            report = OptimizerReport(label, iterations, evaluations, pg, stop, tol)
            durations = np.array([seg.duration for seg in segs])
            return Trajectory("optimal", wp, durations, vel, amax, g, start, tuple(segs), report)

        if init == "nlp":
            traj = optimise(_nlp(wp, amax, g, v0, vf, caps, switching_points, progress), "nlp")
        else:
            traj = optimise(None, "heuristic")
            fits = nlp_pieces(n, switching_points) <= MAX_PIECES
            if fits and traj.optimizer is not None and not traj.optimizer.converged:
                # The cheap starts can lead Newton into a corner of Σ T (a segment whose end
                # velocity is the fastest it can reach has a one-sided, unbounded gradient) that is
                # not the optimum, as on collinear waypoints across gravity. Retry from the NLP's
                # velocities; if IPOPT fails, or the NLP would exceed its bound, the plan from the
                # cheap start stands (it is verified below like any other; its report says how it
                # stopped).
                try:
                    start = _nlp(wp, amax, g, v0, vf, caps, switching_points, progress)
                except SolverError:
                    start = None
                if start is not None:
                    retry = optimise(start, "nlp (fallback)")
                    if retry.duration < traj.duration:
                        traj = retry
        _verify(traj, caps)
        return traj
    res = _nlp(wp, amax, g, v0, vf, caps, switching_points, progress)
    vel = res.waypoint_velocities
    if method == "nlp":
        traj = Trajectory(
            "nlp", wp, res.segment_durations.copy(), vel, amax, g, res, (),
            _piece_durations=res.piece_durations.copy(), _piece_thrust=res.thrust.copy(),
        )
    else:
        batch = _core.steer_many(wp[:-1], vel[:-1], wp[1:], vel[1:], accel_max=amax, gravity=g)
        segments = _segments(batch, n - 1)
        durations = np.array([s.duration for s in segments])
        # Each PMP segment is the proven minimum for boundary velocities that the NLP's pieces
        # also reach: if it is slower, those pieces broke the thrust bound beyond NLP_MARGIN.
        slower = durations > res.segment_durations * (1 + 1e-7) + 1e-12
        if np.any(slower):
            i = int(np.argmax(durations - res.segment_durations))
            raise SolverError(
                f"segment {i}: the exact minimum ({durations[i]:.6g} s) exceeds the NLP's time "
                f"({res.segment_durations[i]:.6g} s), so the NLP's pieces overstep the thrust bound"
            )
        traj = Trajectory("pmp", wp, durations, vel, amax, g, res, segments)
    _verify(traj, caps)
    return traj
