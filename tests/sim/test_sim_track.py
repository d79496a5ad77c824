"""``tofly.sim.track`` (issue 16, part 4): flights in rotorpy 3.0.0, short and seeded (about 10 s in all).

- A hover starts at rotorpy's exact equilibrium and stays there.
- A short minimum-snap move flies exactly as rotorpy's own ``MinSnap`` class does in a flight set up by
  hand with rotorpy's ``simulate`` (so ``track`` is rotorpy's stock loop), and tracks within a bound from a
  linear model of the SE3 loop.
- A plan that asks for more thrust than the rotors have is reported saturated and untrackable, while the
  same move at 55 % of the thrust is trackable.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import tofly
from scipy.signal import impulse
from tofly import InvalidInputError, ToflyError
from tofly.minsnap import minimum_snap
from tofly.sim import (
    TRACKABLE_ERROR,
    TRACKABLE_SATURATION,
    SimUnavailableError,
    Vehicle,
    recommended_limits,
    track,
    tracking_model,
)
from tofly.survey import zigzag

pytest.importorskip("rotorpy", reason="rotorpy is the optional extra tofly[sim]")

CF = Vehicle.preset("crazyflie")
G = (0.0, 0.0, -9.81)


def test_hover_stays_put_and_the_flight_is_repeatable():
    """A zero-length plan is a hover. The vehicle starts at rotorpy's equilibrium (rotors at
    ``sqrt(m g / 4 k_eta)``, level, at rest) and SE3 commands exactly that, so only rounding moves it:
    1e-9 m over 0.5 s. A hover speed or gravity off by 1 % would move it by ~1e-4 m in that time."""
    hold = tofly.steer((0, 0, 1), (0, 0, 0), (0, 0, 1), (0, 0, 0), **CF.plan_kwargs(0.6))
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    r = track(hold, CF, settle=0.5)
    assert np.array_equal(np.random.get_state()[1], before)  # the caller's random state is untouched
    assert r.completed and r.exit_status == "TIMEOUT" and r.time.size == 51
    assert r.max_error <= 1e-9 and r.max_body_rate <= 1e-9 and r.saturation == 0.0
    assert r.trackable() and r.duration == 0.0 and r.settle == 0.5
    again = track(hold, CF, settle=0.5)
    assert np.array_equal(again.position, r.position)


def _by_hand(trajectory: object, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """rotorpy's own flight of ``trajectory`` (its stock pieces, set up as its examples do), for a
    comparison with ``track``: times and positions."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.estimators.nullestimator import NullEstimator
    from rotorpy.sensors.external_mocap import MotionCapture
    from rotorpy.sensors.imu import Imu
    from rotorpy.simulate import simulate
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import NoWind
    from rotorpy.world import World

    flat0 = trajectory.update(0.0)
    hover = math.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
    x0 = {"x": flat0["x"], "v": flat0["x_dot"], "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    out = simulate(World.empty((-10, 10, -10, 10, -10, 10)), x0, Multirotor(quad_params, initial_state=x0),
                   SE3Control(quad_params), trajectory, NoWind(), Imu(sampling_rate=100),
                   MotionCapture(sampling_rate=100), NullEstimator(), seconds, 0.01, 0.25, False,
                   terminate=False)
    return out[0], out[1]["x"]


