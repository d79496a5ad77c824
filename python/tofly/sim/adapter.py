"""Any tofly trajectory as a rotorpy trajectory: :class:`RotorpyTrajectory`, whose ``update(t)`` returns the
flat outputs that rotorpy's controllers read.

rotorpy's trajectory protocol (``rotorpy/trajectories/traj_template.py``, 3.0.0) is an object with
``update(t)`` returning a dict with ``x`` (m), ``x_dot``, ``x_ddot``, ``x_dddot``, ``x_ddddot`` ((3,) each,
m/s to m/s⁴), ``yaw`` (rad), ``yaw_dot`` (rad/s) and ``yaw_ddot`` (rad/s²), in its world frame: z up with
gravity ``(0, 0, −9.81)``, tofly's default ENU frame. Its stock ``SE3Control`` reads ``x``, ``x_dot``,
``x_ddot``, ``yaw`` and ``yaw_dot``.

Where the outputs come from
---------------------------
- :class:`tofly.Segment`, :class:`~tofly.ExactTrajectory`, :class:`~tofly.PiecewiseThrustTrajectory` and
  :class:`~tofly.minsnap.MinSnapTrajectory`: :func:`tofly.flat.flat_outputs`, so jerk and snap are exact
  (closed form from the costates, zero inside the NLP's pieces, the polynomial's own derivatives), one-sided
  at a thrust jump (right limits, the left limit at the end), and the yaw follows any
  :class:`tofly.flat.YawPolicy`. Where those formulas are NaN (a thrust direction undefined: ``‖q‖ = 0``
  exactly, which :attr:`tofly.flat.FlatOutputs.near_switch` flags) jerk and snap are given as 0.
- :class:`~tofly.RampThrustTrajectory` (the direct method's plans under :class:`tofly.Limits`): its
  ``sample``, the constant jerk of each ramp (``piece_jerk``; right limits at the nodes, the left at the end)
  and zero snap (the thrust is piecewise linear), exact; a fixed yaw only. Where
  :func:`tofly.flat.flat_outputs` takes it, from that instead, as above (the same jerk and snap).
- Any other :class:`tofly.Flight` (for example the :class:`tofly.io.SampledTrajectory` that
  ``trajectory.json`` reads back as): position, velocity and acceleration from its ``sample``, jerk and snap
  by central differences of the sampled acceleration with step :data:`FD_STEP` (the stencil moved inside
  ``[0, duration]`` at the ends), and a fixed yaw only.

The yaw policies run along a series of samples (a held heading, a rate limit), so the yaw and yaw rate are
computed once on a grid of ``rate_hz`` (the simulator's step; the end added) and interpolated linearly
in between; on the grid they are the policy's own. The kinematics are evaluated at each ``t`` itself, and
cached on the grid: rotorpy calls ``update`` at ``k / rate_hz`` (as a running sum, within rounding of the
grid; :data:`GRID_TOL`).

Before and after the flight
---------------------------
For ``t < 0`` the start is returned. After the end, the final state is held: the final position moved on
at the final velocity (``x_T + v_T (t − T)``, a hover for a flight that ends at rest), acceleration, jerk,
snap and yaw rate zero, the final yaw. ``update(inf)`` returns the final state itself (rotorpy's
``traj_end_exit`` asks for it). A trajectory of zero duration is that hold from the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _core
from .._validate import is_real, positive_float, show
from ..errors import InvalidInputError
from ..flat import YawPolicy, flat_outputs
from ..minsnap import MinSnapTrajectory
from ..trajectory import ExactTrajectory, PiecewiseThrustTrajectory, RampThrustTrajectory

__all__ = [
    "DRAG_ITERATIONS",
    "FD_STEP",
    "GRAVITY_RTOL",
    "GRID_TOL",
    "ROTORPY_GRAVITY",
    "RotorDrag",
    "RotorpyTrajectory",
]

#: rotorpy's gravity, m/s² (``Multirotor.g`` and ``SE3Control.g`` are 9.81, along −z).
ROTORPY_GRAVITY = 9.81
#: A trajectory's gravity must point along −z within this angle (rad) and have rotorpy's magnitude within
#: this relative difference: a plan made with g = 9.8 (the paper's) flies with 0.1 % more thrust, which the
#: controller's margin absorbs; one made for another planet or a tilted frame would not fly as planned.
GRAVITY_RTOL = 1e-2
#: Central-difference step of the jerk and snap of a generic Flight, s. On a trajectory.json sampled every
#: 10-20 ms, whose acceleration is linear between samples, the difference is the exact slope except within
#: this step of a sample time.
FD_STEP = 1e-3
#: A time within this of a grid point ``k / rate_hz`` (s) is that grid point: rotorpy's running sum of steps
#: drifts from ``k / rate`` by rounding only (~1e-16 per step, 1e-12 s after hours).
GRID_TOL = 1e-9

_KEYS = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")


def _exact_type(traj: object) -> bool:
    """Whether :func:`tofly.flat.flat_outputs` takes ``traj``."""
    if isinstance(traj, (_core.Segment, ExactTrajectory, PiecewiseThrustTrajectory, MinSnapTrajectory)):
        return True
    if isinstance(traj, RampThrustTrajectory):  # taken by flat_outputs in later versions of tofly.flat
        try:
            flat_outputs(traj, [0.0])
        except InvalidInputError:
            return False
        return True
    return False


def _gravity_of(traj: Any) -> np.ndarray:
    g = getattr(traj, "gravity", None)
    if g is None:  # a generic Flight: acceleration = thrust + gravity
        s = traj.sample(np.array([0.0]))
        g = np.asarray(s.acceleration[0], float) - np.asarray(s.thrust[0], float)
    return np.asarray(g, float).reshape(3)


def check_gravity(g: ArrayLike) -> np.ndarray:
    """``g`` as an array, or InvalidInputError if it is not rotorpy's (along −z, 9.81 m/s² within
    :data:`GRAVITY_RTOL`)."""
    g = np.asarray(g, float).reshape(3)
    n = float(np.linalg.norm(g))
    tilt = math.atan2(math.hypot(g[0], g[1]), -g[2]) if n > 0 else math.pi
    if not (abs(n - ROTORPY_GRAVITY) <= GRAVITY_RTOL * ROTORPY_GRAVITY and tilt <= GRAVITY_RTOL):
        raise InvalidInputError(
            f"the trajectory was planned with gravity {show(g)}, but rotorpy flies in (0, 0, -9.81) m/s² "
            "(z up): plan with gravity=(0, 0, -9.81)"
        )
    return g


#: Fixed-point iterations of :meth:`RotorDrag.feedforward`: each shrinks the residual by the drag's share of
#: the thrust (below 0.4 on the Crazyflie at 20 m/s), so 30 leave less than 1e-12 of it.
DRAG_ITERATIONS = 30


def _attitude(b3: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) body-to-world rotations with body z along ``b3`` (unit) and the heading ``yaw``, built as
    rotorpy's ``SE3Control`` builds its desired attitude (``b2 = b3 × c1``, ``b1 = b2 × b3``)."""
    c1 = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=-1)
    b2 = np.cross(b3, c1)
    b2 /= np.linalg.norm(b2, axis=-1, keepdims=True)
    b1 = np.cross(b2, b3)
    return np.stack([b1, b2, b3], axis=-1)


