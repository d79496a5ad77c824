"""Trajectories: :class:`Flight`, the one interface that every planner's result satisfies, and the
results of :func:`tofly.plan`.

:class:`Flight` is what the edges (files, plots, reports, survey analysis) consume: a duration, the
waypoints and the times they are passed, and ``sample(times)`` giving a :class:`~tofly.Sample`. It is
satisfied by :class:`Trajectory` (from :func:`tofly.plan`) and
:class:`~tofly.minsnap.MinSnapTrajectory`.

:func:`tofly.plan` returns one of two representations of a :class:`Trajectory`:

- :class:`ExactTrajectory`: exact two-point segments (:class:`~tofly.Segment`), the methods
  ``"optimal"`` and ``"pmp"``;
- :class:`PiecewiseThrustTrajectory`: the NLP's piecewise-constant thrust (``"nlp"``), integrated
  exactly ("direct interpolation", the paper's eq. (interpolate)).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from ._validate import as_float_array, as_scalar
from .defaults import MAX_SAMPLES
from .errors import InvalidInputError

if TYPE_CHECKING:
    from .direct import Certificate
    from .limits import Limits
    from .nlp import NlpResult

__all__ = [
    "ExactTrajectory",
    "Flight",
    "OptimizerReport",
    "PiecewiseThrustTrajectory",
    "RampThrustTrajectory",
    "StopReason",
    "Trajectory",
    "sample_times",
]

#: Times sampled per slice within one ``sample`` call (~25 MB of intermediates).
_SAMPLE_CHUNK = 1 << 18


@runtime_checkable
class Flight(Protocol):
    """What every planned trajectory offers: tofly's plans and the minimum-snap baseline alike."""

    @property
    def waypoints(self) -> np.ndarray:
        """(N, 3) waypoints, m."""
        ...

    @property
    def segment_durations(self) -> np.ndarray:
        """(N-1,) flight time of each segment, s."""
        ...

    @property
    def duration(self) -> float:
        """Total flight time, s."""
        ...

    @property
    def waypoint_times(self) -> np.ndarray:
        """(N,) time at which each waypoint is passed, s."""
        ...

    def sample(self, times: ArrayLike) -> _core.Sample:
        """Position, velocity, acceleration and thrust at ``times`` in ``[0, duration]``."""
        ...


