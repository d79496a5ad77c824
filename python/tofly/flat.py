"""Flat outputs and a feasibility report for every tofly trajectory (issue 16, parts 1 and 2).

:func:`flat_outputs` gives what a quadrotor controller consumes at given times: position to snap,
collective thrust, attitude, body rates and yaw. :func:`feasibility` gives the largest tilt, body
rate, thrust rate, speed, climb and descent rate of a whole flight, each with its time. Both take a
:class:`tofly.Segment`, an :class:`~tofly.ExactTrajectory` (``"optimal"``, ``"pmp"``), a
:class:`~tofly.PiecewiseThrustTrajectory` (``"nlp"``) or a :class:`~tofly.minsnap.MinSnapTrajectory`;
anything else raises :class:`~tofly.InvalidInputError`.

Frames
------
World ENU (x east, y north, z up) by default, but gravity may be any vector: "up" is
``e = −g/‖g‖`` (``+z`` in zero gravity), and yaw ψ is measured about ``e`` from ``e1`` (world x
projected on the horizontal plane, or world y if x is nearly vertical) towards ``e2 = e × e1``; with
gravity along −z, ``e1, e2`` are the world x and y axes. Attitudes are quaternions, scalar last
``(x, y, z, w)`` as :meth:`scipy.spatial.transform.Rotation.from_quat` reads them, body to world, with
the body z axis along the thrust; consecutive quaternions have a non-negative dot product (no sign
flips), the first with ``w ≥ 0``.

Thrust direction and its derivatives (exact segments)
-----------------------------------------------------
The thrust is ``u = A b`` with ``A = accel_max`` and ``b = −q/‖q‖``, the velocity costate being the
line ``q(t) = q0 − p t`` (``p`` the constant position costate; math.md, "Costate, Hamiltonian,
sensitivities"). With ``n = ‖q‖``, ``q̇ = −p`` and ``ṅ = b·p``:

- jerk ``u̇ = A ḃ``, ``ḃ = (I − b bᵀ) p / ‖q‖`` (the note's ``−(I − b bᵀ) ξ/‖w‖``, as ``p/‖q‖ = −ξ/‖w‖``);
- snap ``ü = A b̈``, ``b̈ = −‖ḃ‖² b − 2 (b·p / ‖q‖) ḃ`` (differentiate ``(p − (b·p) b)/n`` and use
  ``ḃ·p = n ‖ḃ‖²``).

Both come from the costates in closed form, never from finite differences. They blow up where the
costate line passes near zero (``‖ḃ‖ = ‖p‖ d/‖q‖²``, largest ``‖p‖/d`` at ``t* = q0·p/‖p‖²``, with
``d`` the line's distance from the origin): mid-row on surveys, and at the bang-bang switch of a
vertical move, where ``d`` is a rounding error. The value returned there is the formula's, finite
unless ``‖q‖ = 0`` exactly (NaN then), and :attr:`FlatOutputs.near_switch` flags the samples where
``‖q‖ ≤ 1e-6 (‖q(0)‖ + ‖p‖ T)`` (:data:`NEAR_SWITCH_RTOL`): there the thrust direction turns through
up to 180° in about ``2d/‖p‖`` (in effect a jump), and the relative accuracy of the rate is only
``~1e-16 (‖q(0)‖ + ‖p‖ T)/‖q‖``.

On the NLP's pieces the thrust is constant: jerk = snap = 0 inside every piece. On min-snap, jerk
and snap are the polynomial's own derivatives (``evaluate(order=3, 4)``) and ``ḃ = (I − b bᵀ) u̇/‖u‖``.

Thrust jumps
------------
The thrust is discontinuous at the NLP's piece boundaries and at the waypoints of an exact plan
whose velocity costate jumps (``"pmp"``, or a speed cap); not on one segment, nor on min-snap (C⁶).
Those jumps are listed as :class:`ThrustJump` ``(time, Δu)`` with ``Δu = u(t⁺) − u(t⁻)`` wherever
``‖Δu‖ > 1e-9 ×`` the thrust scale (:data:`JUMP_RTOL`; an ``"optimal"`` plan's are ~1e-12 of it)
instead of an infinite jerk. At a jump instant every output is the right limit, from the piece or
segment that starts there (at the final time, the left limit): jerk and snap there are one-sided, and
the impulse is in :attr:`FlatOutputs.thrust_jumps`.

Attitude and body rates
-----------------------
With ``x_c = cos ψ e1 + sin ψ e2``, ``y_c = −sin ψ e1 + cos ψ e2`` and body z ``= b``:

- ``attitude="zyx"`` (default): ``x_b = y_c × b / ‖y_c × b‖``, ``y_b = b × x_b``. Then
  ``x_b ⊥ y_c``, so the body x axis's heading is ψ exactly (ψ is the ZYX Euler
  yaw, ``Rotation.as_euler("ZYX")[0]``, PX4's convention) while the thrust points above the horizon
  (``b·e > 0``); below it (the point mass's downward thrust when braking a climb) the heading is
  ``ψ + π``. Singular where ``b ∥ y_c``.
- ``attitude="mellinger"``: Mellinger & Kumar (2011), as rotorpy's SE(3) controller builds it:
  ``y_b = b × x_c / ‖b × x_c‖``, ``x_b = y_b × b``. Then ``y_b ⊥ x_c``; the heading of ``x_b`` is ψ
  only when the vehicle tilts about one axis. Singular where ``b ∥ x_c``.

With ``ω = p x_b + q y_b + r z_b`` (body rates ``(p, q, r)``, rad/s), ``ḃ = ω × b`` gives
``p = −ḃ·y_b`` and ``q = ḃ·x_b``. Differentiating the constraint of the construction gives ``r``:

- zyx (``x_b·y_c = 0``, ``s = ‖y_c × b‖``): ``r = q (b·y_c)/s + ψ̇ (b·e)/s²``;
- mellinger (``y_b·x_c = 0``, ``s = ‖b × x_c‖``): ``r = p (b·x_c)/s + ψ̇ (b·e)/s²``. (The paper's
  ``r = ψ̇ (z_w·z_b)`` is the first-order approximation at small tilt.)

At ``s ≤ 1e-9`` (:data:`HEADING_TOL`) the construction falls back to its limit from above the
horizon (``x_b = x_c`` for zyx, ``y_b = y_c`` for mellinger), ``r`` is NaN and
:attr:`FlatOutputs.heading_singular` is set. In free fall (``‖u‖ ≤ 1e-9`` m/s²,
:data:`FREE_FALL_THRUST`) the attitude is undefined: attitude and body rates are NaN and
:attr:`FlatOutputs.free_fall` is set.

Yaw
---
A :class:`YawPolicy`, or shorthand: a number (a fixed angle, rad; default 0), ``"velocity"``, a (3,)
point to look at or a callable ``yaw(t) -> float``. The yaw returned is unwrapped (continuous); its
heading is ``yaw mod 2π``. The ``times`` must be non-decreasing, since holding a heading and the
yaw-rate limit run along the samples.

A comparison with limits (issue 15's ``Limits``) does not exist yet: every field of
:class:`FeasibilityReport` is a maximum with its time, so that a future ``within(limits)`` compares
each limit with one field.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

from . import _core
from ._validate import as_float_array, is_integer, is_real, number, show
from .defaults import MAX_SAMPLES
from .errors import InvalidInputError
from .limits import Limits
from .minsnap import MinSnapTrajectory
from .trajectory import ExactTrajectory, PiecewiseThrustTrajectory, RampThrustTrajectory, sample_times
from .verify import LIMIT_RTOL

__all__ = [
    "DEFAULT_SAMPLES",
    "FREE_FALL_THRUST",
    "HEADING_TOL",
    "JUMP_RTOL",
    "NEAR_SWITCH_RTOL",
    "Extreme",
    "FeasibilityReport",
    "FlatOutputs",
    "ThrustJump",
    "YawPolicy",
    "feasibility",
    "flat_outputs",
]

#: Specific thrust (m/s²) at or below which the attitude is undefined (free fall).
FREE_FALL_THRUST = 1e-9
#: ``‖y_c × b‖`` (zyx) or ``‖b × x_c‖`` (mellinger) at or below which the heading is singular.
HEADING_TOL = 1e-9
#: ``‖q(t)‖ / (‖q(0)‖ + ‖p‖ T)`` at or below which a sample is flagged ``near_switch``.
NEAR_SWITCH_RTOL = 1e-6
#: A thrust jump is listed when ``‖Δu‖`` exceeds this times the thrust scale (``accel_max``; min-snap:
#: its largest thrust at the segment ends).
JUMP_RTOL = 1e-9
#: Default number of samples of :func:`feasibility` (spread over the arcs by duration).
DEFAULT_SAMPLES = 10_001
#: Default horizontal speed (m/s) below which ``YawPolicy.velocity`` holds its heading.
DEFAULT_MIN_SPEED = 0.5
#: Default horizontal distance (m) below which ``YawPolicy.look_at`` holds its heading.
DEFAULT_MIN_DISTANCE = 0.5
#: A thrust jump turning the direction by more than this (rad) is an attitude jump (infinite body rate).
_DIRECTION_JUMP_TOL = 1e-9

Trajectoryish = Any  # Segment | ExactTrajectory | PiecewiseThrustTrajectory | MinSnapTrajectory
AttitudeConvention = Literal["zyx", "mellinger"]


# --------------------------------------------------------------------------------------------------
# Public result types


class ThrustJump(NamedTuple):
    """A discontinuity of the thrust: at ``time`` (s) the thrust changes by ``delta`` = u(t⁺) − u(t⁻)
    ((3,), m/s²), an impulse of the jerk."""

    time: float
    delta: np.ndarray


class Extreme(NamedTuple):
    """The largest value of a quantity along a flight and the time (s) where it occurs (NaN, NaN if the
    quantity is undefined everywhere)."""

    value: float
    time: float


@dataclass(frozen=True, eq=False)
class FlatOutputs:
    """Flat outputs at the sample times; every array has time on its first axis.

    Attributes
    ----------
    time : (N,) s
    position, velocity, acceleration : (N, 3) m, m/s, m/s² (acceleration = thrust + gravity)
    jerk, snap : (N, 3) m/s³, m/s⁴ (exact; one-sided at a thrust jump, see :attr:`thrust_jumps`)
    thrust : (N, 3) specific thrust u, m/s²
    collective_thrust : (N,) ``‖u‖``, m/s²
    attitude : (N, 4) quaternions (x, y, z, w), body to world, body z along the thrust; NaN in free fall
    body_rates : (N, 3) ``(p, q, r)`` rad/s in the body frame; NaN in free fall, r NaN where the heading
        is singular
    yaw, yaw_rate : (N,) rad (unwrapped), rad/s
    thrust_jumps : tuple of ThrustJump, the jumps within ``[time[0], time[-1]]``
    free_fall, heading_singular, near_switch : (N,) bool flags (see the module's documentation)
    up : (3,) the unit vector "up", ``−g/‖g‖``
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    thrust: np.ndarray
    collective_thrust: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    thrust_jumps: tuple[ThrustJump, ...]
    free_fall: np.ndarray
    heading_singular: np.ndarray
    near_switch: np.ndarray
    up: np.ndarray


# --------------------------------------------------------------------------------------------------
# Yaw policies


@dataclass(frozen=True)
class YawPolicy:
    """How the yaw is chosen along a flight. Build one with :meth:`fixed`, :meth:`velocity`,
    :meth:`look_at` or :meth:`function`.

    Attributes
    ----------
    kind : {"fixed", "velocity", "look_at", "function"}
    angle : float
        The fixed yaw, rad (``"fixed"``).
    point : tuple of 3 floats or None
        The point to look at, m (``"look_at"``): a camera's region of interest; only its heading counts.
    fn : callable or None
        ``yaw(t) -> float`` (``"function"``), rad, called at each sample time in ``[0, duration]``.
    threshold : float
        ``"velocity"``: the horizontal speed (m/s) below which the last heading is held;
        ``"look_at"``: the horizontal distance (m) to the point below which it is held.
    initial : float or None
        The heading held before the first sample above the threshold; None for that first heading.
    rate_limit : float or None
        Largest yaw rate, rad/s. Applied along the given samples, causally: each sample's yaw moves
        from the previous one towards the policy's by at most ``rate_limit × Δt``; the yaw rate is
        ``±rate_limit`` where the limit acts and the policy's (clipped) elsewhere. So the limited yaw
        depends on the sampling: sample at least as densely as the vehicle's own control loop.

    Yaw rate: exact for ``"fixed"`` (0), ``"velocity"`` (``(v_h × a_h)·e/‖v_h‖²``) and ``"look_at"``
    (``(d_h × ḋ_h)·e/‖d_h‖²``, ``d`` the vector to the point), 0 while a heading is held; for
    ``"function"``, central differences of ``fn`` with step ``2⁻²⁰ max(1, duration)`` s (one-sided of
    second order at the ends of ``[0, duration]``), accurate to about 1e-9 rad/s for a smooth ``fn``.
    """

    kind: Literal["fixed", "velocity", "look_at", "function"] = "fixed"
    angle: float = 0.0
    point: tuple[float, float, float] | None = None
    fn: Callable[[float], float] | None = None
    threshold: float = 0.0
    initial: float | None = None
    rate_limit: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("fixed", "velocity", "look_at", "function"):
            raise InvalidInputError(
                f"yaw policy kind must be fixed, velocity, look_at or function, got {show(self.kind)}"
            )
        _finite("yaw angle", self.angle)
        _finite("yaw threshold", self.threshold)
        if self.threshold < 0:
            raise InvalidInputError(f"yaw threshold must be >= 0, got {show(self.threshold)}")
        if self.initial is not None:
            _finite("initial yaw", self.initial)
        if self.rate_limit is not None and not (_finite("yaw rate_limit", self.rate_limit) > 0):
            raise InvalidInputError(f"yaw rate_limit must be > 0 (rad/s), got {show(self.rate_limit)}")
        if self.kind == "look_at":
            if self.point is None:
                raise InvalidInputError("a look_at yaw policy needs a point")
            pt = as_float_array(self.point, "yaw look_at point", (3,))
            if not np.all(np.isfinite(pt)):
                raise InvalidInputError(f"yaw look_at point must be finite, got {show(pt)}")
        if self.kind == "function" and not callable(self.fn):
            raise InvalidInputError(f"a function yaw policy needs a callable yaw(t), got {show(self.fn)}")

    @classmethod
    def fixed(cls, angle: float = 0.0, *, rate_limit: float | None = None) -> YawPolicy:
        """A constant yaw ``angle`` (rad)."""
        return cls("fixed", angle=_finite("yaw angle", angle), rate_limit=rate_limit)

    @classmethod
    def velocity(
        cls, *, min_speed: float = DEFAULT_MIN_SPEED, initial: float | None = None,
        rate_limit: float | None = None,
    ) -> YawPolicy:
        """Heading along the horizontal velocity; the last heading is held while the horizontal speed is
        below ``min_speed`` (m/s, default 0.5)."""
        return cls("velocity", threshold=min_speed, initial=initial, rate_limit=rate_limit)

    @classmethod
    def look_at(
        cls, point: ArrayLike, *, min_distance: float = DEFAULT_MIN_DISTANCE, initial: float | None = None,
        rate_limit: float | None = None,
    ) -> YawPolicy:
        """Heading towards ``point`` ((3,), m); held while the point is within ``min_distance`` (m,
        default 0.5) horizontally."""
        pt = as_float_array(point, "yaw look_at point", (3,))
        return cls("look_at", point=(float(pt[0]), float(pt[1]), float(pt[2])), threshold=min_distance,
                   initial=initial, rate_limit=rate_limit)

    @classmethod
    def function(cls, fn: Callable[[float], float], *, rate_limit: float | None = None) -> YawPolicy:
        """The yaw ``fn(t)`` (rad) at each time ``t`` (s)."""
        return cls("function", fn=fn, rate_limit=rate_limit)

    def describe(self) -> str:
        """A short description, for reports."""
        text = {
            "fixed": f"fixed {self.angle:.6g} rad",
            "velocity": f"along the velocity (held below {self.threshold:g} m/s)",
            "look_at": f"looking at {self.point} (held within {self.threshold:g} m)",
            "function": f"yaw(t) = {getattr(self.fn, '__name__', 'a callable')}",
        }[self.kind]
        return text + (f", rate-limited to {self.rate_limit:g} rad/s" if self.rate_limit is not None else "")


YawLike = Any  # YawPolicy | float | Literal["velocity"] | ArrayLike (3,) | Callable[[float], float]


def _finite(name: str, value: Any) -> float:
    v = number(name, value)
    if not math.isfinite(v):
        raise InvalidInputError(f"{name} must be finite, got {show(value)}")
    return v


def _as_policy(yaw: YawLike) -> YawPolicy:
    if isinstance(yaw, YawPolicy):
        return yaw
    if is_real(yaw):
        return YawPolicy.fixed(yaw)
    if isinstance(yaw, str):
        if yaw == "velocity":
            return YawPolicy.velocity()
        raise InvalidInputError(f"yaw as text must be 'velocity', got {yaw!r}")
    if callable(yaw):
        return YawPolicy.function(yaw)
    if isinstance(yaw, (np.ndarray, Sequence)) and np.shape(yaw) == (3,):
        return YawPolicy.look_at(yaw)
    raise InvalidInputError(
        "yaw must be a YawPolicy, a number (a fixed angle, rad), 'velocity', a (3,) point to look at "
        f"or a callable yaw(t), got {type(yaw).__name__} {show(yaw)}"
    )


def _attitude_convention(attitude: object) -> AttitudeConvention:
    if attitude not in ("zyx", "mellinger"):
        raise InvalidInputError(f"attitude must be 'zyx' or 'mellinger', got {show(attitude)}")
    return attitude  # type: ignore[return-value]


# --------------------------------------------------------------------------------------------------
# Frames


@dataclass(frozen=True)
class _Frame:
    up: np.ndarray
    e1: np.ndarray
    e2: np.ndarray


def _frame(gravity: ArrayLike) -> _Frame:
    g = np.asarray(gravity, dtype=float).reshape(3)
    n = float(np.linalg.norm(g))
    up = -g / n if n > 0 else np.array([0.0, 0.0, 1.0])
    ref = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ up) * up
    e1 /= np.linalg.norm(e1)
    return _Frame(up, e1, np.cross(up, e1))