@dataclass(frozen=True)
class RotorDrag:
    """rotorpy 3.0.0's aerodynamic force on a multirotor (``Multirotor.compute_body_wrench``, ``aero=True``)
    flying at an airspeed without rotating, and the feedforward that cancels it.

    rotorpy's model, in the body frame ``b`` (airspeed ``v_b = Rᵀ (v − wind)``; no wind here), for rotors at
    speeds ``ω_i`` at ``r_i``:

    - rotor drag ("H force") at each hub: ``H_i = −ω_i diag(k_d, k_d, k_z) (v_b + w × r_i)``;
    - parasitic drag at the centre of mass: ``D = −‖v_b‖ diag(c_Dx, c_Dy, c_Dz) v_b``;
    - translational lift, added to each rotor's thrust: ``k_h ((v_b + w × r_i)_x² + (v_b + w × r_i)_y²)``;

    the force ``R (Σ (T_i + H_i) + D)`` in the world frame. Here the body rates ``w`` are 0 (at equal
    rotor speeds the ``w × r_i`` terms cancel anyway when ``Σ r_i = 0``, as on every preset), the rotors turn
    at equal speeds (no moment) clipped to ``[rotor_speed_min, rotor_speed_max]`` as rotorpy clips them, and
    the attitude ``R`` is the one ``SE3Control`` commands for the thrust direction and yaw.

    On the Crazyflie ``c_D* = 0`` and ``k_h = 0``: only the rotor drag acts, ``k_d = 1.025e-6`` along the body
    x and y axes and ``k_z = 7.55e-7`` along body z, N per (rad/s · m/s), proportional to the sum of the rotor
    speeds (about 7 200 rad/s at hover: 7.4 mN per m/s, 0.25 m/s² per m/s of airspeed).
    """

    mass: float
    num_rotors: int
    k_eta: float
    k_d: float
    k_z: float
    k_h: float
    c_d: tuple[float, float, float]
    rotor_speed_range: tuple[float, float]

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> RotorDrag:
        """From rotorpy ``quad_params`` (rotorpy's defaults, 0, for the drag coefficients it lacks)."""
        return cls(
            mass=float(params["mass"]),
            num_rotors=int(params["num_rotors"]),
            k_eta=float(params["k_eta"]),
            k_d=float(params.get("k_d", 0.0)),
            k_z=float(params.get("k_z", 0.0)),
            k_h=float(params.get("k_h", 0.0)),
            c_d=tuple(float(params.get(k, 0.0)) for k in ("c_Dx", "c_Dy", "c_Dz")),  # type: ignore[arg-type]
            rotor_speed_range=(float(params["rotor_speed_min"]), float(params["rotor_speed_max"])),
        )

    def force(self, velocity: ArrayLike, thrust: ArrayLike, yaw: ArrayLike) -> np.ndarray:
        """The aerodynamic force (N, world frame) when the rotors' collective thrust (without translational
        lift) is ``thrust`` (N, world vector: its direction the body z axis) at heading ``yaw`` (rad) and
        airspeed ``velocity`` (m/s), each row of (N, 3) / (N,) arrays: drag plus translational lift."""
        v = np.atleast_2d(np.asarray(velocity, float))
        f = np.atleast_2d(np.asarray(thrust, float))
        psi = np.broadcast_to(np.asarray(yaw, float), (v.shape[0],))
        mag = np.linalg.norm(f, axis=1)
        b3 = f / np.where(mag > 0, mag, 1.0)[:, None]
        b3[mag == 0] = (0.0, 0.0, 1.0)
        R = _attitude(b3, psi)
        vb = np.einsum("nji,nj->ni", R, v)  # Rᵀ v
        lo, hi = self.rotor_speed_range
        omega = np.clip(np.sqrt(mag / (self.num_rotors * self.k_eta)), lo, hi)
        n = self.num_rotors
        body = -(n * omega)[:, None] * np.array([self.k_d, self.k_d, self.k_z]) * vb
        body -= np.linalg.norm(vb, axis=1)[:, None] * np.asarray(self.c_d) * vb
        body[:, 2] += n * self.k_h * (vb[:, 0] ** 2 + vb[:, 1] ** 2)
        return np.einsum("nij,nj->ni", R, body)

    def feedforward(
        self, velocity: ArrayLike, acceleration: ArrayLike, yaw: ArrayLike, gravity: ArrayLike
    ) -> np.ndarray:
        """The acceleration (N, 3), m/s², to hand SE3 as ``x_ddot`` so that its commanded thrust
        ``m (x_ddot − g)`` plus the aerodynamic force at that thrust, the yaw and the reference velocity is
        ``m (acceleration − g)``: ``acceleration − F_aero / m``, the fixed point of the force at the thrust it
        implies (:data:`DRAG_ITERATIONS`)."""
        v = np.atleast_2d(np.asarray(velocity, float))
        a = np.atleast_2d(np.asarray(acceleration, float))
        g = np.asarray(gravity, float).reshape(3)
        want = self.mass * (a - g)
        f = want.copy()
        for _ in range(DRAG_ITERATIONS):
            f = want - self.force(v, f, yaw)
        return f / self.mass + g