def sample_times(times: ArrayLike, duration: float) -> np.ndarray:
    """``times`` as a 1-D float array in ``[0, duration]`` (rounding slack clipped), or InvalidInputError.

    A number, or a 1-D array of finite numbers, at most :data:`~tofly.defaults.MAX_SAMPLES` of them.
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
    # Times computed as sums of the durations may overshoot the end by a few rounding units.
    slack = 1e-12 * max(duration, 1e-300)
    if np.any((t < -slack) | (t > duration + slack)):
        raise InvalidInputError(f"sample times must lie in [0, duration = {duration}]")
    return np.clip(t, 0.0, duration)


def sample_in_slices(t: np.ndarray, sampler: Callable[[np.ndarray], _core.Sample]) -> _core.Sample:
    """``sampler(t)``, slice by slice for long ``t``: the peak memory is the result's, and Ctrl-C is
    handled between slices."""
    if t.size <= _SAMPLE_CHUNK:
        return sampler(t)
    out = [np.empty((t.size, 3)) for _ in range(4)]
    for a in range(0, t.size, _SAMPLE_CHUNK):
        b = min(a + _SAMPLE_CHUNK, t.size)
        part = sampler(t[a:b])
        for o, x in zip(out, (part.position, part.velocity, part.acceleration, part.thrust), strict=True):
            o[a:b] = x
    return _core.Sample(t, *out)


class StopReason(str, enum.Enum):
    """Why the ``"optimal"`` method stopped: Rust's ``tofly_core::StopReason``, one member per variant.

    A ``str`` enum, so that ``report.stop == "converged"`` holds as well.
    """

    #: The projected gradient (the largest normalised costate jump, net of active caps) reached the
    #: tolerance.
    CONVERGED = "converged"
    #: No step decreases the total any more: a nonsmooth optimum, where a segment ends at the fastest
    #: velocity it can reach and its gradient is one-sided and unbounded.
    NO_DESCENT = "no_descent"
    #: The iteration limit was reached first.
    MAX_ITERATIONS = "max_iterations"


@dataclass(frozen=True)
class OptimizerReport:
    """How the ``"optimal"`` method converged.

    Attributes
    ----------
    init : str
        ``"heuristic"`` (Rust's cheap guess), ``"nlp"``, ``"nlp (fallback)"`` when the heuristic
        start did not converge and the NLP's velocities gave the better plan, or ``"hint"`` (a warm
        replan from a previous plan's velocities, ``plan(..., hint=previous)``).
    iterations, evaluations : int
        Newton iterations; evaluations of the total time (each solves every segment).
    projected_gradient : float
        ``accel_max · max_i ‖P(v − ∇T) − v‖_i`` over the interior waypoints, with ``P`` the projection
        onto the caps: the largest normalised costate jump net of active caps. Zero at a stationary
        point where the total time is differentiable.
    stop : StopReason
    tolerance : float
    stationarity : float
        The optimality measure that decides :attr:`converged` (NaN if not computed). It is
        ``projected_gradient``, except where a segment flies at full thrust in one direction (the
        first and last legs of a row of collinear waypoints): the total time has a kink there, a
        whole family of costates gives that segment's trajectory, and the jump of the one its solve
        returned need not vanish at the optimum. The measure is then ``accel_max`` times the largest
        residual of the costate jumps over that family and the caps' normal cones (one element of
        the generalised gradient, so an upper bound on its distance from zero). For ``"direct"``,
        IPOPT's dual infeasibility.
    """

    init: str
    iterations: int
    evaluations: int
    projected_gradient: float
    stop: StopReason
    tolerance: float
    stationarity: float = math.nan

    @property
    def converged(self) -> bool:
        """Whether the optimality measure reached the tolerance."""
        return self.stop is StopReason.CONVERGED


@dataclass(frozen=True, kw_only=True)
class Trajectory:
    """A verified trajectory through waypoints, as :func:`tofly.plan` returns it.

    Its concrete class is :class:`ExactTrajectory` or :class:`PiecewiseThrustTrajectory`.

    Attributes
    ----------
    method : str
        ``"optimal"``, ``"pmp"`` or ``"nlp"``; with limits, ``"exact"`` (the exact solve met them) or
        ``"direct"`` (:mod:`tofly.direct`).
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
    limits : Limits or None
        The :class:`~tofly.Limits` the trajectory was planned for and verified against (None: the
        paper's model, the thrust ball alone).
    certificate : Certificate or None
        With limits: how close to the minimum time it is (:class:`tofly.direct.Certificate`).
    """

    method: str
    waypoints: np.ndarray
    segment_durations: np.ndarray
    waypoint_velocities: np.ndarray
    accel_max: float
    gravity: np.ndarray
    nlp: NlpResult | None = None
    segments: tuple[_core.Segment, ...] = ()
    optimizer: OptimizerReport | None = None
    limits: Limits | None = None
    certificate: Certificate | None = None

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
        return np.array([sens[i + 1].start_velocity + sens[i].end_velocity for i in range(n - 2)]).reshape(
            -1, 3
        )

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment flown at each time ``t`` (the later one at a waypoint)."""
        edges = self.waypoint_times
        return np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(self.segment_durations) - 1)

    def sample(self, times: ArrayLike) -> _core.Sample:
        """Position, velocity, acceleration and thrust at times in ``[0, duration]``.

        Returns the same :class:`~tofly.Sample` as :meth:`Segment.sample`; (N, 3) arrays. At most
        :data:`~tofly.defaults.MAX_SAMPLES` times per call: sample a longer series in slices.

        Raises
        ------
        InvalidInputError
            If ``times`` is not a number or a 1-D array of finite numbers in ``[0, duration]``, or has
            more than :data:`~tofly.defaults.MAX_SAMPLES` entries.
        """
        return sample_in_slices(sample_times(times, self.duration), self._sample)

    def _sample(self, t: np.ndarray) -> _core.Sample:
        raise NotImplementedError(f"{type(self).__name__} does not say how it is sampled")


@dataclass(frozen=True, kw_only=True)
class ExactTrajectory(Trajectory):
    """Exact two-point segments (methods ``"optimal"`` and ``"pmp"``): :attr:`segments` is set."""

    def sample_segments(self, t: np.ndarray, idx: np.ndarray, local: np.ndarray) -> _core.Sample:
        """Sample segment ``idx[j]`` at its own time ``local[j]`` (clipped to the segment), labelled ``t``."""
        s = _core.sample_segments(list(self.segments), idx.astype(np.int64), local)
        return _core.Sample(t, s.position, s.velocity, s.acceleration, s.thrust)

    def _sample(self, t: np.ndarray) -> _core.Sample:
        idx = self.segment_index(t)
        return self.sample_segments(t, idx, t - self.waypoint_times[idx])