# --------------------------------------------------------------------------------------------------
# Kinematics on arcs (the smooth pieces of a flight)


@dataclass
class _Kin:
    """State, thrust and its derivatives at some times; ``bdot`` is the thrust direction's rate."""

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    thrust: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    bdot: np.ndarray
    near_switch: np.ndarray

    @staticmethod
    def concat(parts: list[_Kin]) -> _Kin:
        if not parts:
            e3, e1 = np.empty((0, 3)), np.empty(0)
            return _Kin(e1, e3, e3, e3, e3, e3, e3, e3, np.empty(0, bool))
        return _Kin(*(np.concatenate([getattr(p, f) for p in parts]) for f in _KIN_FIELDS))


_KIN_FIELDS = (
    "time", "position", "velocity", "acceleration", "thrust", "jerk", "snap", "bdot", "near_switch",
)


@dataclass(frozen=True)
class _Arc:
    """A smooth piece of a flight: ``evaluate(local)`` at local times in ``[0, duration]``."""

    start: float
    duration: float
    evaluate: Callable[[np.ndarray], _Kin]
    constant_thrust: bool = False  # an NLP piece
    switch: float | None = None  # local time of the smallest ‖q‖ (exact segments)


@dataclass(frozen=True)
class _Model:
    name: str
    arcs: tuple[_Arc, ...]
    frame: _Frame
    duration: float
    thrust_scale: float
    #: ``(u(t⁻), u(t⁺))`` at the boundaries between consecutive arcs, each (len(arcs) − 1, 3).
    boundary_thrust: Callable[[], tuple[np.ndarray, np.ndarray]]

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc index (the arc that starts there at a boundary) and local time of each time."""
        starts = np.array([a.start for a in self.arcs])
        durs = np.array([a.duration for a in self.arcs])
        idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.arcs) - 1)
        return idx, np.clip(t - starts[idx], 0.0, durs[idx])

    def evaluate(self, t: np.ndarray) -> _Kin:
        """Kinematics at non-decreasing times (right limits at arc boundaries)."""
        if t.size == 0:
            return _Kin.concat([])
        idx, local = self.locate(t)
        cuts = np.flatnonzero(np.diff(idx)) + 1
        parts = []
        for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [t.size]]), strict=True):
            k = self.arcs[idx[a]].evaluate(local[a:b])
            k.time = t[a:b].copy()
            parts.append(k)
        return _Kin.concat(parts)

    def jumps(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """``(time, u(t⁻), u(t⁺))`` at every arc boundary where the thrust jumps."""
        if len(self.arcs) < 2:
            return []
        before, after = self.boundary_thrust()
        big = np.linalg.norm(after - before, axis=1) > JUMP_RTOL * self.thrust_scale
        return [(self.arcs[k + 1].start, before[k], after[k]) for k in np.flatnonzero(big)]


def _zeros_kin(local: np.ndarray, position: np.ndarray, velocity: np.ndarray, thrust: np.ndarray,
               gravity: np.ndarray) -> _Kin:
    z = np.zeros((local.size, 3))
    return _Kin(local.copy(), position, velocity, thrust + gravity, thrust, z, z.copy(), z.copy(),
                np.zeros(local.size, bool))


def _segment_arc(seg: _core.Segment, start: float) -> _Arc:
    duration = float(seg.duration)
    g = np.asarray(seg.gravity, float)
    p, q0 = seg.costates(0.0)
    q0 = q0[0]
    pn = float(np.linalg.norm(p))
    scale = float(np.linalg.norm(q0)) + pn * duration
    switch = float(np.clip(q0 @ p / pn**2, 0.0, duration)) if pn > 0 and np.isfinite(pn) else None

    segs = [seg]

    def evaluate(local: np.ndarray) -> _Kin:
        # sample_segments rather than Segment.sample, and the costate line q(t) = q(0) − p t (exact: p is
        # constant) rather than Segment.costates: both read a numpy array of times much faster.
        s = _core.sample_segments(segs, np.zeros(local.size, np.int64), local)
        u = s.thrust
        a_mag = np.linalg.norm(u, axis=1)
        q = q0[None, :] - local[:, None] * p[None, :]
        n = np.linalg.norm(q, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            b = -q / n[:, None]
            bp = b @ p
            bdot = (p[None, :] - bp[:, None] * b) / n[:, None]
            bddot = -np.sum(bdot**2, axis=1)[:, None] * b - 2.0 * (bp / n)[:, None] * bdot
            near = n <= NEAR_SWITCH_RTOL * scale
        return _Kin(local.copy(), s.position, s.velocity, u + g, u, a_mag[:, None] * bdot,
                    a_mag[:, None] * bddot, bdot, near)

    return _Arc(start, duration, evaluate, switch=switch)


def _no_boundaries() -> tuple[np.ndarray, np.ndarray]:
    return np.empty((0, 3)), np.empty((0, 3))


def _nlp_arcs(traj: PiecewiseThrustTrajectory) -> list[tuple[_Arc, np.ndarray]]:
    """Every piece of positive duration, with its thrust."""
    arcs = []
    g = np.asarray(traj.gravity, float)
    starts = traj.waypoint_times
    total = traj.duration
    for i in range(traj.piece_durations.shape[0]):
        offset = float(starts[i])
        for k in range(traj.piece_durations.shape[1]):
            dt = float(traj.piece_durations[i, k])
            if dt > 0:
                u = traj.piece_thrust[i, k].astype(float)
                arcs.append((_piece_arc(traj, offset, dt, u, g, total), u))
            offset += dt
    return arcs


def _piece_arc(traj: PiecewiseThrustTrajectory, start: float, dt: float, u: np.ndarray, g: np.ndarray,
               total: float) -> _Arc:
    def evaluate(local: np.ndarray) -> _Kin:
        s = traj.sample(np.clip(start + local, 0.0, total))
        return _zeros_kin(local, s.position, s.velocity, np.tile(u, (local.size, 1)), g)

    return _Arc(start, dt, evaluate, constant_thrust=True)


def _ramp_arc(traj: RampThrustTrajectory, start: float, h: float, u0: np.ndarray, u1: np.ndarray,
              total: float) -> _Arc:
    jerk = (u1 - u0) / h

    def evaluate(local: np.ndarray) -> _Kin:
        s = traj.sample(np.clip(start + local, 0.0, total))
        u = s.thrust
        f = np.linalg.norm(u, axis=1)
        j = np.tile(jerk, (local.size, 1))
        with np.errstate(invalid="ignore", divide="ignore"):
            b = u / f[:, None]
            bdot = (j - np.sum(j * b, axis=1)[:, None] * b) / f[:, None]
        return _Kin(local.copy(), s.position, s.velocity, s.acceleration, u, j, np.zeros_like(j), bdot,
                    np.zeros(local.size, bool))

    return _Arc(start, h, evaluate)


def _minsnap_arc(traj: MinSnapTrajectory, start: float, dt: float, g: np.ndarray, total: float) -> _Arc:
    def evaluate(local: np.ndarray) -> _Kin:
        t = np.clip(start + local, 0.0, total)
        r, v, a, j, sn = (traj.evaluate(t, k) for k in range(5))
        u = a - g
        f = np.linalg.norm(u, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            b = u / f[:, None]
            bdot = (j - np.sum(j * b, axis=1)[:, None] * b) / f[:, None]
        return _Kin(local.copy(), r, v, a, u, j, sn, bdot, np.zeros(local.size, bool))

    return _Arc(start, dt, evaluate)


def _model(traj: Trajectoryish) -> _Model:
    name = type(traj).__name__
    if isinstance(traj, _core.Segment):
        return _Model(name, (_segment_arc(traj, 0.0),), _frame(traj.gravity), float(traj.duration),
                      float(traj.accel_max), _no_boundaries)
    if isinstance(traj, ExactTrajectory):
        pairs = [(s, float(t0)) for s, t0 in zip(traj.segments, traj.waypoint_times, strict=False)]
        kept = [(s, t0) for s, t0 in pairs if s.duration > 0] or pairs[:1]
        segs = [s for s, _ in kept]

        def exact_boundaries() -> tuple[np.ndarray, np.ndarray]:
            n = len(segs) - 1
            ends = np.array([s.duration for s in segs[:-1]], float)
            before = _core.sample_segments(segs, np.arange(n, dtype=np.int64), ends).thrust
            after = _core.sample_segments(segs, np.arange(1, n + 1, dtype=np.int64), np.zeros(n)).thrust
            return before, after

        arcs = tuple(_segment_arc(s, t0) for s, t0 in kept)
        return _Model(name, arcs, _frame(traj.gravity), traj.duration, float(traj.accel_max),
                      exact_boundaries)
    if isinstance(traj, PiecewiseThrustTrajectory):
        pieces = _nlp_arcs(traj)
        if not pieces:
            raise InvalidInputError("the NLP trajectory has no piece of positive duration")
        thrusts = np.array([u for _, u in pieces])
        return _Model(name, tuple(a for a, _ in pieces), _frame(traj.gravity), traj.duration,
                      float(traj.accel_max), lambda: (thrusts[:-1], thrusts[1:]))
    if isinstance(traj, RampThrustTrajectory):
        # Continuous thrust: no jumps. The jerk is constant on each ramp and steps at the nodes (snap 0
        # inside a ramp, an impulse at a node).
        times, u = traj.node_times, traj.node_thrust
        keep = np.flatnonzero(traj.piece_durations > 0)
        arcs = tuple(_ramp_arc(traj, float(times[i]), float(traj.piece_durations[i]), u[i], u[i + 1],
                               traj.duration) for i in keep)
        inner = u[keep[1:]]
        return _Model(name, arcs, _frame(traj.gravity), traj.duration, float(traj.accel_max),
                      lambda: (inner, inner))
    if isinstance(traj, MinSnapTrajectory):
        g = np.asarray(traj.gravity, float)
        total = traj.duration
        arcs = tuple(_minsnap_arc(traj, float(t0), float(dt), g, total)
                     for t0, dt in zip(traj.waypoint_times, traj.segment_durations, strict=False))
        # Acceleration at both ends of every polynomial, from its coefficients (τ = 0 and τ = 1).
        c, dts = traj.coefficients, traj.segment_durations[:, None]
        k = np.arange(c.shape[1])
        start = 2.0 * c[:, 2] / dts**2 - g
        end = np.einsum("k,ikd->id", k * (k - 1.0), c) / dts**2 - g
        scale = float(np.max(np.linalg.norm(np.concatenate([start, end]), axis=1)))
        return _Model(name, arcs, _frame(g), total, max(scale, FREE_FALL_THRUST),
                      lambda: (end[:-1], start[1:]))
    raise InvalidInputError(
        "flat outputs need a tofly.Segment, ExactTrajectory, PiecewiseThrustTrajectory, "
        f"RampThrustTrajectory or MinSnapTrajectory, got {name}"
    )


# --------------------------------------------------------------------------------------------------
# Yaw along a series


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def _heading(x: np.ndarray, y: np.ndarray, dx: np.ndarray, dy: np.ndarray, ok: np.ndarray,
             initial: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Heading of (x, y) and its rate from (dx, dy) where ``ok``; the last heading held elsewhere."""
    n = x.size
    raw = np.arctan2(y, x)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(ok, (x * dy - y * dx) / (x * x + y * y), 0.0)
    good = np.flatnonzero(ok)
    first = initial if initial is not None else (float(raw[good[0]]) if good.size else 0.0)
    # Forward fill: each sample takes the last heading at or before it.
    last = np.maximum.accumulate(np.where(ok, np.arange(n), -1)) if n else np.empty(0, int)
    psi = np.where(last >= 0, raw[np.maximum(last, 0)], first)
    return np.unwrap(psi) if n else psi, rate


