"""``tofly.sim.RotorpyTrajectory`` (issue 16, part 4): tofly's trajectories in rotorpy's trajectory protocol.

The adapter's outputs are checked against the trajectory's own samples (``traj.sample``), never against
``tofly.flat``'s formulas:

- position, velocity and acceleration are the samples themselves (the same samplers): equal to 1e-12 of
  their scale, at the simulator's grid (the cache) and between its points (a direct evaluation);
- jerk and snap against central differences of the sampled acceleration, with tolerances that bound the
  truncation and rounding errors of each kind of trajectory (each test says how);
- the hold after the end, the start before it, the yaw series, and rotorpy's own minimum-snap class on a
  case where both apply.
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
import tofly
from tofly import InvalidInputError
from tofly.flat import flat_outputs
from tofly.io import read_trajectory_json, write_trajectory_json
from tofly.minsnap import minimum_snap
from tofly.sim import RotorpyTrajectory
from tofly.sim.adapter import FD_STEP

EPS = float(np.finfo(float).eps)
G = np.array([0.0, 0.0, -9.81])
#: 60 % of a Crazyflie's thrust (19.17 m/s²), the regime of tofly.sim's measurements.
A = 11.5
KW = {"accel_max": A, "gravity": tuple(G)}
WP = np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.5], [2.0, 2.0, 1.0]])
#: Position, velocity and acceleration are the trajectory's own samples (the adapter calls the same
#: samplers): equal but for rounding, far below 1e-12 of their scale.
SAME_RTOL = 1e-12
KEYS = (("x", "position"), ("x_dot", "velocity"), ("x_ddot", "acceleration"))


@pytest.fixture(scope="module")
def trajs(tmp_path_factory) -> dict[str, object]:
    out: dict[str, object] = {
        "segment": tofly.steer((0, 0, 1), (0, 0, 0), (2, 1, 1.5), (0, 0, 0), **KW),
        "flying": tofly.steer((0, 0, 1), (3, 0, 0), (0, 3, 1), (1, 0, 0), **KW),
        "optimal": tofly.plan(WP, **KW),
        "nlp": tofly.plan(WP, method="nlp", **KW),
        "minsnap": minimum_snap(WP, [1.8, 1.8], gravity=G),
        "ramp": tofly.steer((0, 0, 0), (0, 0, 0), (4, 0, 3), (0, 0, 0), gravity=tuple(G),
                            limits=tofly.Limits(accel_max=A, max_thrust_rate=20.0, hover_ends=True)),
    }
    path = tmp_path_factory.mktemp("json") / "trajectory.json"
    opt = out["optimal"]
    t = np.append(np.arange(0.0, opt.duration, 0.01), opt.duration)
    write_trajectory_json(path, opt.sample(t), flight=opt)
    out["sampled"] = read_trajectory_json(path)
    return out


def scale(x: np.ndarray) -> float:
    return max(float(np.max(np.abs(x))), 1.0)


@pytest.mark.parametrize("name", ["segment", "flying", "optimal", "nlp", "minsnap", "ramp", "sampled"])
def test_kinematics_are_the_samples_on_and_off_the_grid(trajs, name):
    traj = trajs[name]
    ad = RotorpyTrajectory(traj, rate_hz=100.0)
    on = ad.grid  # k / 100 and the end: the cached rows
    off = np.linspace(0.0, traj.duration, 53)[1:-1] + 1.234e-3  # between grid points: evaluated afresh
    off = off[off < traj.duration]
    for t in (on, off):
        s = traj.sample(t)
        rows = [ad.update(x) for x in t]
        for key, attr in KEYS:
            got = np.array([r[key] for r in rows])
            ref = getattr(s, attr)
            assert np.max(np.abs(got - ref)) <= SAME_RTOL * scale(ref), (name, key)
        for r in rows:
            assert set(r) == {"x", "x_dot", "x_ddot", "x_dddot", "x_ddddot", "yaw", "yaw_dot", "yaw_ddot"}
            assert all(np.shape(r[k]) == (3,) for k, _ in KEYS) and isinstance(r["yaw"], float)
    # The vectorised flat() is update() row by row, also for unsorted times.
    t = np.concatenate([off[::-1], on[:5]])
    f = ad.flat(t)
    for i, x in enumerate(t):
        u = ad.update(x)
        for key in ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot"):
            assert np.max(np.abs(f[key][i] - u[key])) <= SAME_RTOL * scale(f[key]), (name, key, x)


# --------------------------------------------------------------------------------------------------
# Jerk and snap against finite differences of the sampled acceleration


def cauchy(k: int, rho: float) -> float:
    """Bound on ‖a⁽ᵏ⁾‖ on an exact segment at distance ρ = ‖q‖/‖p‖ (s) from the thrust direction's complex
    singularity: the thrust ``A q/‖q‖`` with ``q`` linear has modulus ≤ 3√3 A on the circle of radius ρ/2
    (``|q_i| ≤ 1.5 ‖p‖ρ``, ``|q·q| ≥ ‖p‖²ρ²/4``), so Cauchy's estimate gives ``A 3√3 k! (2/ρ)ᵏ`` (the
    derivation of tests/planner/test_flat.py)."""
    return A * 3 * math.sqrt(3) * math.factorial(k) * (2 / rho) ** k


@pytest.mark.parametrize("name", ["segment", "flying", "optimal"])
def test_exact_jerk_and_snap_against_finite_differences(trajs, name):
    """Central differences with step h have truncation error ``h²/6 M₃`` (jerk) and ``h²/12 M₄`` (snap),
    ``M_k`` the Cauchy bound with ρ − h over the stencil; the sampled acceleration is trusted to
    ``ε_a = 8 ε (A (1 + κ) + ‖g‖)`` (κ the rounding amplification of ``q(0) − p t``), which adds
    ``√3 ε_a / h`` and ``4√3 ε_a / h²``. Each h minimises its bound. Times within 1e-3 of the costate
    scale of ‖q‖ = 0 (a bang-bang switch, where the rate is in effect a jump) are skipped."""
    traj = trajs[name]
    ad = RotorpyTrajectory(traj)
    segs = [traj] if isinstance(traj, tofly.Segment) else list(traj.segments)
    starts = [0.0] if isinstance(traj, tofly.Segment) else list(traj.waypoint_times)
    checked = 0
    for seg, t0 in zip(segs, starts, strict=False):
        p, q0 = seg.costates(0.0)
        pn = float(np.linalg.norm(p))
        for tau in np.linspace(0.05, 0.95, 11) * seg.duration:
            q = seg.costates(tau)[1][0]
            if np.linalg.norm(q) < 1e-3 * (np.linalg.norm(q0) + pn * seg.duration):
                continue
            rho = float(np.linalg.norm(q)) / pn
            kappa = (np.linalg.norm(q0) + pn * tau) / np.linalg.norm(q)
            ea = 8 * EPS * (A * (1 + kappa) + 9.81)
            out = ad.update(t0 + tau)
            h = (3 * ea / cauchy(3, rho)) ** (1 / 3)
            assert h < rho / 4 and h < tau < seg.duration - h
            a = seg.sample([tau - h, tau + h]).acceleration
            tol = h * h / 6 * cauchy(3, rho - h) + math.sqrt(3) * ea / h
            assert np.linalg.norm((a[1] - a[0]) / (2 * h) - out["x_dddot"]) <= tol, (name, t0 + tau)
            h = (48 * ea / cauchy(4, rho)) ** 0.25
            a = seg.sample([tau - h, tau, tau + h]).acceleration
            tol = h * h / 12 * cauchy(4, rho - h) + 4 * math.sqrt(3) * ea / h**2
            assert np.linalg.norm((a[2] - 2 * a[1] + a[0]) / h**2 - out["x_ddddot"]) <= tol, (name, t0 + tau)
            checked += 1
    assert checked >= 9


def test_minsnap_jerk_and_snap_against_finite_differences(trajs):
    """The acceleration of a degree-7 piece is a quintic, so the Taylor series of the differences ends:
    the central first difference errs by exactly ``h²/6 a⁽³⁾(t) + h⁴/120 a⁽⁵⁾(t)`` and the second by
    ``h²/12 a⁽⁴⁾(t)`` (``a⁽ᵏ⁾`` the polynomial's derivative of order k + 2; bounded here by its largest
    value on a fine grid, times 1.01), plus rounding ``√3 ε_a / h`` and ``4√3 ε_a / h²``. The sampled
    acceleration ``Σ k(k−1) c_k τ^(k−2) / T²`` is trusted to ``ε_a = 8 ε Σ |k(k−1) c_k| / T²`` (its terms'
    sizes, since they cancel), the largest over the pieces. Each h balances its two terms."""
    traj = trajs["minsnap"]
    ad = RotorpyTrajectory(traj)
    grid = np.linspace(0.0, traj.duration, 4001)
    d5, d6, d7 = (1.01 * float(np.max(np.linalg.norm(traj.evaluate(grid, k), axis=1))) for k in (5, 6, 7))
    k = np.arange(traj.coefficients.shape[1])
    terms = np.abs(k * (k - 1.0))[None, :, None] * np.abs(traj.coefficients)
    ea = 8 * EPS * float(np.max(np.linalg.norm(terms.sum(axis=1), axis=1) / traj.segment_durations**2))
    h3 = (3 * ea / d5) ** (1 / 3)
    h4 = (48 * ea / d6) ** 0.25
    knots = traj.waypoint_times
    for t in np.linspace(0.03, traj.duration - 0.03, 29):
        if np.min(np.abs(knots - t)) < 2 * max(h3, h4):  # keep the stencils inside one piece
            continue
        out = ad.update(t)
        a = traj.sample([t - h3, t + h3]).acceleration
        tol = h3 * h3 / 6 * d5 + h3**4 / 120 * d7 + math.sqrt(3) * ea / h3
        assert np.linalg.norm((a[1] - a[0]) / (2 * h3) - out["x_dddot"]) <= tol
        a = traj.sample([t - h4, t, t + h4]).acceleration
        tol = h4 * h4 / 12 * d6 + 4 * math.sqrt(3) * ea / h4**2
        assert np.linalg.norm((a[2] - 2 * a[1] + a[0]) / h4**2 - out["x_ddddot"]) <= tol


@pytest.mark.parametrize("name", ["ramp", "sampled"])
def test_piecewise_linear_acceleration(trajs, name):
    """The direct method's thrust, and the acceleration a trajectory.json reads back with, are linear between
    nodes (samples): inside a piece the central difference is the slope but for rounding ``√3 ε_a / h`` and
    the second difference is zero but for ``4√3 ε_a / h²``. The ramp's jerk is its own ``piece_jerk`` (no
    difference at all); the sampled file's comes from differences of step FD_STEP, exact inside a piece."""
    traj = trajs[name]
    ad = RotorpyTrajectory(traj)
    nodes = traj.node_times if name == "ramp" else traj.times
    ea = 8 * EPS * float(np.max(np.linalg.norm(traj.sample(nodes).acceleration, axis=1)))
    mids = (nodes[:-1] + nodes[1:]) / 2
    widths = np.diff(nodes)
    keep = widths > 4 * FD_STEP
    assert keep.sum() >= 50
    h = FD_STEP / 4
    for t in mids[keep][:: max(1, keep.sum() // 60)]:
        a = traj.sample([t - h, t, t + h]).acceleration
        out = ad.update(t)
        slope = (a[2] - a[0]) / (2 * h)
        # The adapter's own step is FD_STEP (sampled) or none (ramp); the reference's is h: both rounding.
        assert np.linalg.norm(slope - out["x_dddot"]) <= math.sqrt(3) * ea * (1 / h + 1 / FD_STEP)
        assert np.linalg.norm(out["x_ddddot"]) <= 4 * math.sqrt(3) * ea / FD_STEP**2
    if name == "ramp":  # the constant jerk of every ramp, exactly
        for j in range(0, len(traj.piece_durations), 7):
            t = float(mids[j])
            assert np.array_equal(ad.update(t)["x_dddot"], traj.piece_jerk[j])


# --------------------------------------------------------------------------------------------------
# Outside the flight, yaw, and bad input


@pytest.mark.parametrize("name", ["segment", "flying", "minsnap", "sampled"])
def test_the_final_state_is_held(trajs, name):
    traj = trajs[name]
    ad = RotorpyTrajectory(traj)
    T = traj.duration
    end = traj.sample([T])
    for dt in (0.005, 0.37, 10.0):
        out = ad.update(T + dt)
        # x_T + v_T dt: one multiply-add, exact to rounding of the position's size.
        assert np.allclose(out["x"], end.position[0] + dt * end.velocity[0], rtol=0, atol=1e-12 * (1 + dt))
        assert np.array_equal(out["x_dot"], end.velocity[0])
        for key in ("x_ddot", "x_dddot", "x_ddddot"):
            assert np.array_equal(out[key], np.zeros(3))
        assert out["yaw_dot"] == 0.0 and out["yaw"] == ad.update(T)["yaw"]
    assert np.array_equal(ad.update(math.inf)["x"], end.position[0])  # rotorpy's traj_end_exit asks for it
    before = ad.update(-0.5)
    assert np.array_equal(before["x"], traj.sample([0.0]).position[0])
    assert np.array_equal(before["x_ddot"], traj.sample([0.0]).acceleration[0])


def test_zero_duration_is_a_hold():
    hold = tofly.steer((1, 2, 3), (0, 0, 0), (1, 2, 3), (0, 0, 0), **KW)
    assert hold.duration == 0.0
    for t in (0.0, 0.5):
        out = RotorpyTrajectory(hold).update(t)
        assert np.array_equal(out["x"], [1.0, 2.0, 3.0]) and not np.any(out["x_ddot"])


def test_yaw_series_is_the_policys_on_the_grid_and_linear_between(trajs):
    traj = trajs["optimal"]
    ad = RotorpyTrajectory(traj, yaw="velocity", rate_hz=50.0)
    f = flat_outputs(traj, ad.grid, yaw="velocity")
    got = np.array([ad.update(t)["yaw"] for t in ad.grid])
    assert np.array_equal(got, f.yaw) and np.ptp(got) > 1.0  # it turns: the check is not of a constant
    rate = np.array([ad.update(t)["yaw_dot"] for t in ad.grid])
    assert np.array_equal(rate, f.yaw_rate)
    k = 17
    mid = (ad.grid[k] + ad.grid[k + 1]) / 2
    assert ad.update(mid)["yaw"] == pytest.approx((f.yaw[k] + f.yaw[k + 1]) / 2, abs=1e-12)
    fixed = RotorpyTrajectory(traj, yaw=0.3)
    assert {fixed.update(t)["yaw"] for t in (0.0, 0.123, traj.duration, traj.duration + 1)} == {0.3}


def test_gravity_must_be_rotorpys():
    RotorpyTrajectory(tofly.steer((0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0, 0), accel_max=10.5,
                                  gravity=(0, 0, -9.8)))  # the paper's: 0.1 % off, accepted
    for g in ((0, 0, -3.71), (0, -9.81, 0), (0.5, 0, -9.8)):
        seg = tofly.steer((0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0, 0), accel_max=15.0, gravity=g)
        with pytest.raises(InvalidInputError, match="gravity"):
            RotorpyTrajectory(seg)


def test_bad_input(trajs):
    with pytest.raises(InvalidInputError):
        RotorpyTrajectory(np.zeros((3, 3)))
    with pytest.raises(InvalidInputError, match="fixed yaw"):
        RotorpyTrajectory(trajs["sampled"], yaw="velocity")
    with pytest.raises(InvalidInputError):
        RotorpyTrajectory(trajs["segment"], rate_hz=0.0)
    with pytest.raises(InvalidInputError):
        RotorpyTrajectory(trajs["segment"], yaw="north")
    with pytest.raises(InvalidInputError):
        RotorpyTrajectory(trajs["segment"]).flat([0.1, float("nan")])


# --------------------------------------------------------------------------------------------------
# rotorpy's own minimum-snap trajectory


@pytest.mark.skipif(importlib.util.find_spec("rotorpy") is None, reason="rotorpy is the extra tofly[sim]")
def test_against_rotorpys_minsnap():
    """rotorpy's ``MinSnap`` solves the same problem as ``tofly.minsnap.minimum_snap`` when its midpoint
    speed bound (v_max) is inactive: degree 7, waypoints passed, rest (v, a, jerk zero) at both ends,
    continuity through snap (tofly's C⁶ solution has it), segment times distance / v_avg. cvxopt stops at a
    relative gap of 1e-6 with those inequalities far from active, and agrees with tofly's KKT solve to
    ~1e-12 of each output's scale here (measured); 1e-8 leaves four orders of headroom, while a wrong time
    scaling or boundary condition is off by ~1e-1."""
    from rotorpy.trajectories.minsnap import MinSnap

    pts = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.2], [1.0, 1.0, 1.5], [0.0, 1.5, 1.0]])
    theirs = MinSnap(pts, v_avg=1.0, v_max=100.0, verbose=False)
    ours = RotorpyTrajectory(minimum_snap(pts, theirs.delta_t, gravity=G))
    t = np.linspace(0.0, float(theirs.t_keyframes[-1]), 157)
    mine = ours.flat(t)
    for key in ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot"):
        ref = np.array([theirs.update(x)[key] for x in t])
        assert np.max(np.abs(mine[key] - ref)) <= 1e-8 * scale(ref), key


