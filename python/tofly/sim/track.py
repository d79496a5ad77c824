"""Fly a tofly trajectory in rotorpy's simulator: :func:`track` and its :class:`TrackResult`.

The flight is rotorpy's own loop (``rotorpy.simulate.simulate``, 3.0.0): its ``Multirotor`` model (rigid
body, first-order motor lag ``tau_m``, rotor speeds clipped to ``[rotor_speed_min, rotor_speed_max]``,
rotor drag with ``aero=True``) integrated by ``solve_ivp`` over each step of ``1/rate_hz``, commanded
motor speeds from the controller (by default its stock ``SE3Control``, Lee/Mellinger geometric tracking
with rotorpy's gains), no wind, and the controller reading the true state (no motion-capture noise). The
vehicle starts on the trajectory: at its first position and velocity, level at the first yaw, not
rotating, its rotors at hover speed ``sqrt(m g / (n k_eta))``. The reference is
:class:`~tofly.sim.adapter.RotorpyTrajectory`; the flight lasts the trajectory's duration plus ``settle``
seconds of the held final state, so an overshoot at the end counts.

With ``drag_feedforward=True`` (and ``aero``) the reference's acceleration is handed to the controller with
the feedforward that cancels rotorpy's modelled aerodynamic force at the reference velocity
(:class:`~tofly.sim.adapter.RotorDrag`); the controller is unchanged. Off by default: measured on the survey
it helps every planner, minimum snap most (``tofly.sim.recommended``).

What is measured, over every simulator step of the whole flight:

- ``error``: ``‖x − x_ref‖``, m; ``max_error`` and ``rms_error``;
- ``saturation``: the fraction of steps at which the controller commands a rotor speed outside
  ``[rotor_speed_min, rotor_speed_max]``, so that the model clips it: that rotor is at its limit;
- ``max_body_rate``: the largest ``‖ω‖`` of the flown body rates, rad/s.

A flight is *trackable* (:meth:`TrackResult.trackable`) when it completes, its largest error is at most
:data:`TRACKABLE_ERROR` and its saturation at most :data:`TRACKABLE_SATURATION` (issue 16's criterion).

rotorpy stops a flight early that goes faster than 20 m/s on an axis or spins faster than 100 rad/s
(``safety_exit``); :attr:`TrackResult.exit_status` says so and :attr:`TrackResult.completed` is False.
The sensors rotorpy simulates alongside (IMU, motion capture) draw from numpy's global generator: it is
seeded with ``seed`` for the flight and restored afterwards, so a flight is repeatable and the caller's
random state untouched (they do not affect the flight unless the vehicle has ``motor_noise_std``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import is_integer, non_negative_float, positive_float, show
from ..errors import InvalidInputError
from ._rotorpy import load_params, require_rotorpy
from .adapter import ROTORPY_GRAVITY, RotorDrag, RotorpyTrajectory
from .vehicle import Vehicle, as_vehicle

__all__ = [
    "MAX_KD_ATT_STEP",
    "TRACKABLE_ERROR",
    "TRACKABLE_SATURATION",
    "TrackResult",
    "default_rate",
    "track",
]

#: Largest tracking error of a trackable flight, m (issue 16).
TRACKABLE_ERROR = 0.5
#: Largest fraction of time with a rotor at its limit of a trackable flight (issue 16).
TRACKABLE_SATURATION = 0.05
#: SE3Control's attitude D gain where the vehicle's params give none (rotorpy 3.0.0).
_SE3_KD_ATT = 57.0
#: Largest ``kd_att / rate_hz`` of a flight with rotorpy's SE3 controller. Its attitude loop commands a
#: moment ``−kd_att ω`` held over each step, stable as a discrete loop only for ``kd_att × step`` below
#: about 2 (``|1 − kd_att × step| < 1``), and the motor lag shrinks that. Measured on the Crazyflie Brushless
#: (kd_att 361.6 /s), a 2 s minimum-snap hop: rotors chatter between their limits at 1.8 (200 Hz: 30 %
#: saturated), 2.4 (150 Hz) and 3.6 (100 Hz: 83 %), and the flight is the same to 1 mm at 1.2 (300 Hz),
#: 0.9 and 0.72 (500 Hz: 0 %).
MAX_KD_ATT_STEP = 1.25
#: Default time flown after the end, s: several times the closed loop's settling time (the SE3 gains
#: kp = 6.5, kd = 4 per s² and s give a time constant of about 0.6 s horizontally).
DEFAULT_SETTLE = 1.0
#: Default of :func:`track`'s ``drag_feedforward``.
DEFAULT_DRAG_FEEDFORWARD = False


@dataclass(frozen=True, eq=False)
class TrackResult:
    """A flight in rotorpy and how well it tracked its reference.

    Attributes
    ----------
    vehicle : str
    controller : str
    duration : float
        The reference trajectory's duration, s.
    settle : float
        Time flown after it, s.
    rate_hz : float
        Simulator rate, Hz.
    time : (N,) s
    position, velocity : (N, 3) flown, m and m/s (world frame, z up)
    attitude : (N, 4) flown quaternions (x, y, z, w), body to world
    body_rates : (N, 3) flown, rad/s in the body frame
    rotor_speeds, commanded_rotor_speeds : (N, n) rad/s
    rotor_speed_range : (float, float)
        The rotors' ``(rotor_speed_min, rotor_speed_max)``, rad/s.
    reference_position, reference_velocity : (N, 3) the reference at the same times
    error : (N,) ``‖position − reference_position‖``, m
    max_error, max_error_time, rms_error : float
        m, s, m.
    saturation : float
        Fraction of steps with a commanded rotor speed outside the rotor's range.
    max_body_rate : float
        rad/s.
    reference_peak_thrust : float
        The reference's largest specific thrust ``‖ẍ − g‖``, m/s², sampled at the simulator's steps.
    thrust_fraction : float
        ``reference_peak_thrust`` over the vehicle's ``max_thrust / mass``: above 1 the plan asks for more
        thrust than the rotors have.
    drag_feedforward : bool
        The reference carried the drag feedforward (:func:`track`'s ``drag_feedforward`` with ``aero``).
    feedforward_peak_thrust : float
        The largest ``‖x_ddot − g‖`` handed to the controller, m/s²: with the drag feedforward, the thrust
        the plan needs against rotorpy's drag as well; without, ``reference_peak_thrust``.
    feedforward_thrust_fraction : float
        ``feedforward_peak_thrust`` over ``max_thrust / mass``.
    exit_status : str
        rotorpy's ``ExitStatus`` name (``TIMEOUT`` when the flight ran to its end).
    completed : bool
        The flight ran to its end (no safety stop).
    """

    vehicle: str
    controller: str
    duration: float
    settle: float
    rate_hz: float
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    rotor_speeds: np.ndarray
    commanded_rotor_speeds: np.ndarray
    rotor_speed_range: tuple[float, float]
    reference_position: np.ndarray
    reference_velocity: np.ndarray
    error: np.ndarray
    max_error: float
    max_error_time: float
    rms_error: float
    saturation: float
    max_body_rate: float
    reference_peak_thrust: float
    thrust_fraction: float
    exit_status: str
    completed: bool
    drag_feedforward: bool
    feedforward_peak_thrust: float
    feedforward_thrust_fraction: float

    def trackable(self, max_error: float = TRACKABLE_ERROR, saturation: float = TRACKABLE_SATURATION) -> bool:
        """Completed, with ``max_error`` (m) and ``saturation`` (fraction) at most the given bounds."""
        return bool(self.completed and self.max_error <= max_error and self.saturation <= saturation)

    def as_dict(self) -> dict[str, Any]:
        """The figures (no arrays) as plain Python values, for a JSON summary."""
        return {
            "vehicle": self.vehicle,
            "controller": self.controller,
            "duration_s": self.duration,
            "settle_s": self.settle,
            "rate_hz": self.rate_hz,
            "steps": int(self.time.size),
            "max_error_m": self.max_error,
            "max_error_time_s": self.max_error_time,
            "rms_error_m": self.rms_error,
            "saturation": self.saturation,
            "max_body_rate_rad_s": self.max_body_rate,
            "reference_peak_thrust_m_s2": self.reference_peak_thrust,
            "thrust_fraction": self.thrust_fraction,
            "drag_feedforward": self.drag_feedforward,
            "feedforward_peak_thrust_m_s2": self.feedforward_peak_thrust,
            "feedforward_thrust_fraction": self.feedforward_thrust_fraction,
            "final_error_m": float(self.error[-1]),
            "exit_status": self.exit_status,
            "completed": self.completed,
            "trackable": self.trackable(),
            "criterion": {"max_error_m": TRACKABLE_ERROR, "saturation": TRACKABLE_SATURATION},
        }

    def __str__(self) -> str:
        verdict = "trackable" if self.trackable() else "NOT trackable"
        return (
            f"{self.vehicle} / {self.controller}: {self.duration:.3f} s (+{self.settle:g} s settle), "
            f"max error {self.max_error:.3f} m at {self.max_error_time:.2f} s, "
            f"rms {self.rms_error:.3f} m, "
            f"saturation {100 * self.saturation:.1f} %, max body rate {self.max_body_rate:.2f} rad/s, "
            f"{self.exit_status}: {verdict}"
        )


def _controller(controller: Any, params: dict[str, Any]) -> tuple[Any, str]:
    if isinstance(controller, str):
        if controller != "se3":
            raise InvalidInputError(
                f"controller must be 'se3' or a rotorpy controller object, got {show(controller)}"
            )
        from rotorpy.controllers.quadrotor_control import SE3Control

        return SE3Control(params), "se3"
    if not callable(getattr(controller, "update", None)):
        raise InvalidInputError(
            f"controller must be 'se3' or an object with update(t, state, flat_output), got "
            f"{type(controller).__name__}"
        )
    return controller, type(controller).__name__


def track(
    traj: Any,
    vehicle: Vehicle | str = "crazyflie",
    controller: Any = "se3",
    *,
    yaw: Any = 0.0,
    rate_hz: float | None = None,
    settle: float = DEFAULT_SETTLE,
    seed: int = 0,
    aero: bool = True,
    drag_feedforward: bool = DEFAULT_DRAG_FEEDFORWARD,
) -> TrackResult:
    """Fly ``traj`` in rotorpy on ``vehicle`` with ``controller`` and measure the tracking (see the module).

    Parameters
    ----------
    traj : Segment, ExactTrajectory, PiecewiseThrustTrajectory, MinSnapTrajectory or any Flight
        Planned with rotorpy's gravity ``(0, 0, −9.81)``.
    vehicle : Vehicle or str
        A rotorpy preset name (:data:`tofly.sim.PRESETS`) or a :class:`Vehicle` with rotorpy ``params``.
    controller : "se3" or object
        rotorpy's stock ``SE3Control``, or any object with rotorpy's ``update(t, state, flat_output)``
        returning ``cmd_motor_speeds``.
    yaw
        The yaw policy of the reference (:class:`~tofly.sim.adapter.RotorpyTrajectory`).
    rate_hz : float, optional
        Simulator and controller rate, Hz. Default: rotorpy's 100, or for the ``"se3"`` controller the
        smallest multiple of 100 Hz at which its attitude loop is stable (:func:`default_rate`): 300 Hz for
        ``crazyfliebrushless``. A rate too low for SE3's attitude gain is refused.
    settle : float
        Seconds flown after the end of the trajectory (default 1).
    seed : int
        Seed of numpy's global generator during the flight (restored afterwards).
    aero : bool
        rotorpy's aerodynamic forces (rotor drag, parasitic drag) on, as its default.
    drag_feedforward : bool
        With ``aero``, hand the controller the reference acceleration plus the feedforward that cancels
        rotorpy's modelled aerodynamic force at the reference velocity, yaw and thrust
        (:class:`~tofly.sim.adapter.RotorDrag`, the vehicle's own coefficients); the controller is unchanged.
        Without ``aero`` there is no drag and nothing to cancel: no feedforward.

    Raises
    ------
    SimUnavailableError
        rotorpy is not installed (``pip install 'tofly[sim]'``).
    InvalidInputError
        A bad argument, a vehicle without a rotorpy model, or a trajectory planned in another gravity.
    """
    v = as_vehicle(vehicle)
    if rate_hz is not None:
        positive_float("rate_hz", rate_hz)
    settle = non_negative_float("settle", settle)
    if not is_integer(seed) or seed < 0:
        raise InvalidInputError(f"seed must be a non-negative integer, got {show(seed)}")
    if not isinstance(aero, bool):
        raise InvalidInputError(f"aero must be True or False, got {show(aero)}")
    if not isinstance(drag_feedforward, bool):
        raise InvalidInputError(f"drag_feedforward must be True or False, got {show(drag_feedforward)}")
    require_rotorpy()
    params = load_params(v)
    ctrl, ctrl_name = _controller(controller, params)
    rate = _rate(rate_hz, params, ctrl_name == "se3")
    drag = RotorDrag.from_params(params) if (aero and drag_feedforward) else None
    ref = RotorpyTrajectory(traj, yaw=yaw, rate_hz=rate, drag=drag)

    from rotorpy.estimators.nullestimator import NullEstimator
    from rotorpy.sensors.external_mocap import MotionCapture
    from rotorpy.sensors.imu import Imu
    from rotorpy.simulate import simulate
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import NoWind
    from rotorpy.world import World

    start = ref.start
    n_rot = int(params["num_rotors"])
    hover = math.sqrt(params["mass"] * ROTORPY_GRAVITY / (n_rot * params["k_eta"]))
    psi = float(start["yaw"])
    initial = {
        "x": np.array(start["x"], float),
        "v": np.array(start["x_dot"], float),
        "q": np.array([0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2)]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(n_rot, hover),
    }
    model = Multirotor(params, initial_state=initial, control_abstraction="cmd_motor_speeds", aero=aero)
    world = World.empty(_extents(ref))
    state_before = np.random.get_state()
    np.random.seed(seed)
    try:
        out = simulate(
            world,
            initial,
            model,
            ctrl,
            ref,
            NoWind(),
            Imu(sampling_rate=rate),
            MotionCapture(sampling_rate=rate, with_artifacts=False),
            NullEstimator(),
            ref.duration + settle,
            1.0 / rate,
            0.25,
            False,
            terminate=False,
        )
    finally:
        np.random.set_state(state_before)
    time, state, control, flat, exit_status = out[0], out[1], out[2], out[3], out[8]
    return _result(v, ctrl_name, ref, settle, rate, params, time, state, control, flat, exit_status)


def default_rate(params: dict[str, Any]) -> float:
    """The simulator rate for rotorpy's SE3 controller on a vehicle, Hz: the smallest multiple of 100 Hz with
    ``kd_att / rate ≤`` :data:`MAX_KD_ATT_STEP` (100 Hz for the Crazyflie, Hummingbird and PX4 SIH,
    300 Hz for the Crazyflie Brushless, whose ``kd_att`` is 361.6 /s)."""
    kd = float(params.get("kd_att", _SE3_KD_ATT))
    return 100.0 * max(1, math.ceil(kd / (MAX_KD_ATT_STEP * 100.0)))


def _rate(rate_hz: float | None, params: dict[str, Any], se3: bool) -> float:
    if rate_hz is None:
        return default_rate(params) if se3 else 100.0
    rate = positive_float("rate_hz", rate_hz)
    kd = float(params.get("kd_att", _SE3_KD_ATT))
    if se3 and kd / rate > MAX_KD_ATT_STEP:
        raise InvalidInputError(
            f"at {show(rate)} Hz rotorpy's SE3 attitude loop (kd_att = {show(kd)} /s) chatters between the "
            f"rotor limits (kd_att / rate = {show(kd / rate)} > {MAX_KD_ATT_STEP:g}): use rate_hz >= "
            f"{show(math.ceil(kd / MAX_KD_ATT_STEP))}, or leave it out for {show(default_rate(params))}"
        )
    return rate


def _extents(ref: RotorpyTrajectory) -> tuple[float, ...]:
    """World bounds around the path (rotorpy only checks them for collisions with blocks; there are none)."""
    p = ref.flat(ref.grid)["x"]
    lo, hi = p.min(axis=0) - 100.0, p.max(axis=0) + 100.0
    return (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])


def _result(
    v: Vehicle,
    ctrl_name: str,
    ref: RotorpyTrajectory,
    settle: float,
    rate: float,
    params: dict[str, Any],
    time: np.ndarray,
    state: dict[str, np.ndarray],
    control: dict[str, np.ndarray],
    flat: dict[str, np.ndarray],
    exit_status: Any,
) -> TrackResult:
    x, xr = np.asarray(state["x"], float), np.asarray(flat["x"], float)
    err = np.linalg.norm(x - xr, axis=1)
    k = int(np.argmax(err))
    cmd = np.asarray(control["cmd_motor_speeds"], float)
    lo, hi = float(params["rotor_speed_min"]), float(params["rotor_speed_max"])
    clipped = np.any((cmd >= hi) | (cmd <= lo) | ~np.isfinite(cmd), axis=1)
    w = np.asarray(state["w"], float)
    g = np.asarray(ref.gravity, float)
    ff_peak = float(np.max(np.linalg.norm(np.asarray(flat["x_ddot"], float) - g, axis=1)))
    planned = ref.planned_acceleration(np.asarray(time, float)) if ref.drag is not None else flat["x_ddot"]
    peak = float(np.max(np.linalg.norm(np.asarray(planned, float) - g, axis=1)))
    name = getattr(exit_status, "name", str(exit_status))
    return TrackResult(
        vehicle=v.name,
        controller=ctrl_name,
        duration=ref.duration,
        settle=settle,
        rate_hz=rate,
        time=np.asarray(time, float),
        position=x,
        velocity=np.asarray(state["v"], float),
        attitude=np.asarray(state["q"], float),
        body_rates=w,
        rotor_speeds=np.asarray(state["rotor_speeds"], float),
        commanded_rotor_speeds=cmd,
        rotor_speed_range=(lo, hi),
        reference_position=xr,
        reference_velocity=np.asarray(flat["x_dot"], float),
        error=err,
        max_error=float(err[k]),
        max_error_time=float(time[k]),
        rms_error=float(np.sqrt(np.mean(err**2))),
        saturation=float(np.mean(clipped)),
        max_body_rate=float(np.max(np.linalg.norm(w, axis=1))),
        reference_peak_thrust=peak,
        thrust_fraction=peak / v.full_thrust_accel,
        exit_status=name,
        completed=name == "TIMEOUT",
        drag_feedforward=ref.drag is not None,
        feedforward_peak_thrust=ff_peak,
        feedforward_thrust_fraction=ff_peak / v.full_thrust_accel,
    )