def _yaw_series(
    policy: YawPolicy, frame: _Frame, kin: _Kin, duration: float
) -> tuple[np.ndarray, np.ndarray]:
    t = kin.time
    n = t.size
    if policy.kind == "fixed":
        psi, rate = np.full(n, policy.angle), np.zeros(n)
    elif policy.kind == "velocity":
        vx, vy = kin.velocity @ frame.e1, kin.velocity @ frame.e2
        ax, ay = kin.acceleration @ frame.e1, kin.acceleration @ frame.e2
        ok = (np.hypot(vx, vy) >= policy.threshold) & (np.hypot(vx, vy) > 0)
        psi, rate = _heading(vx, vy, ax, ay, ok, policy.initial)
    elif policy.kind == "look_at":
        d = np.asarray(policy.point, float)[None, :] - kin.position
        dx, dy = d @ frame.e1, d @ frame.e2
        ddx, ddy = -kin.velocity @ frame.e1, -kin.velocity @ frame.e2
        ok = (np.hypot(dx, dy) >= policy.threshold) & (np.hypot(dx, dy) > 0)
        psi, rate = _heading(dx, dy, ddx, ddy, ok, policy.initial)
    else:
        psi, rate = _function_yaw(policy.fn, t, duration)  # type: ignore[arg-type]
    if policy.rate_limit is not None and n:
        psi, rate = _rate_limit(psi, rate, t, policy.rate_limit)
    return psi, rate