class RotorpyTrajectory:
    """A tofly trajectory in rotorpy's trajectory protocol (``update(t) -> dict``); see the module.

    Parameters
    ----------
    traj : Segment, ExactTrajectory, PiecewiseThrustTrajectory, MinSnapTrajectory or any Flight
    yaw : YawPolicy, float, "velocity", (3,) point or callable
        As in :func:`tofly.flat.flat_outputs` (default a fixed yaw of 0); a generic Flight takes a number
        only.
    rate_hz : float
        The grid of the yaw series and of the cache, Hz: the simulator's rate (rotorpy's default 100).
    drag : RotorDrag, optional
        A drag feedforward: ``x_ddot`` becomes :meth:`RotorDrag.feedforward` of the trajectory's velocity,
        acceleration and yaw at every time (before, during and after the flight), the acceleration whose
        thrust cancels the modelled aerodynamic force; ``x`` to ``x_dot`` and the jerk and snap stay the
        trajectory's (SE3 reads no jerk or snap). :attr:`planned_acceleration` gives the plan's own.

    Raises
    ------
    InvalidInputError
        An object that is not a trajectory, a yaw policy a generic Flight cannot take, a bad rate, or a
        gravity that is not rotorpy's (:func:`check_gravity`).
    """

    def __init__(
        self, traj: Any, *, yaw: Any = 0.0, rate_hz: float = 100.0, drag: RotorDrag | None = None
    ) -> None:
        if not hasattr(traj, "sample") or not hasattr(traj, "duration"):
            raise InvalidInputError(
                f"a trajectory to fly must be a tofly.Segment, a plan, a MinSnapTrajectory or a Flight, got "
                f"{type(traj).__name__}"
            )
        self.traj = traj
        self.exact = _exact_type(traj)
        if not self.exact and not is_real(yaw):
            raise InvalidInputError(
                f"a {type(traj).__name__} takes a fixed yaw (a number, rad) only; yaw policies need a tofly "
                "plan (the flat outputs)"
            )
        self.yaw_policy = yaw
        if drag is not None and not isinstance(drag, RotorDrag):
            raise InvalidInputError(f"drag must be a RotorDrag or None, got {type(drag).__name__}")
        self.drag = drag
        self.rate_hz = positive_float("rate_hz", rate_hz)
        self.duration = float(traj.duration)
        if not (math.isfinite(self.duration) and self.duration >= 0):
            raise InvalidInputError(f"trajectory duration must be finite and >= 0, got {show(self.duration)}")
        self.gravity = check_gravity(_gravity_of(traj))
        n = math.floor(self.duration * self.rate_hz + 1e-9)
        grid = np.arange(n + 1) / self.rate_hz
        grid = grid[grid < self.duration - GRID_TOL]
        self.grid = np.append(grid, self.duration)
        rows = self._kinematics(self.grid, with_yaw=True)
        for k in ("x", "x_dot", "x_ddot", "yaw", "yaw_dot"):
            if not np.all(np.isfinite(rows[k])):
                raise InvalidInputError(f"the trajectory's {k} is not finite at some times: it cannot fly")
        self._grid_rows = rows
        self._yaw = rows["yaw"]
        self._yaw_dot = rows["yaw_dot"]
        self._yaw_ddot = np.gradient(self._yaw_dot, self.grid) if self.grid.size > 1 else np.zeros(1)
        rows["yaw_ddot"] = self._yaw_ddot
        self._grid_planned_acc = rows["x_ddot"].copy()
        rows["x_ddot"] = self._compensated(rows["x_dot"], rows["x_ddot"], rows["yaw"])
        self._end = {k: rows[k][-1].copy() for k in ("x", "x_dot")}
        self._end_yaw = float(self._yaw[-1])

    # ------------------------------------------------------------------------------ evaluation
    def _kinematics(self, t: np.ndarray, *, with_yaw: bool = False) -> dict[str, np.ndarray]:
        """x to x_ddddot at times in [0, duration] (and the yaw series, on the grid)."""
        out: dict[str, np.ndarray] = {}
        if self.exact:
            f = flat_outputs(self.traj, t, yaw=self.yaw_policy if with_yaw else 0.0)
            # NaN only where the thrust direction is undefined (‖q‖ = 0 exactly, a zero-length segment).
            out.update(
                x=f.position,
                x_dot=f.velocity,
                x_ddot=f.acceleration,
                x_dddot=np.nan_to_num(f.jerk, nan=0.0),
                x_ddddot=np.nan_to_num(f.snap, nan=0.0),
            )
            if self.duration == 0.0:  # nothing to fly: the hold of the end (below), from the start
                for k in ("x_ddot", "x_dddot", "x_ddddot"):
                    out[k] = np.zeros_like(out[k])
            if with_yaw:
                out.update(yaw=np.asarray(f.yaw, float), yaw_dot=np.asarray(f.yaw_rate, float))
            return out
        T, h = self.duration, FD_STEP
        s = self.traj.sample(t)
        if isinstance(self.traj, RampThrustTrajectory):
            edges = self.traj.node_times
            k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(self.traj.piece_durations) - 1)
            jerk = self.traj.piece_jerk[k]
            out.update(
                x=np.asarray(s.position, float),
                x_dot=np.asarray(s.velocity, float),
                x_ddot=np.asarray(s.acceleration, float),
                x_dddot=jerk,
                x_ddddot=np.zeros_like(jerk),
            )
            if with_yaw:
                out.update(yaw=np.full(t.size, float(self.yaw_policy)), yaw_dot=np.zeros(t.size))
            return out
        lo, hi = np.maximum(t - h, 0.0), np.minimum(t + h, T)
        a_lo, a_hi = self.traj.sample(lo).acceleration, self.traj.sample(hi).acceleration
        with np.errstate(invalid="ignore", divide="ignore"):
            jerk = np.where((hi > lo)[:, None], (a_hi - a_lo) / (hi - lo)[:, None], 0.0)
        if T > 2 * h:
            c = np.clip(t, h, T - h)
            a_m, a_c, a_p = (self.traj.sample(x).acceleration for x in (c - h, c, c + h))
            snap = (a_p - 2.0 * a_c + a_m) / (h * h)
        else:
            snap = np.zeros_like(jerk)
        out.update(
            x=np.asarray(s.position, float),
            x_dot=np.asarray(s.velocity, float),
            x_ddot=np.asarray(s.acceleration, float),
            x_dddot=jerk,
            x_ddddot=snap,
        )
        if with_yaw:
            out.update(yaw=np.full(t.size, float(self.yaw_policy)), yaw_dot=np.zeros(t.size))
        return out

    def _compensated(self, v: np.ndarray, a: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        if self.drag is None:
            return a
        return self.drag.feedforward(v, a, yaw, self.gravity)

    def planned_acceleration(self, times: ArrayLike) -> np.ndarray:
        """The trajectory's own acceleration (N, 3) at ``times``, before any drag feedforward (the hold's
        outside ``[0, duration]``)."""
        return self._flat(times)["x_ddot"]

    def flat(self, times: ArrayLike) -> dict[str, np.ndarray]:
        """The flat outputs at any real ``times`` (vectorised ``update``): (N, 3) ``x`` to ``x_ddddot``, (N,)
        ``yaw``, ``yaw_dot``, ``yaw_ddot``; ``x_ddot`` with the drag feedforward, if any."""
        out = self._flat(times)
        out["x_ddot"] = self._compensated(out["x_dot"], out["x_ddot"], out["yaw"])
        return out

    def _flat(self, times: ArrayLike) -> dict[str, np.ndarray]:
        t = np.atleast_1d(np.asarray(times, dtype=float)).ravel()
        if np.any(np.isnan(t)):
            raise InvalidInputError("times must not be NaN")
        T = self.duration
        inside = (t >= 0.0) & (t <= T)
        n = t.size
        out = {k: np.zeros((n, 3)) for k in _KEYS}
        out.update(yaw=np.full(n, self._end_yaw), yaw_dot=np.zeros(n), yaw_ddot=np.zeros(n))
        if np.any(inside):
            ti = t[inside]
            order = np.argsort(ti, kind="stable")  # flat_outputs takes non-decreasing times
            kin = self._kinematics(ti[order])
            idx = np.flatnonzero(inside)[order]
            for k in _KEYS:
                out[k][idx] = kin[k]
            out["yaw"][inside] = np.interp(ti, self.grid, self._yaw)
            out["yaw_dot"][inside] = np.interp(ti, self.grid, self._yaw_dot)
            out["yaw_ddot"][inside] = np.interp(ti, self.grid, self._yaw_ddot)
        before = t < 0.0
        if np.any(before):
            for k in _KEYS:
                out[k][before] = self._grid_rows[k][0]
            out["x_ddot"][before] = self._grid_planned_acc[0]
            out["yaw"][before] = self._yaw[0]
        after = t > T
        if np.any(after):
            dt = np.where(np.isinf(t[after]), 0.0, t[after] - T)
            out["x"][after] = self._end["x"][None, :] + dt[:, None] * self._end["x_dot"][None, :]
            out["x_dot"][after] = self._end["x_dot"]
        return out

    def update(self, t: float) -> dict[str, Any]:
        """rotorpy's protocol: the flat outputs at time ``t`` (s) as a dict of (3,) arrays and floats."""
        t = float(t)
        k = round(t * self.rate_hz) if math.isfinite(t) else -1
        if 0 <= k < self.grid.size and abs(t - self.grid[k]) <= GRID_TOL:
            row = {key: self._grid_rows[key][k] for key in self._grid_rows}
        elif 0.0 <= t <= self.duration and abs(t - self.duration) <= GRID_TOL:
            row = {key: self._grid_rows[key][-1] for key in self._grid_rows}
        else:
            row = {key: v[0] for key, v in self.flat(np.array([t])).items()}
        out: dict[str, Any] = {k: np.array(row[k], dtype=float) for k in _KEYS}
        out.update(yaw=float(row["yaw"]), yaw_dot=float(row["yaw_dot"]), yaw_ddot=float(row["yaw_ddot"]))
        return out

    @property
    def start(self) -> dict[str, Any]:
        """The flat outputs at ``t = 0``."""
        return self.update(0.0)

    def describe_yaw(self) -> str:
        """The yaw policy, as text."""
        p = self.yaw_policy
        if isinstance(p, YawPolicy):
            return p.describe()
        return f"fixed {float(p):.6g} rad" if is_real(p) else str(p)
