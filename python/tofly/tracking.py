"""A linear model of a position controller's tracking error, to plan with (issue 16).

:class:`TrackingModel` is the "split" model of ``benches/probe_error_cone.py`` (docs/benchmarks.md, "A
linear model of the tracking error"): an SE3-like controller with position and velocity gains ``K_p``,
``K_d`` commands the specific thrust ``a_ref − K_p e − K_d ė`` (``e`` the position error, actual minus
reference); the vehicle's specific thrust follows that command first-order, with the time constant
``tau_across`` across the reference's thrust direction ``n`` (the attitude loop) and ``tau_along`` along it
(the rotors), ``Λ = (I − n nᵀ)/tau_across + n nᵀ/tau_along``; rotor drag at the reference's velocity,
``w = W v_ref`` (uncompensated, times ``drag_gain``), pushes the error, and a linear drag ``drag_error``
damps its rate. With ``φ`` the specific thrust's error:

    ë = φ − drag_error · ė + drag_gain · W(u_ref) v_ref,
    φ̇ = Λ(u_ref) (−K_p e − K_d ė − φ) − j_ref,

from the vehicle at the reference's position and velocity with its thrust at hover, as
:func:`tofly.sim.track` starts it (``e = ė = 0``, ``φ = −a_ref(0)``: its acceleration is zero; with hover
ends, ``φ = 0``). ``W(u)`` is rotorpy's rotor drag (``tofly.sim.adapter.RotorDrag`` with no parasitic
drag and no translational lift): rotors at equal speeds ``ω = sqrt(‖u‖ m / (N k_η))`` (clipped to the
rotor speed range) give ``W = −(N ω / m) (k_d (I − n nᵀ) + k_z n nᵀ)``, which does not depend on the yaw.

The model is linear once ``u_ref`` is frozen: :meth:`TrackingModel.step` is its exact propagator over a
thrust ramp at a frozen thrust (the planner's constraint); :meth:`TrackingModel.predicted_error` integrates
it along a trajectory with the trajectory's own thrust at every instant (the independent check).

numpy and scipy only; :func:`tofly.sim.tracking_model` builds the measured Crazyflie model from rotorpy's
parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from ._validate import as_float_array, is_integer, non_negative_float, positive_float, show
from .errors import InvalidInputError, SolverError

if TYPE_CHECKING:
    from .trajectory import Flight

__all__ = ["CHECK_ATOL", "CHECK_RTOL", "SETTLE_TIMES", "STATE", "TrackingModel", "check_times"]

#: Size of :meth:`TrackingModel.step`'s state: ``(e, ė, φ, v_ref, a_ref, j_ref)``, 3 each.
STATE = 18
#: :meth:`TrackingModel.predicted_error`'s solver tolerances. The error is ~0.1-1 m and is compared
#: with bounds to about 1e-3 m, so an absolute 1e-9 m and a relative 1e-9 leave six orders to spare.
_IVP_RTOL, _IVP_ATOL = 1e-9, 1e-9
#: Times after the end at which the planners hold the bound too, s: the flight's last second at hover
#: (``tofly.sim.track`` measures the error over it), every 50 ms.
SETTLE_TIMES = np.arange(0.05, 1.0001, 0.05)
#: A plan's own-thrust error (:meth:`TrackingModel.largest_error`) may exceed ``max_tracking_error`` by
#: this fraction plus :data:`CHECK_ATOL`: the planners freeze the thrust's direction and the rotor speed
#: per ramp at a nearby thrust, and the answer's own thrust differs from it. Measured on the Crazyflie
#: (tilt 50°, hover ends): 1.005–1.008 of the bound on a 3-waypoint hop (0.2 and 0.3 m), 1.008 on the
#: 5 × 4 survey at 0.45 m, thrust rate 15 m/s³; at 18 m/s³ and 0.44 m, 1.028, which the planner's
#: tightened round brought to 1.003. Beyond it a plan is refused: the frozen model would be too far from
#: the flown one to trust the bound.
CHECK_RTOL = 0.02
#: Absolute slack of the check, m: the ODE solver's tolerance (1e-9) and the programme's (1e-9) with room.
CHECK_ATOL = 1e-6
#: Sample spacing of the check, s (the model's fastest time constant is tau_along ≈ 0.12 s on the
#: Crazyflie; 10 ms resolves its peaks to well under 1 %).
_CHECK_DT = 0.01


def _vector3(name: str, value: Any) -> tuple[float, float, float]:
    a = as_float_array(value, name, (3,))
    out = tuple(positive_float(f"{name}[{i}]", x) for i, x in enumerate(a))
    return out  # type: ignore[return-value]


@dataclass(frozen=True, kw_only=True)
class TrackingModel:
    """The tracking error of an SE3-like controller as a linear model (see the module).

    Attributes
    ----------
    kp, kd : tuple of 3 floats
        The controller's position and velocity gains per world axis (x, y, z), 1/s² and 1/s; positive.
    tau_across, tau_along : float
        The lag of the vehicle's specific thrust behind the command across and along the reference's
        thrust direction, s; positive.
    drag_error : float
        A linear drag on the error's rate, 1/s; at least 0.
    drag_gain : float
        A factor on the rotor drag at the reference's velocity; at least 0 (0: no rotor drag).
    mass : float
        The vehicle's mass, kg; positive.
    num_rotors : int
        Positive.
    k_eta : float
        Rotor thrust per squared rotor speed, N/(rad/s)²; positive.
    k_d, k_z : float
        Rotor drag across and along the rotor axis per rotor speed and airspeed, N/(rad/s · m/s); at least 0.
    rotor_speed_range : tuple of 2 floats
        The rotor speeds' range, rad/s, ``0 ≤ min ≤ max``.

    Raises
    ------
    InvalidInputError
        A value that is not a finite number of its sign, a gain vector not of 3 entries, a non-integer
        ``num_rotors``, or a rotor speed range out of order.
    """

    kp: tuple[float, float, float]
    kd: tuple[float, float, float]
    tau_across: float
    tau_along: float
    drag_error: float
    drag_gain: float
    mass: float
    num_rotors: int
    k_eta: float
    k_d: float
    k_z: float
    rotor_speed_range: tuple[float, float]

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "kp", _vector3("TrackingModel.kp", self.kp))
        set_(self, "kd", _vector3("TrackingModel.kd", self.kd))
        for name in ("tau_across", "tau_along", "mass", "k_eta"):
            set_(self, name, positive_float(f"TrackingModel.{name}", getattr(self, name)))
        for name in ("drag_error", "drag_gain", "k_d", "k_z"):
            set_(self, name, non_negative_float(f"TrackingModel.{name}", getattr(self, name)))
        if not is_integer(self.num_rotors) or self.num_rotors < 1:
            raise InvalidInputError(
                f"TrackingModel.num_rotors must be a positive integer, got {show(self.num_rotors)}"
            )
        set_(self, "num_rotors", int(self.num_rotors))
        rng = as_float_array(self.rotor_speed_range, "TrackingModel.rotor_speed_range", (2,))
        lo = non_negative_float("TrackingModel.rotor_speed_range[0]", rng[0])
        hi = positive_float("TrackingModel.rotor_speed_range[1]", rng[1])
        if lo > hi:
            raise InvalidInputError(
                "TrackingModel.rotor_speed_range must be (min, max) with min <= max, "
                f"got ({show(lo)}, {show(hi)})"
            )
        set_(self, "rotor_speed_range", (lo, hi))

    # --- The model's matrices at a thrust ---------------------------------------------------------

    @staticmethod
    def _direction(thrust: ArrayLike) -> tuple[np.ndarray, float]:
        u = np.asarray(thrust, float).reshape(3)
        mag = float(np.linalg.norm(u))
        return (u / mag if mag > 0 else np.array([0.0, 0.0, 1.0])), mag

    def rates(self, thrust: ArrayLike) -> np.ndarray:
        """``Λ`` (3, 3), 1/s: the specific thrust's lag rates with the thrust ``thrust`` (m/s², world)."""
        nvec, _ = self._direction(thrust)
        par = np.outer(nvec, nvec)
        return (np.eye(3) - par) / self.tau_across + par / self.tau_along

    def drag_matrix(self, thrust: ArrayLike) -> np.ndarray:
        """``W`` (3, 3), 1/s: the rotor drag's specific force ``w = W v`` at the airspeed ``v`` when the
        specific thrust is ``thrust`` (m/s², world; its direction the rotor axis)."""
        nvec, mag = self._direction(thrust)
        lo, hi = self.rotor_speed_range
        omega = min(max(math.sqrt(mag * self.mass / (self.num_rotors * self.k_eta)), lo), hi)
        par = np.outer(nvec, nvec)
        return -(self.num_rotors * omega / self.mass) * (self.k_d * (np.eye(3) - par) + self.k_z * par)

    def generator(self, thrust: ArrayLike) -> np.ndarray:
        """The (18, 18) matrix of the model on ``(e, ė, φ, v_ref, a_ref, j_ref)`` at a frozen thrust, with
        the reference's constant jerk (``j̇_ref = 0``)."""
        lam = self.rates(thrust)
        a = np.zeros((STATE, STATE))
        i3 = np.eye(3)
        a[0:3, 3:6] = i3
        a[3:6, 3:6] = -self.drag_error * i3
        a[3:6, 6:9] = i3
        a[3:6, 9:12] = self.drag_gain * self.drag_matrix(thrust)
        a[6:9, 0:3] = -lam * np.asarray(self.kp)  # Λ K_p with K_p diagonal: scale the columns
        a[6:9, 3:6] = -lam * np.asarray(self.kd)
        a[6:9, 6:9] = -lam
        a[6:9, 15:18] = -i3
        a[9:12, 12:15] = i3
        a[12:15, 15:18] = i3
        return a

    def step(self, thrust: ArrayLike, h: float) -> np.ndarray:
        """The exact propagator ``expm(A h)`` (18, 18) over ``h`` seconds of a ramp at the frozen thrust
        ``thrust``: the state ``(e, ė, φ, v_ref, a_ref, j_ref)`` after it from the state before."""
        h = non_negative_float("h", h)
        return expm(self.generator(thrust) * h)

    # --- The independent check ----------------------------------------------------------------------

    def predicted_error(self, traj: Flight, times: ArrayLike) -> np.ndarray:
        """The model's error ``e`` (len(times), 3), m, along ``traj`` at ``times`` (s, ascending, from 0;
        past the end the reference holds the last waypoint at hover), by an ODE solver with the
        trajectory's own thrust at every instant (not frozen).

        In ``ψ = φ + a_ref`` (the vehicle's acceleration, as the model sees it) the jerk drops out,
        ``ψ̇ = Λ (a_ref − K_p e − K_d ė − ψ)``, ``ë = ψ − a_ref − drag_error ė + drag_gain W v_ref``; the
        integration is split at the trajectory's nodes (where the thrust has kinks) when it has them. It
        starts from ``ψ = 0`` (the vehicle at hover, see the module). At the end, where the reference
        stops, ``ė`` jumps by its last velocity (``ψ`` is continuous).
        """
        t = as_float_array(times, "times", (None,))
        if t.size == 0:
            return np.zeros((0, 3))
        if not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) < 0):
            raise InvalidInputError("times must be finite, at least 0 and ascending")
        duration = float(traj.duration)
        gravity = np.asarray(getattr(traj, "gravity", (0.0, 0.0, -9.81)), float)
        hover = -gravity
        kp, kd = np.asarray(self.kp), np.asarray(self.kd)

        # Thrust ramps (``RampThrustTrajectory``): the reference on ramp p in closed form, from its nodes'
        # thrust and re-integrated velocities (what ``sample`` computes, without its per-call set-up).
        ramps = None
        if hasattr(traj, "node_thrust") and hasattr(traj, "piece_durations"):
            nodes = np.asarray(traj.node_times)
            ramps = (nodes, traj.node_states()[1], traj.node_thrust, traj.piece_durations)

        def reference(s: float, after: bool, p: int = -1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if after:
                return np.zeros(3), np.zeros(3), hover
            if ramps is None or p < 0:
                smp = traj.sample(np.array([min(s, duration)]))
                return smp.velocity[0], smp.acceleration[0], smp.thrust[0]
            starts, vel, thrust, h = ramps
            tau = s - starts[p]
            du = thrust[p + 1] - thrust[p]
            frac = tau / h[p] if h[p] > 0 else 0.0
            u = thrust[p] + du * frac
            return vel[p] + (thrust[p] + gravity) * tau + du * frac * tau / 2, u + gravity, u

        def rhs(s: float, y: np.ndarray, after: bool, p: int) -> np.ndarray:
            v, a, u = reference(s, after, p)
            e, de, psi = y[0:3], y[3:6], y[6:9]
            dde = psi - a - self.drag_error * de + self.drag_gain * (self.drag_matrix(u) @ v)
            dpsi = self.rates(u) @ (a - kp * e - kd * de - psi)
            return np.concatenate([de, dde, dpsi])

        node_times = getattr(traj, "node_times", None)
        edges = set(np.asarray(node_times, float)) if node_times is not None else {0.0, duration}
        # The end is where the cuts say, the last node: the sum of the durations may differ from it
        # by an ulp, and the jump below must not be missed.
        end = max(edges)
        edges = {x for x in edges if x <= min(end, t[-1])} | {0.0, float(t[-1])}
        if t[-1] > end:
            edges.add(end)
        cuts = sorted(edges)
        y = np.zeros(9)  # at hover at the reference's start: e = ė = 0 and the acceleration ψ = 0
        out = np.zeros((t.size, 3))  # e(0) = 0
        for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
            if lo == end:  # the reference stops at rest: ė = v − v_ref jumps by its last velocity
                y = y + np.concatenate([np.zeros(3), reference(duration, False)[0], np.zeros(3)])
            before = (t > lo) & (t < hi)
            # The ramp that [lo, hi] lies on (the cuts include every node).
            ramp = -1
            if ramps is not None:
                ramp = min(int(np.searchsorted(ramps[0], lo, "right")) - 1, len(ramps[3]) - 1)
            sol = solve_ivp(
                rhs,
                (lo, hi),
                y,
                method="DOP853",
                rtol=_IVP_RTOL,
                atol=_IVP_ATOL,
                t_eval=np.append(t[before], hi),
                args=(lo >= end, ramp),
            )
            if not sol.success:  # pragma: no cover - a smooth linear ODE
                raise SolverError(f"predicted_error: the ODE solver failed ({sol.message})")
            out[before] = sol.y[0:3, :-1].T
            out[t == hi] = sol.y[0:3, -1]
            y = sol.y[:, -1]
        return out

    def largest_error(self, traj: Flight) -> float:
        """The largest norm of :meth:`predicted_error` along ``traj`` at :func:`check_times`, m."""
        e = self.predicted_error(traj, check_times(traj))
        return float(np.max(np.linalg.norm(e, axis=1)))


def check_times(traj: Flight) -> np.ndarray:
    """Where a plan's predicted error is checked, s: every node (if it has nodes), every 10 ms along it
    and over the second of hover after it, and the planners' :data:`SETTLE_TIMES`."""
    duration = float(traj.duration)
    dense = np.arange(0.0, duration + 1.0 + _CHECK_DT / 2, _CHECK_DT)
    nodes = np.asarray(getattr(traj, "node_times", [0.0, duration]), float)
    return np.unique(np.concatenate([nodes, dense, duration + SETTLE_TIMES]))