def _call_yaw(fn: Callable[[float], float], t: float) -> float:
    try:
        value = number(f"yaw({t!r})", fn(t))
    except InvalidInputError:
        raise
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"yaw(t) must return a number, got an error at t = {t!r}: {exc}") from exc
    if not math.isfinite(value):
        raise InvalidInputError(f"yaw(t) must return a finite number, got {show(value)} at t = {t!r}")
    return value


def _function_yaw(
    fn: Callable[[float], float], t: np.ndarray, duration: float
) -> tuple[np.ndarray, np.ndarray]:
    h = 2.0**-20 * max(1.0, duration)
    psi = np.unwrap(np.array([_call_yaw(fn, float(x)) for x in t])) if t.size else np.empty(0)
    rate = np.empty(t.size)
    for i, x in enumerate(t):
        x = float(x)
        if x - h >= 0.0 and x + h <= duration:
            rate[i] = _wrap(np.array(_call_yaw(fn, x + h) - _call_yaw(fn, x - h))) / (2 * h)
        else:
            s = 1.0 if x - h < 0.0 else -1.0  # forward at the start, backward at the end
            f0, f1, f2 = (_call_yaw(fn, x + s * k * h) for k in (0, 1, 2))
            d1, d2 = _wrap(np.array(f1 - f0)), _wrap(np.array(f2 - f0))
            rate[i] = s * (4 * d1 - d2) / (2 * h)
    return psi, rate