def test_short_move_is_rotorpys_own_flight_and_tracks_within_the_linear_bound():
    from rotorpy.trajectories.minsnap import MinSnap

    pts = np.array([[0.0, 0.0, 1.0], [1.5, 0.5, 1.3]])
    length = float(np.linalg.norm(pts[1] - pts[0]))
    theirs = MinSnap(pts, v_avg=length / 2.0, v_max=100.0, verbose=False)  # a 2 s move
    ours = minimum_snap(pts, theirs.delta_t, gravity=G)
    r = track(ours, CF)
    t, x = _by_hand(theirs, ours.duration + 1.0)
    # The references agree to ~1e-12 m (test_sim_adapter); the closed loop carries that to the flown
    # states without growth worth naming: 1e-6 m is the reference's difference times 1e6.
    assert np.array_equal(r.time, t)
    assert np.max(np.abs(r.position - x)) <= 1e-6
    err = np.linalg.norm(x - np.array([theirs.update(s)["x"] for s in t]), axis=1)
    assert r.max_error == pytest.approx(float(err.max()), abs=1e-6)
    assert r.rms_error == pytest.approx(float(np.sqrt(np.mean(err**2))), abs=1e-6)

    # Linear model of SE3 on each axis (small tilts; here under 25°): the commanded acceleration reaches
    # the vehicle through the motor lag tau_m and the attitude loop (first moment kd_att/kp_att), a delay
    # τ = tau_m + kd_att/kp_att, so the error obeys e'' + kd e' + kp e = −τ j + d, with j the reference
    # jerk and d the rotor drag (|d| ≤ 4 k_d ω_max |v| / m). Hence |e_i| ≤ H_i (τ max|j_i| + max|d_i|), with
    # H_i = ∫|h_i| the L1 norm of the impulse response of 1/(s² + kd s + kp).
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params as qp

    c = SE3Control(qp)
    tau = qp["tau_m"] + c.kd_att / c.kp_att
    s = np.linspace(0.0, 30.0, 300_001)  # 30 s: both loops' impulse responses have decayed by e^-40
    h_l1 = [float(np.trapezoid(np.abs(impulse(([1.0], [1.0, kd, kp]), T=s)[1]), s))
            for kp, kd in zip(c.kp_pos, c.kd_pos, strict=True)]
    grid = np.linspace(0.0, ours.duration, 2001)
    jerk = np.max(np.abs(ours.evaluate(grid, 3)), axis=0)
    drag = 4 * qp["k_d"] * qp["rotor_speed_max"] * np.max(np.abs(ours.evaluate(grid, 1)), axis=0) / qp["mass"]
    bound = float(np.linalg.norm(np.array(h_l1) * (tau * jerk + drag)))
    assert r.max_error <= bound, (r.max_error, bound)  # 0.14 m against 0.52 m
    assert r.trackable() and r.max_error < TRACKABLE_ERROR and r.saturation == 0.0


def test_more_thrust_than_the_rotors_have_is_saturated_and_untrackable():
    """The same flying-start steer at 130 % and at 55 % of the Crazyflie's thrust. A bang-bang plan holds
    ‖u‖ = accel_max throughout, so its peak is 1.3 (0.55) of the vehicle's thrust to rounding; at 130 % the
    rotors are commanded beyond their top speed most of the time."""
    start, v0, end = (0, 0, 1), (3, 0, 0), (0, 3, 1)
    over = track(tofly.steer(start, v0, end, (0, 0, 0), accel_max=1.3 * CF.full_thrust_accel, gravity=G), CF)
    assert over.thrust_fraction == pytest.approx(1.3, rel=1e-9)
    assert over.saturation > 4 * TRACKABLE_SATURATION and not over.trackable()
    fine = track(tofly.steer(start, v0, end, (0, 0, 0), **CF.plan_kwargs(0.55)), CF)
    assert fine.thrust_fraction == pytest.approx(0.55, rel=1e-9)
    assert fine.trackable() and fine.saturation <= TRACKABLE_SATURATION
    assert fine.as_dict()["trackable"] is True and over.as_dict()["trackable"] is False


