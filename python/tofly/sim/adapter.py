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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _core
from .._validate import is_real, positive_float, show
from ..errors import InvalidInputError
from ..flat import YawPolicy, flat_outputs
from ..minsnap import MinSnapTrajectory
from ..trajectory import ExactTrajectory, PiecewiseThrustTrajectory, RampThrustTrajectory

__all__ = ["FD_STEP", "GRAVITY_RTOL", "GRID_TOL", "ROTORPY_GRAVITY", "RotorpyTrajectory"]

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

    Raises
    ------
    InvalidInputError
        An object that is not a trajectory, a yaw policy a generic Flight cannot take, a bad rate, or a
        gravity that is not rotorpy's (:func:`check_gravity`).
    """

    def __init__(self, traj: Any, *, yaw: Any = 0.0, rate_hz: float = 100.0) -> None:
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

    def flat(self, times: ArrayLike) -> dict[str, np.ndarray]:
        """The flat outputs at any real ``times`` (vectorised ``update``): (N, 3) ``x`` to ``x_ddddot``, (N,)
        ``yaw``, ``yaw_dot``, ``yaw_ddot``."""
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