@pytest.mark.skipif(importlib.util.find_spec("rotorpy") is None, reason="rotorpy is the extra tofly[sim]")
def test_rotorpys_se3_wants_tofly_flats_attitude(trajs):
    """On the reference (no error), rotorpy's SE3 controller builds its desired attitude from the adapter's
    acceleration and yaw as Mellinger and Kumar do; that is tofly.flat's ``attitude="mellinger"`` in the
    same frame (z up, yaw about z from x). Both are orthonormal frames from the same two vectors, so they
    agree to rounding: 1e-12 on the quaternion (up to its sign)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params

    traj = trajs["optimal"]
    ad = RotorpyTrajectory(traj, yaw="velocity")
    ctrl = SE3Control(quad_params)
    t = np.linspace(0.0, traj.duration, 41)
    f = flat_outputs(traj, ad.grid, yaw="velocity", attitude="mellinger")
    for x in t:
        k = int(np.argmin(np.abs(ad.grid - x)))
        out = ad.update(ad.grid[k])
        state = {"x": out["x"], "v": out["x_dot"], "q": f.attitude[k], "w": f.body_rates[k]}
        q = ctrl.update(ad.grid[k], state, out)["cmd_q"]
        assert min(np.max(np.abs(q - f.attitude[k])), np.max(np.abs(q + f.attitude[k]))) <= 1e-12