def test_recommended_limits_fly_a_climb_trackably():
    """The measured recommendation (tofly.sim.recommended) on a case of its sweep: the climb, 4 m east and
    3 m up from rest to rest, measured at 0.266 m (2.20 s); the bound, 0.3 m, leaves 0.034 m for a change
    of the planner's answer, and the climb must beat the 2.44 s of the recommendation before the tracking
    model."""
    lim = recommended_limits("crazyflie")
    assert lim.accel_max == pytest.approx(0.85 * CF.full_thrust_accel, rel=1e-15)
    assert (lim.max_tilt, lim.max_thrust_rate, lim.max_speed, lim.hover_ends) == (50.0, 15.0, None, True)
    assert lim.max_tracking_error == 0.45 and lim.tracking == tracking_model("crazyflie")
    climb = tofly.steer((0, 0, 0), (0, 0, 0), (4, 0, 3), (0, 0, 0), limits=lim, gravity=G)
    r = track(climb, CF)
    assert r.trackable() and r.max_error < 0.3 and climb.duration < 2.44
    with pytest.raises(InvalidInputError, match="no measured limits"):
        recommended_limits("hummingbird")


@pytest.mark.slow
def test_recommended_limits_fly_the_survey_trackably():
    """The survey of the measurement (a few seconds of simulation): trackable, and issue 16's target: at
    least 10 % faster than the fastest trackable minimum-snap plan (20.43 s at a margin of 0.75,
    benches/bench_sim_tracking.py). Measured 18.07 s and 0.481 m, no saturation."""
    traj = tofly.plan(zigzag(), limits=recommended_limits("crazyflie"), gravity=G)
    r = track(traj, CF)
    assert r.trackable() and traj.duration <= 0.9 * 20.43


def test_a_custom_controller_is_called():
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params

    class Counting(SE3Control):
        calls = 0

        def update(self, t, state, flat_output):
            Counting.calls += 1
            return super().update(t, state, flat_output)

    hold = tofly.steer((0, 0, 1), (0, 0, 0), (0, 0, 1), (0, 0, 0), **CF.plan_kwargs(0.6))
    r = track(hold, CF, Counting(quad_params), settle=0.2)
    assert r.controller == "Counting" and Counting.calls == r.time.size == 21


@pytest.mark.parametrize(
    "kwargs",
    [{"controller": "lqr"}, {"controller": 3}, {"vehicle": Vehicle.from_thrust(0.03, 0.6)}, {"settle": -1.0},
     {"rate_hz": 0.0}, {"seed": True}, {"aero": 1}, {"vehicle": "crazyfly"},
     {"vehicle": "crazyfliebrushless", "rate_hz": 200.0}],  # SE3 chatters there (MAX_KD_ATT_STEP)
)
def test_bad_input(kwargs):
    hold = tofly.steer((0, 0, 1), (0, 0, 0), (0, 0, 1), (0, 0, 0), **CF.plan_kwargs(0.6))
    with pytest.raises(InvalidInputError):
        track(hold, **kwargs)


def test_default_rate_keeps_se3s_attitude_loop_stable():
    from tofly.sim._rotorpy import load_params
    from tofly.sim.track import MAX_KD_ATT_STEP, default_rate

    rates = {n: default_rate(load_params(Vehicle.preset(n))) for n in ("crazyflie", "crazyfliebrushless")}
    assert rates == {"crazyflie": 100.0, "crazyfliebrushless": 300.0}  # kd_att 57 and 361.6 /s
    assert 361.58 / 300.0 <= MAX_KD_ATT_STEP < 361.58 / 200.0


def test_without_rotorpy():
    code = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "rotorpy" or name.startswith("rotorpy."):
            raise ImportError(f"No module named {name!r} (blocked by the test)")
sys.meta_path.insert(0, Block())
import tofly, tofly.sim
from tofly.sim import SimUnavailableError, Vehicle, recommended_limits, track
print(Vehicle.preset("crazyflie").accel_max(0.6), recommended_limits("crazyflie").accel_max)
try:
    track(tofly.steer((0, 0, 1), (0, 0, 0), (1, 0, 1), (0, 0, 0), accel_max=11.5))
except SimUnavailableError as e:
    assert isinstance(e, ImportError) and isinstance(e, tofly.ToflyError)
    print("ERR", e)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "ERR" in done.stdout and "tofly[sim]" in done.stdout and "blocked by the test" in done.stdout
    assert issubclass(SimUnavailableError, ToflyError) and issubclass(SimUnavailableError, ImportError)