@dataclass(frozen=True, kw_only=True)
class PiecewiseThrustTrajectory(Trajectory):
    """The NLP's piecewise-constant thrust (method ``"nlp"``).

    Attributes
    ----------
    piece_durations : numpy.ndarray, shape (N-1, K+1)
        Duration of each constant-thrust piece of each segment, s.
    piece_thrust : numpy.ndarray, shape (N-1, K+1, 3)
        Thrust of each piece, m/s².
    """

    piece_durations: np.ndarray
    piece_thrust: np.ndarray

    def integrate_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """(N-1, 3) positions and velocities at each segment's end, each segment integrated exactly from
        its own waypoint and waypoint velocity."""
        r, v = self.waypoints[:-1].copy(), self.waypoint_velocities[:-1].copy()
        acc = self.piece_thrust + self.gravity
        for k in range(self.piece_durations.shape[1]):
            dt = self.piece_durations[:, k, None]
            r, v = r + v * dt + 0.5 * acc[:, k] * dt**2, v + acc[:, k] * dt
        return r, v

    def _sample(self, t: np.ndarray) -> _core.Sample:
        # Each segment starts from its own waypoint and waypoint velocity, so that the NLP's small
        # constraint defects do not accumulate along the flight.
        seg = self.segment_index(t)
        tau = t - self.waypoint_times[seg]
        dts = self.piece_durations
        acc = self.piece_thrust + self.gravity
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
            u_now = np.where(active[:, None], self.piece_thrust[seg, k], u_now)
            left = left - dt
        return _core.Sample(t, r, v, a_now, u_now)


@dataclass(frozen=True, kw_only=True)
class RampThrustTrajectory(Trajectory):
    """Continuous, piecewise-linear thrust (method ``"direct"``: :mod:`tofly.direct`, under
    :class:`~tofly.Limits`), integrated exactly from the first waypoint.

    On a ramp of duration ``h`` from node ``u_j`` to ``u_{j+1}``, at local time ``σ``:
    ``u = u_j + (u_{j+1} − u_j) σ/h``, ``v = v_j + (u_j + g) σ + (u_{j+1} − u_j) σ²/(2h)`` and
    ``r = r_j + v_j σ + (u_j + g) σ²/2 + (u_{j+1} − u_j) σ³/(6h)``. The jerk is constant on a ramp.

    Attributes
    ----------
    piece_durations : numpy.ndarray, shape (K,)
        Duration of each ramp, s.
    node_thrust : numpy.ndarray, shape (K + 1, 3)
        Thrust at each node, m/s².
    waypoint_nodes : numpy.ndarray of int, shape (N,)
        The node at which each waypoint is passed (0 for the first, K for the last).
    """

    piece_durations: np.ndarray
    node_thrust: np.ndarray
    waypoint_nodes: np.ndarray

    @property
    def node_times(self) -> np.ndarray:
        """(K + 1,) time of each node, s."""
        return np.concatenate([[0.0], np.cumsum(self.piece_durations)])

    def node_states(self) -> tuple[np.ndarray, np.ndarray]:
        """(K + 1, 3) position and velocity at each node, integrated exactly from the first waypoint."""
        h = self.piece_durations[:, None]
        u0, u1 = self.node_thrust[:-1], self.node_thrust[1:]
        dv = h * (u0 + u1) / 2 + self.gravity * h
        v = self.waypoint_velocities[0] + np.concatenate([np.zeros((1, 3)), np.cumsum(dv, axis=0)])
        dr = h * v[:-1] + h**2 * (u0 / 3 + u1 / 6) + self.gravity * h**2 / 2
        r = self.waypoints[0] + np.concatenate([np.zeros((1, 3)), np.cumsum(dr, axis=0)])
        return r, v

    @property
    def piece_jerk(self) -> np.ndarray:
        """(K, 3) the constant jerk ``du/dt`` of each ramp, m/s³."""
        return np.diff(self.node_thrust, axis=0) / self.piece_durations[:, None]

    def _sample(self, t: np.ndarray) -> _core.Sample:
        edges = self.node_times
        j = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(self.piece_durations) - 1)
        r, v = self.node_states()
        s = (t - edges[j])[:, None]
        h = self.piece_durations[j][:, None]
        u0 = self.node_thrust[j]
        du = self.node_thrust[j + 1] - u0
        a0 = u0 + self.gravity
        frac = np.divide(s, h, out=np.zeros_like(s), where=h > 0)
        u = u0 + du * frac
        vel = v[j] + a0 * s + du * frac * s / 2
        pos = r[j] + v[j] * s + a0 * s**2 / 2 + du * frac * s**2 / 6
        return _core.Sample(t, pos, vel, u + self.gravity, u)
