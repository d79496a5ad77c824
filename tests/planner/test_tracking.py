"""tofly.tracking: the linear model of a controller's tracking error (issue 16).

- :meth:`TrackingModel.step` (a matrix exponential) against an ODE solver on the model's equations written
  out here from the module's docstring, at random thrusts, states and durations;
- :meth:`TrackingModel.drag_matrix` against ``tofly.sim.adapter.RotorDrag.force`` (no rotorpy needed:
  RotorDrag is built from the same constants);
- :meth:`TrackingModel.predicted_error` (own thrust at every instant) against the frozen propagator chained
  over ramps, on trajectories where freezing is exact;
- bad input.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from tofly import InvalidInputError
from tofly.sim.adapter import RotorDrag
from tofly.tracking import TrackingModel
from tofly.trajectory import RampThrustTrajectory

#: The Crazyflie's model (tofly.sim.tracking_model("crazyflie"), rotorpy's constants written out).
CF = TrackingModel(
    kp=(6.5, 6.5, 15.0),
    kd=(4.0, 4.0, 9.0),
    tau_across=0.1712,
    tau_along=0.1165,
    drag_error=0.0316,
    drag_gain=1.0038,
    mass=0.03,
    num_rotors=4,
    k_eta=2.3e-08,
    k_d=1.02506e-06,
    k_z=7.553e-07,
    rotor_speed_range=(0.0, 2500.0),
)
G = np.array([0.0, 0.0, -9.81])


def _thrust(rng: np.random.Generator) -> np.ndarray:
    """A specific thrust up to 60° from up, 3 to 15 m/s²."""
    tilt, az = rng.uniform(0, np.pi / 3), rng.uniform(0, 2 * np.pi)
    return rng.uniform(3, 15) * np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])


def _written_out(model: TrackingModel, u: np.ndarray):  # noqa: ANN202 - a closure for solve_ivp
    """The model's right-hand side from its equations (the module's docstring), not from generator()."""
    n = u / np.linalg.norm(u)
    lam = (np.eye(3) - np.outer(n, n)) / model.tau_across + np.outer(n, n) / model.tau_along
    omega = min(np.sqrt(np.linalg.norm(u) * model.mass / (model.num_rotors * model.k_eta)), 2500.0)
    body = np.diag([model.k_d, model.k_d, model.k_z])
    # W = R diag(k_d, k_d, k_z) Rᵀ · (−N ω / m) for any R with third column n.
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    r = np.column_stack([a, np.cross(n, a), n])
    w = -(model.num_rotors * omega / model.mass) * r @ body @ r.T
    kp, kd = np.diag(model.kp), np.diag(model.kd)

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        e, de, phi, v, acc, j = x.reshape(6, 3)
        dde = phi - model.drag_error * de + model.drag_gain * w @ v
        dphi = lam @ (-kp @ e - kd @ de - phi) - j
        return np.concatenate([de, dde, dphi, acc, j, np.zeros(3)])

    return rhs


def test_step_matches_an_ode_solver_on_the_written_out_model() -> None:
    rng = np.random.default_rng(16)
    for _ in range(20):
        u = _thrust(rng)
        h = float(rng.uniform(0.01, 0.6))
        x0 = rng.normal(size=18)
        want = solve_ivp(_written_out(CF, u), (0, h), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        got = CF.step(u, h) @ x0
        # DOP853 at rtol = atol = 1e-12 over at most 0.6 s of a system with rates up to ~1/τ_along ≈ 9 1/s
        # is accurate to ~1e-11 on states of O(1); expm to ~1e-15. 1e-9 leaves two orders for both.
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert np.array_equal(CF.step(u, 0.0), np.eye(18))


def test_drag_matrix_is_rotorpys_rotor_drag() -> None:
    rotor = RotorDrag(
        mass=CF.mass,
        num_rotors=CF.num_rotors,
        k_eta=CF.k_eta,
        k_d=CF.k_d,
        k_z=CF.k_z,
        k_h=0.0,
        c_d=(0.0, 0.0, 0.0),
        rotor_speed_range=CF.rotor_speed_range,
    )
    rng = np.random.default_rng(3)
    thrusts = [_thrust(rng) for _ in range(10)] + [np.array([0.0, 0.0, 200.0]), np.zeros(3)]  # clipped, 0
    for u in thrusts:
        yaw = float(rng.uniform(-np.pi, np.pi))  # W does not depend on the yaw (k_d equal on x and y)
        want = rotor.force(np.eye(3), np.tile(CF.mass * u, (3, 1)), np.full(3, yaw)).T / CF.mass
        # The same product in another order (rotations through einsum): rounding only, 1e-15 relative on
        # entries of ~0.25 1/s; 1e-12 absolute leaves three orders.
        np.testing.assert_allclose(CF.drag_matrix(u), want, rtol=0, atol=1e-12)


def _ramps(node_thrust: np.ndarray, h: float, v0: np.ndarray) -> RampThrustTrajectory:
    """A trajectory of ramps of ``h`` between ``node_thrust`` from the origin at ``v0`` (one segment)."""
    k = len(node_thrust) - 1
    draft = RampThrustTrajectory(
        method="direct",
        waypoints=np.zeros((2, 3)),
        segment_durations=np.array([k * h]),
        waypoint_velocities=np.array([v0, v0]),
        accel_max=20.0,
        gravity=G,
        piece_durations=np.full(k, h),
        node_thrust=node_thrust,
        waypoint_nodes=np.array([0, k]),
    )
    r, v = draft.node_states()
    return dataclasses.replace(
        draft, waypoints=np.array([r[0], r[-1]]), waypoint_velocities=np.array([v[0], v[-1]])
    )


def _chained_state(model: TrackingModel, traj: RampThrustTrajectory) -> np.ndarray:
    """The state ``(e, ė, φ)`` at the last node, as :func:`_chained`."""
    _, v = traj.node_states()
    u = traj.node_thrust
    x = np.concatenate([np.zeros(6), -(u[0] + G)])
    for p, h in enumerate(traj.piece_durations):
        full = np.concatenate([x, v[p], u[p] + G, (u[p + 1] - u[p]) / h])
        x = (model.step((u[p] + u[p + 1]) / 2, h) @ full)[:9]
    return x


def _chained(model: TrackingModel, traj: RampThrustTrajectory) -> np.ndarray:
    """The error at the nodes by :meth:`step` frozen at each ramp's mid thrust, from the vehicle at hover
    (``φ = −a_ref(0)``)."""
    _, v = traj.node_states()
    u = traj.node_thrust
    x = np.concatenate([np.zeros(6), -(u[0] + G)])
    out = [x[:3]]
    for p, h in enumerate(traj.piece_durations):
        full = np.concatenate([x, v[p], u[p] + G, (u[p + 1] - u[p]) / h])
        x = (model.step((u[p] + u[p + 1]) / 2, h) @ full)[:9]
        out.append(x[:3])
    return np.array(out)


def test_predicted_error_is_the_propagator_where_freezing_is_exact() -> None:
    rng = np.random.default_rng(5)
    # Vertical ramps without rotor drag: Λ is fixed by the direction alone, so the lag and jerk terms are
    # exact when frozen.
    vertical = np.column_stack([np.zeros((9, 2)), 9.81 + rng.uniform(-4, 4, 9)])
    vertical[0, 2] = vertical[-1, 2] = 9.81
    nodrag = dataclasses.replace(CF, drag_gain=0.0)
    # A constant tilted thrust with drag: W and Λ are constant.
    tilted = np.tile([3.0, -2.0, 9.81], (6, 1))
    for model, traj in (
        (nodrag, _ramps(vertical, 0.15, np.zeros(3))),
        (CF, _ramps(tilted, 0.2, np.array([1.0, 2.0, 0.0]))),
    ):
        got = model.predicted_error(traj, traj.node_times)
        # The ODE solver at rtol = atol = 1e-9 on errors of ~0.01-0.5 m: 1e-7 m is two orders above it.
        np.testing.assert_allclose(got, _chained(model, traj), rtol=0, atol=1e-7)
        assert np.max(np.abs(got)) > 1e-3  # not trivially zero


def test_predicted_error_after_the_end_settles_at_hover() -> None:
    traj = _ramps(np.tile([3.0, -2.0, 9.81], (6, 1)), 0.2, np.array([1.0, 2.0, 0.0]))
    t = np.concatenate([traj.node_times, traj.duration + np.array([0.5, 5.0, 20.0])])
    e = CF.predicted_error(traj, t)
    assert np.linalg.norm(e[-1]) < 1e-3 * np.max(np.linalg.norm(e, axis=1))  # it decays (stable model)
    assert np.array_equal(e[0], np.zeros(3))


def test_predicted_error_after_the_end_is_the_jump_then_hover() -> None:
    """After the end the reference rests at hover: ė jumps by its last velocity and φ by its last
    acceleration, then the model is linear with constant matrices, so :meth:`step` at hover is exact. Also
    with the trajectory's duration an ulp past its last node (a sum of durations rounds differently from
    the nodes' cumulative sum): the jump must not be missed."""
    traj = _ramps(np.tile([3.0, -2.0, 9.81], (6, 1)), 0.2, np.array([1.0, 2.0, 0.0]))
    x = _chained_state(CF, traj)
    _, v = traj.node_states()
    rest = np.concatenate([x + np.concatenate([np.zeros(3), v[-1], traj.node_thrust[-1] + G]), np.zeros(9)])
    after = np.array([0.05, 0.3, 1.0])
    want = np.array([(CF.step(-G, s) @ rest)[:3] for s in after])
    shifted = dataclasses.replace(traj, segment_durations=np.nextafter(traj.segment_durations, np.inf))
    assert shifted.duration != traj.node_times[-1]
    for tr in (traj, shifted):
        got = CF.predicted_error(tr, traj.node_times[-1] + after)
        # The ODE at rtol = atol = 1e-9 on errors of ~0.1 m: 1e-7 m is two orders above it.
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)
    assert np.min(np.linalg.norm(want, axis=1)) > 1e-2  # the jump moved it


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"kp": (1.0, 2.0)}, "kp"),
        ({"kd": (1.0, -2.0, 3.0)}, r"kd\[1\]"),
        ({"tau_across": 0.0}, "tau_across"),
        ({"tau_along": float("nan")}, "tau_along"),
        ({"drag_error": -0.1}, "drag_error"),
        ({"drag_gain": float("inf")}, "drag_gain"),
        ({"mass": -1.0}, "mass"),
        ({"num_rotors": 4.0}, "num_rotors"),
        ({"num_rotors": True}, "num_rotors"),
        ({"num_rotors": 0}, "num_rotors"),
        ({"k_eta": 0.0}, "k_eta"),
        ({"k_z": -1e-7}, "k_z"),
        ({"rotor_speed_range": (10.0, 5.0)}, "min <= max"),
        ({"rotor_speed_range": (1.0,)}, "rotor_speed_range"),
    ],
)
def test_bad_input(change: dict, message: str) -> None:
    with pytest.raises(InvalidInputError, match=message):
        dataclasses.replace(CF, **change)


