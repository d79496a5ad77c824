"""Property tests of ``tofly.steer(..., limits=...)``: a verified result or a typed error, never a silent
wrong answer.

Random moves (rest or flying starts and ends, goals from centimetres to a hundred metres, any gravity
direction) with random subsets of the limits. Every returned trajectory is checked here, without the
direct method's own argument (the Bézier hull): every limit on 4,001 samples, the goal reached by
SciPy's DOP853 integration of the sampled thrust, the time at least the certificate's lower bound, and
the proof below the time. Failures allowed: ``tofly.ToflyError`` only (an infeasible boundary
velocity, a solver failure), and no other exception.
"""

from __future__ import annotations

import math

import numpy as np
import tofly
from hypothesis import given, settings
from hypothesis import strategies as st
from reference import integrate_thrust

#: Relative slack of the verifier (tofly.verify.LIMIT_RTOL) on every limit; the dense samples are
#: exact evaluations of the returned trajectory, so nothing larger is needed.
RTOL = 1e-7


@st.composite
def problems(draw: st.DrawFn) -> tuple:
    scale = draw(st.sampled_from([0.05, 1.0, 10.0, 100.0]))
    r1 = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))) * scale
    speed = draw(st.sampled_from([0.0, 0.5, 3.0]))
    v0 = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))) * speed
    v1 = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))) * speed / 2
    tilt = draw(st.sampled_from([0.0, 0.3]))  # gravity off the z axis by this much (rad)
    g = 9.81 * np.array([math.sin(tilt), 0.0, -math.cos(tilt)])
    a = draw(st.sampled_from([12.0, 20.0, 35.0]))
    kw = {}
    if draw(st.booleans()):
        kw["max_speed"] = draw(st.sampled_from([2.0, 6.0, 30.0]))
    if draw(st.booleans()):
        kw["max_climb"] = draw(st.sampled_from([1.0, 4.0]))
    if draw(st.booleans()):
        kw["max_descent"] = draw(st.sampled_from([1.0, 4.0]))
    if draw(st.booleans()):
        kw["max_tilt"] = draw(st.sampled_from([30.0, 60.0, 90.0]))
    if draw(st.booleans()):
        kw["max_thrust_rate"] = draw(st.sampled_from([20.0, 200.0]))
        kw["hover_ends"] = draw(st.booleans())
    return np.zeros(3), v0, r1, v1, g, tofly.Limits(accel_max=a, **kw)


def _check(traj: tofly.Trajectory, r1: np.ndarray, v1: np.ndarray, g: np.ndarray, lim: tofly.Limits) -> None:
    s = traj.sample(np.linspace(0.0, traj.duration, 4001))
    up = -g / np.linalg.norm(g)
    u, v = s.thrust, s.velocity
    un = np.linalg.norm(u, axis=1)
    assert np.max(un) <= lim.accel_max * (1 + RTOL)
    vz = v @ up
    for bound, value in (
        (lim.max_speed, np.linalg.norm(v, axis=1)),
        (lim.max_climb, vz),
        (lim.max_descent, -vz),
    ):
        if bound is not None:
            # Exact trajectories are checked against a Lipschitz margin by the library; on samples
            # their maxima sit below the bound by at least nothing at all.
            assert np.max(value) <= bound * (1 + RTOL)
    if lim.max_tilt is not None:
        cos_t = math.cos(math.radians(lim.max_tilt))
        assert np.min(u @ up - un * (cos_t - RTOL)) >= -RTOL * lim.accel_max * (1 + 1e-9)
    if lim.hover_ends and traj.duration > 0:
        assert np.allclose(u[[0, -1]], -g, atol=1e-6 * lim.accel_max)
    if isinstance(traj, tofly.RampThrustTrajectory) and lim.max_thrust_rate is not None:
        assert np.max(np.linalg.norm(traj.piece_jerk, axis=1)) <= lim.max_thrust_rate * (1 + RTOL)
    cert = traj.certificate
    assert cert.lower_bound <= traj.duration * (1 + 1e-12)
    if cert.infeasible_at is not None:
        assert cert.infeasible_at < traj.duration
    if traj.duration > 0:
        breaks = traj.node_times if isinstance(traj, tofly.RampThrustTrajectory) else ()
        start = traj.sample(0.0)
        r, vel = integrate_thrust(
            lambda t: traj.sample(min(t, traj.duration)).thrust[0],
            start.position[0],
            start.velocity[0],
            g,
            traj.duration,
            breakpoints=breaks,
        )
        length = float(np.linalg.norm(r1)) + 1.0
        # DOP853 at rtol 1e-12 with the kinks as breakpoints: far below 1e-6 of the move.
        assert np.linalg.norm(r - r1) <= 1e-6 * length
        assert np.linalg.norm(vel - v1) <= 1e-6 * (np.linalg.norm(v1) + lim.accel_max * traj.duration)


@settings(max_examples=25, deadline=None)
@given(problems())
def test_limited_steer_is_verified_or_a_tofly_error(problem: tuple) -> None:
    r0, v0, r1, v1, g, lim = problem
    try:
        traj = tofly.steer(r0, v0, r1, v1, limits=lim, gravity=g)
    except tofly.ToflyError:
        return
    _check(traj, r1, v1, g, lim)