def _rate_limit(
    psi: np.ndarray, rate: np.ndarray, t: np.ndarray, limit: float
) -> tuple[np.ndarray, np.ndarray]:
    out = psi.copy()
    out_rate = np.clip(rate, -limit, limit)
    for k in range(1, psi.size):
        step = float(_wrap(np.array(psi[k] - out[k - 1])))
        room = limit * float(t[k] - t[k - 1])
        if abs(step) > room:
            out[k] = out[k - 1] + math.copysign(room, step)
            out_rate[k] = math.copysign(limit, step)
        else:  # the policy's own yaw, in the turn of the limited series
            out[k] = psi[k] + 2 * np.pi * round((out[k - 1] + step - psi[k]) / (2 * np.pi))
    return out, out_rate


# --------------------------------------------------------------------------------------------------
# Attitude and body rates


def _rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=1)


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=1)[:, None]


def _attitude(kin: _Kin, psi: np.ndarray, psi_rate: np.ndarray, frame: _Frame,
              convention: AttitudeConvention) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Quaternions (N, 4), body rates (N, 3), free-fall and heading-singular flags."""
    n = psi.size
    f = np.linalg.norm(kin.thrust, axis=1)
    free = ~(f > FREE_FALL_THRUST)
    b = _unit(kin.thrust)
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    xc = c * frame.e1 + s * frame.e2
    yc = -s * frame.e1 + c * frame.e2
    if convention == "zyx":
        w = np.cross(yc, b)
        sn = np.linalg.norm(w, axis=1)
        singular = (sn <= HEADING_TOL) & ~free
        with np.errstate(invalid="ignore", divide="ignore"):
            x0 = np.where(singular[:, None], xc, w / sn[:, None])
        yb = _unit(np.cross(b, x0))
        xb = np.cross(yb, b)
    else:
        w = np.cross(b, xc)
        sn = np.linalg.norm(w, axis=1)
        singular = (sn <= HEADING_TOL) & ~free
        with np.errstate(invalid="ignore", divide="ignore"):
            y0 = np.where(singular[:, None], yc, w / sn[:, None])
        xb = _unit(np.cross(y0, b))
        yb = np.cross(b, xb)
    bdot = kin.bdot
    p = -_rows(bdot, yb)
    q = _rows(bdot, xb)
    be = b @ frame.up
    with np.errstate(invalid="ignore", divide="ignore"):
        lead = q * _rows(b, yc) if convention == "zyx" else p * _rows(b, xc)
        r = lead / sn + psi_rate * be / sn**2
    r = np.where(singular, np.nan, r)
    rates = np.stack([p, q, r], axis=1) if n else np.empty((0, 3))
    rates[free] = np.nan

    quat = np.full((n, 4), np.nan)
    ok = np.flatnonzero(~free)
    if ok.size:
        mats = np.stack([xb[ok], yb[ok], b[ok]], axis=-1)  # columns: body axes in the world
        qs = Rotation.from_matrix(mats).as_quat()
        # No sign flips along the series: each quaternion on the side of the previous one.
        dots = np.sum(qs[1:] * qs[:-1], axis=1)
        sign = np.concatenate([[1.0 if qs[0, 3] >= 0 else -1.0], np.where(dots < 0, -1.0, 1.0)])
        quat[ok] = qs * np.cumprod(sign)[:, None]
    return quat, rates, free, singular


def _flat(kin: _Kin, model: _Model, policy: YawPolicy, convention: AttitudeConvention,
          jumps: tuple[ThrustJump, ...]) -> FlatOutputs:
    psi, psi_rate = _yaw_series(policy, model.frame, kin, model.duration)
    quat, rates, free, singular = _attitude(kin, psi, psi_rate, model.frame, convention)
    return FlatOutputs(
        time=kin.time, position=kin.position, velocity=kin.velocity, acceleration=kin.acceleration,
        jerk=kin.jerk, snap=kin.snap, thrust=kin.thrust, collective_thrust=np.linalg.norm(kin.thrust, axis=1),
        attitude=quat, body_rates=rates, yaw=psi, yaw_rate=psi_rate, thrust_jumps=jumps, free_fall=free,
        heading_singular=singular, near_switch=kin.near_switch, up=model.frame.up.copy(),
    )


def _times(times: ArrayLike, duration: float) -> np.ndarray:
    t = sample_times(times, duration)
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise InvalidInputError("times must be non-decreasing (the yaw policy runs along the samples)")
    return t


def flat_outputs(traj: Trajectoryish, times: ArrayLike, *, yaw: YawLike = 0.0,
                 attitude: AttitudeConvention = "zyx") -> FlatOutputs:
    """Flat outputs of ``traj`` at ``times``: position to snap, thrust, attitude, body rates and yaw.

    Parameters
    ----------
    traj : Segment, ExactTrajectory, PiecewiseThrustTrajectory or MinSnapTrajectory
    times : float or array_like (N,)
        Non-decreasing times in ``[0, duration]``, s (at most :data:`~tofly.defaults.MAX_SAMPLES`).
    yaw : YawPolicy, float, "velocity", array_like (3,) or callable
        The yaw policy (default: a fixed yaw of 0).
    attitude : {"zyx", "mellinger"}
        How the attitude is built from the thrust direction and the yaw (see the module).

    Returns
    -------
    FlatOutputs
        At a thrust jump, right limits (the jump itself is in ``thrust_jumps``).

    Raises
    ------
    InvalidInputError
        For another type of trajectory, times that are not finite, outside ``[0, duration]`` or
        decreasing, a yaw policy of the wrong type, or a callable yaw returning a non-number.
    """
    model = _model(traj)
    policy = _as_policy(yaw)
    convention = _attitude_convention(attitude)
    t = _times(times, model.duration)
    kin = model.evaluate(t)
    jumps: tuple[ThrustJump, ...] = ()
    if t.size:
        jumps = tuple(ThrustJump(tj, after - before) for tj, before, after in model.jumps()
                      if t[0] <= tj <= t[-1])
    return _flat(kin, model, policy, convention, jumps)


# --------------------------------------------------------------------------------------------------
# Feasibility


@dataclass(frozen=True, eq=False)
class FeasibilityReport:
    """The largest values along a flight, each an :class:`Extreme` ``(value, time)``.

    Attributes
    ----------
    trajectory : str
        The trajectory's type.
    duration : float
        s.
    samples : int
        Samples evaluated (the requested number spread over the arcs, plus both ends of every arc and
        the time of each exact segment's smallest ``‖q‖``).
    yaw, attitude : str
        The yaw policy and attitude convention the body rates were computed with.
    max_tilt : Extreme
        Angle between the thrust and up, deg (a downward thrust is 180°).
    max_body_rate : Extreme
        ``‖ω‖``, rad/s; ``inf`` at the largest thrust jump that turns the thrust direction (the attitude
        jumps there), else :attr:`max_smooth_body_rate`.
    max_smooth_body_rate : Extreme
        ``‖ω‖`` over the samples, rad/s (between the jumps).
    max_thrust_rate : Extreme
        ``‖u̇‖``, m/s³; ``inf`` at the largest thrust jump if there is one, else
        :attr:`max_smooth_thrust_rate`.
    max_smooth_thrust_rate : Extreme
        ``‖u̇‖`` over the samples, m/s³. Exact on exact segments (``‖u̇‖ = A ‖p‖ d/‖q‖²`` is largest at
        the sampled time of the smallest ``‖q‖``); it may be astronomically large but finite at a
        bang-bang switch (see :attr:`notes`).
    largest_thrust_jump : Extreme or None
        ``‖Δu‖`` (m/s²) of the largest jump; None without jumps.
    largest_direction_jump : Extreme or None
        The largest angle (deg) through which a jump turns the thrust; None without jumps.
    max_speed, max_climb_rate, max_descent_rate : Extreme
        ``‖v‖``, ``v·up`` and ``−v·up``, m/s (the descent rate is negative if the flight never
        descends).
    max_thrust : Extreme
        ``‖u‖`` over the samples, m/s².
    thrust_jumps : tuple of ThrustJump
    near_switch_samples, free_fall_samples, heading_singular_samples : int
        How many samples carry each flag of :class:`FlatOutputs`.
    notes : tuple of str
        What to know to read the figures.

    Speed, climb, descent and tilt are refined between samples by a bounded scalar maximisation within
    the arc of the best sample (exact at the NLP's piece ends, where they peak); body rates depend on
    the yaw policy's sampling and come from the samples alone.
    """

    trajectory: str
    duration: float
    samples: int
    yaw: str
    attitude: str
    max_tilt: Extreme
    max_body_rate: Extreme
    max_smooth_body_rate: Extreme
    max_thrust_rate: Extreme
    max_smooth_thrust_rate: Extreme
    largest_thrust_jump: Extreme | None
    largest_direction_jump: Extreme | None
    max_speed: Extreme
    max_climb_rate: Extreme
    max_descent_rate: Extreme
    max_thrust: Extreme
    thrust_jumps: tuple[ThrustJump, ...]
    near_switch_samples: int
    free_fall_samples: int
    heading_singular_samples: int
    notes: tuple[str, ...]

    def within(self, limits: Limits) -> dict[str, bool]:
        """Whether each bound of ``limits`` that is set holds along the flight, by name (``accel_max``,
        ``max_speed``, ``max_climb``, ``max_descent``, ``max_tilt``, ``max_thrust_rate``), from the
        largest values found here and with :data:`tofly.verify.LIMIT_RTOL` of slack. A thrust jump
        breaks any thrust-rate limit. Sampled, so a ``True`` is as good as the samples; the proof for a
        plan is :func:`tofly.verify.limit_violation`, which every limited plan has passed.
        """
        tol = 1.0 + LIMIT_RTOL
        checks = {
            "max_speed": self.max_speed.value,
            "max_climb": self.max_climb_rate.value,
            "max_descent": self.max_descent_rate.value,
            "max_tilt": self.max_tilt.value,
            "max_thrust_rate": self.max_thrust_rate.value,
        }
        out = {"accel_max": bool(self.max_thrust.value <= limits.accel_max * tol)}
        for name, value in checks.items():
            bound = getattr(limits, name)
            if bound is not None:
                out[name] = bool(value <= bound * tol)
        return out

    _ROWS = (
        ("max_tilt", "tilt", "deg"),
        ("max_body_rate", "body rate", "rad/s"),
        ("max_smooth_body_rate", "body rate between jumps", "rad/s"),
        ("max_thrust_rate", "thrust rate", "m/s³"),
        ("max_smooth_thrust_rate", "thrust rate between jumps", "m/s³"),
        ("largest_thrust_jump", "largest thrust jump", "m/s²"),
        ("largest_direction_jump", "largest direction jump", "deg"),
        ("max_speed", "speed", "m/s"),
        ("max_climb_rate", "climb rate", "m/s"),
        ("max_descent_rate", "descent rate", "m/s"),
        ("max_thrust", "thrust", "m/s²"),
    )

    def as_dict(self) -> dict[str, Any]:
        """Plain Python values (floats may be ``inf``/``nan``): each extreme as ``{"value", "time"}``."""
        out: dict[str, Any] = {
            "trajectory": self.trajectory, "duration": self.duration, "samples": self.samples,
            "yaw": self.yaw, "attitude": self.attitude,
        }
        for name, _, _ in self._ROWS:
            e = getattr(self, name)
            out[name] = None if e is None else {"value": float(e.value), "time": float(e.time)}
        out["thrust_jumps"] = [{"time": float(j.time), "delta": [float(x) for x in j.delta]}
                               for j in self.thrust_jumps]
        out["near_switch_samples"] = self.near_switch_samples
        out["free_fall_samples"] = self.free_fall_samples
        out["heading_singular_samples"] = self.heading_singular_samples
        out["notes"] = list(self.notes)
        return out

    def __str__(self) -> str:
        lines = [f"feasibility of {self.trajectory} ({self.duration:.6g} s, {self.samples} samples; "
                 f"yaw {self.yaw}; attitude {self.attitude})"]
        for name, label, unit in self._ROWS:
            e = getattr(self, name)
            if e is not None:
                lines.append(f"  {label:<27} {e.value:>12.6g} {unit:<6} at t = {e.time:.6g} s")
        lines.append(f"  thrust jumps: {len(self.thrust_jumps)}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _extreme(values: np.ndarray, times: np.ndarray) -> tuple[Extreme, int]:
    if values.size == 0 or not np.any(np.isfinite(values) | np.isinf(values)):
        return Extreme(math.nan, math.nan), -1
    k = int(np.nanargmax(values))
    return Extreme(float(values[k]) + 0.0, float(times[k])), k  # + 0.0: no -0


def _refine(arc: _Arc, local: np.ndarray, k: int, best: Extreme,
            quantity: Callable[[_Kin], np.ndarray]) -> Extreme:
    """Maximise ``quantity`` over the arc between the neighbours of its sample ``k``."""
    lo, hi = float(local[max(k - 1, 0)]), float(local[min(k + 1, local.size - 1)])
    if not hi > lo:
        return best

    def negative(x: float) -> float:
        v = float(quantity(arc.evaluate(np.array([x])))[0])
        return -v if math.isfinite(v) else math.inf

    res = minimize_scalar(negative, bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-12 * max(1.0, arc.duration)})
    value = -float(res.fun) + 0.0
    return Extreme(value, arc.start + float(res.x)) if value > best.value else best


#: Local maxima refined at most per quantity (the highest first).
_MAX_CANDIDATES = 8


def _maximum(model: _Model, grids: list[np.ndarray], values: np.ndarray, times: np.ndarray,
             quantity: Callable[[_Kin], np.ndarray]) -> tuple[Extreme, int]:
    """The largest value over the samples, refined between samples on the smooth arcs.

    Every local maximum of the samples that could hide the true maximum is refined: those within
    ``2 L δ`` of the best sample, with ``L`` the largest slope between samples of its arc and ``δ`` its
    sample spacing. Returns the maximum and the index of the best sample.
    """
    best, k_best = _extreme(values, times)
    if k_best < 0:
        return best, k_best
    candidates: list[tuple[float, int, int]] = []  # (value, arc, position in the arc)
    offset = 0
    for i, (arc, local) in enumerate(zip(model.arcs, grids, strict=True)):
        v = values[offset:offset + local.size]
        offset += local.size
        if arc.constant_thrust or local.size < 2 or not np.any(np.isfinite(v)):
            continue
        dl = np.diff(local)
        with np.errstate(invalid="ignore", divide="ignore"):
            slope = np.nanmax(np.where(dl > 0, np.abs(np.diff(v)) / dl, 0.0), initial=0.0)
        floor = best.value - 2.0 * slope * float(dl.max())
        padded = np.concatenate([[-np.inf], np.where(np.isfinite(v), v, -np.inf), [-np.inf]])
        peak = (padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:]) & (padded[1:-1] >= floor)
        candidates += [(float(v[j]), i, int(j)) for j in np.flatnonzero(peak)]
    for _, i, j in sorted(candidates, reverse=True)[:_MAX_CANDIDATES]:
        best = _refine(model.arcs[i], grids[i], j, best, quantity)
    return best, k_best


def feasibility(traj: Trajectoryish, *, samples: int = DEFAULT_SAMPLES, yaw: YawLike = 0.0,
                attitude: AttitudeConvention = "zyx") -> FeasibilityReport:
    """The largest tilt, body rate, thrust rate, speed, climb and descent rate of ``traj``, with times.

    Parameters
    ----------
    traj : Segment, ExactTrajectory, PiecewiseThrustTrajectory or MinSnapTrajectory
    samples : int
        Samples spread over the flight by arc duration (2 to :data:`~tofly.defaults.MAX_SAMPLES`); both
        ends of every arc (so both one-sided limits at each jump) and each exact segment's time of
        fastest turn are added.
    yaw, attitude
        As in :func:`flat_outputs`; only the body rates depend on them.

    Raises
    ------
    InvalidInputError
        For another type of trajectory, a bad ``samples``, or a bad yaw policy.
    """
    model = _model(traj)
    policy = _as_policy(yaw)
    convention = _attitude_convention(attitude)
    if not is_integer(samples) or not 2 <= samples <= MAX_SAMPLES:
        raise InvalidInputError(f"samples must be an integer in [2, {MAX_SAMPLES:,}], got {show(samples)}")
    total = max(model.duration, 1e-300)
    parts: list[_Kin] = []
    grids: list[np.ndarray] = []
    for arc in model.arcs:
        m = max(2, math.ceil((samples - 1) * arc.duration / total) + 1)
        local = np.linspace(0.0, arc.duration, m)
        if arc.switch is not None and 0.0 < arc.switch < arc.duration:
            local = np.sort(np.append(local, arc.switch))
        k = arc.evaluate(local)
        k.time = arc.start + local
        parts.append(k)
        grids.append(local)
    kin = _Kin.concat(parts)
    flat = _flat(kin, model, policy, convention, ())
    t = kin.time
    up = model.frame.up

    def tilt(k: _Kin) -> np.ndarray:
        u = k.thrust
        f = np.linalg.norm(u, axis=1)
        ang = np.degrees(np.arctan2(np.linalg.norm(np.cross(u, up), axis=1), u @ up))
        return np.where(f > FREE_FALL_THRUST, ang, np.nan)

    quantities: dict[str, Callable[[_Kin], np.ndarray]] = {
        "max_tilt": tilt,
        "max_speed": lambda k: np.linalg.norm(k.velocity, axis=1),
        "max_climb_rate": lambda k: k.velocity @ up,
        "max_descent_rate": lambda k: -(k.velocity @ up),
    }
    found = {name: _maximum(model, grids, fn(kin), t, fn)[0] for name, fn in quantities.items()}

    def thrust_rate_of(k: _Kin) -> np.ndarray:
        return np.linalg.norm(k.jerk, axis=1)

    # Exact segments peak at the sampled time of the smallest ‖q‖ or at an end; min-snap anywhere.
    thrust_rate, k_rate = _maximum(model, grids, thrust_rate_of(kin), t, thrust_rate_of)
    body_rate, _ = _extreme(np.linalg.norm(flat.body_rates, axis=1), t)
    raw_jumps = model.jumps()
    jumps = tuple(ThrustJump(tj, after - before) for tj, before, after in raw_jumps)
    largest_jump = direction_jump = None
    max_thrust_rate, max_body_rate = thrust_rate, body_rate
    if jumps:
        sizes = np.array([np.linalg.norm(j.delta) for j in jumps])
        k = int(np.argmax(sizes))
        largest_jump = Extreme(float(sizes[k]), jumps[k].time)
        max_thrust_rate = Extreme(math.inf, jumps[k].time)
        angles = np.array([math.atan2(np.linalg.norm(np.cross(b, a)), float(b @ a)) for _, b, a in raw_jumps])
        k = int(np.argmax(angles))
        direction_jump = Extreme(math.degrees(angles[k]), jumps[k].time)
        if angles[k] > _DIRECTION_JUMP_TOL:
            max_body_rate = Extreme(math.inf, jumps[k].time)

    notes = []
    if jumps:
        notes.append(f"the thrust jumps {len(jumps)} times: the thrust rate is unbounded there (an impulse "
                     "of the jerk), and so is the body rate where the direction jumps")
    if k_rate >= 0 and kin.near_switch[k_rate]:
        notes.append("the largest thrust rate is at a bang-bang switch: the velocity costate passes within "
                     f"{NEAR_SWITCH_RTOL:g} of its scale of zero at t = {t[k_rate]:.6g} s, so the thrust "
                     "direction flips almost instantly (finite, but in effect a jump)")
    if np.any(flat.free_fall):
        notes.append("the thrust vanishes at some samples: attitude and body rates are undefined there")
    if np.any(flat.heading_singular):
        notes.append("the thrust is parallel to the yaw construction's reference axis at some samples: "
                     "the yaw rate's body component is undefined there")
    return FeasibilityReport(
        trajectory=model.name, duration=model.duration, samples=int(t.size), yaw=policy.describe(),
        attitude=convention, max_tilt=found["max_tilt"], max_body_rate=max_body_rate,
        max_smooth_body_rate=body_rate, max_thrust_rate=max_thrust_rate, max_smooth_thrust_rate=thrust_rate,
        largest_thrust_jump=largest_jump, largest_direction_jump=direction_jump,
        max_speed=found["max_speed"], max_climb_rate=found["max_climb_rate"],
        max_descent_rate=found["max_descent_rate"],
        max_thrust=_extreme(np.linalg.norm(kin.thrust, axis=1), t)[0], thrust_jumps=jumps,
        near_switch_samples=int(np.sum(kin.near_switch)), free_fall_samples=int(np.sum(flat.free_fall)),
        heading_singular_samples=int(np.sum(flat.heading_singular)), notes=tuple(notes),
    )