def test_bad_times() -> None:
    traj = _ramps(np.tile([0.0, 0.0, 9.81], (3, 1)), 0.2, np.zeros(3))
    for t in ([0.2, 0.1], [-1.0, 0.0], [0.0, float("nan")]):
        with pytest.raises(InvalidInputError, match="times"):
            CF.predicted_error(traj, t)
    with pytest.raises(InvalidInputError, match="h"):
        CF.step([0.0, 0.0, 9.81], -1.0)


def test_predicted_error_of_any_flight() -> None:
    """A plan of the exact method (bang-bang thrust, no nodes): the solver steps through its switches."""
    import tofly

    traj = tofly.plan([[0.0, 0.0, 10.0], [5.0, 0.0, 10.0]], accel_max=14.0, gravity=G)
    t = np.linspace(0.0, traj.duration + 1.0, 50)
    e = CF.predicted_error(traj, t)
    assert e.shape == (50, 3) and np.all(np.isfinite(e))
    # Measured 0.528 m (a 1.36 s bang-bang hop: the thrust reverses at once, which the model lags); the
    # range only rules out a silent zero and a divergence, the values are checked by the tests above.
    assert 0.3 < np.max(np.linalg.norm(e, axis=1)) < 1.0


def test_predicted_error_on_ramps_is_that_of_the_sampled_flight() -> None:
    """On thrust ramps ``predicted_error`` evaluates the reference per ramp in closed form; the same flight
    seen only through its ``sample`` (any ``Flight``) gives the same errors. Both integrate the same
    right-hand side to rounding (measured 1e-15 m on the survey); 1e-10 m allows the ODE solver's step
    choices to differ by that rounding."""
    rng = np.random.default_rng(11)
    nodes = np.column_stack([rng.uniform(-3, 3, (9, 2)), 9.81 + rng.uniform(-3, 3, 9)])
    traj = _ramps(nodes, 0.15, np.array([1.0, -0.5, 0.2]))

    class Sampled:
        duration, gravity, node_times = traj.duration, traj.gravity, traj.node_times

        def sample(self, t: np.ndarray) -> object:
            return traj.sample(t)

    t = np.linspace(0.0, traj.duration + 1.0, 200)
    fast, generic = CF.predicted_error(traj, t), CF.predicted_error(Sampled(), t)
    np.testing.assert_allclose(fast, generic, rtol=0, atol=1e-10)
    assert np.max(np.abs(fast)) > 1e-2
