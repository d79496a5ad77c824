"""tofly.plan under Limits.tracking (issue 16): IPOPT with the model inside, the cone programme's answer.

Small cases (3 waypoints, the Crazyflie's model; seconds): the plan meets every other limit (verified
as every plan), takes longer than the plan without the bound, and its error predicted with its own thrust
at every instant (:meth:`TrackingModel.predicted_error`, not the programme's frozen directions) is within
the bound. The frozen model's mismatch, measured on these cases: the own-thrust peak is 1.005–1.008 of the
bound at 0.3 m and 0.2 m; the check below allows CHECK_RTOL (2 %) as tofly.plan itself does, and
asserts the measured closeness to 1.5 %.

Its durations are checked against the cone programme with the exact propagator (not IPOPT's RK4): the plan
is shorter than the plan within the other limits stretched by one factor until the bound holds (the
start), and no segment alone can be shortened by 1 % with the bound still met (frozen at the plan's own
thrust): a local optimum of the durations, seen coordinate by coordinate.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import tofly
from test_direct_tracking import AMAX, BASE, WP, G
from test_tracking import CF
from tofly import direct
from tofly.direct_plan import PLAN_PIECES as NS
from tofly.tracking import CHECK_ATOL, CHECK_RTOL


@pytest.fixture(scope="module")
def without() -> tofly.Trajectory:
    return tofly.plan(WP, limits=BASE, gravity=G)


@pytest.mark.parametrize("bound", [0.3, 0.2])
def test_the_predicted_error_is_within_the_bound(bound: float, without: tofly.Trajectory) -> None:
    assert CF.largest_error(without) > 0.3  # the bound binds: without it, 0.33 m
    lim = dataclasses.replace(BASE, tracking=CF, max_tracking_error=bound)
    traj = tofly.plan(WP, limits=lim, gravity=G)
    assert traj.limits == lim and traj.method == "direct"
    assert traj.duration > without.duration
    peak = CF.largest_error(traj)
    assert peak <= bound * (1 + CHECK_RTOL) + CHECK_ATOL
    # Measured 1.008 (0.3 m) and 1.005 (0.2 m) of the bound; 1.5 % above it, three quarters of the check's
    # allowance, would mean the frozen model drifted from the flown one.
    assert peak <= 1.015 * bound
    np.testing.assert_allclose(traj.sample(traj.waypoint_times).position, WP, atol=1e-6)
    x = traj.segment_durations
    unit = float(np.mean(x))

    def least(durations: np.ndarray) -> float:
        pieces = np.repeat(durations / NS, NS)
        grid = direct.Grid(pieces, NS * np.arange(1, 3), WP, np.zeros(3), np.zeros(3), np.full(3, np.inf))
        return direct.least_peak(grid, lim, G, unit, frozen=traj.node_thrust).peak

    # The start: the plan within BASE stretched by the least factor (to 1e-4) that meets the bound.
    lo, hi = 1.0, 1.5
    assert least(without.segment_durations * hi) <= 1.0
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if least(without.segment_durations * mid) <= 1.0 else (mid, hi)
    assert traj.duration < lo * without.duration
    for i in range(len(x)):
        shorter = x.copy()
        shorter[i] *= 0.99
        assert least(shorter) > 1.0


def test_with_a_thrust_rate_only() -> None:
    lim = tofly.Limits(accel_max=AMAX, max_thrust_rate=15.0, tracking=CF, max_tracking_error=0.3)
    traj = tofly.plan(WP[:2], limits=lim, gravity=G)
    assert CF.largest_error(traj) <= 0.3 * (1 + CHECK_RTOL) + CHECK_ATOL


def test_limit_violation_checks_the_bound(without: tofly.Trajectory) -> None:
    """tofly.verify.limit_violation predicts the error itself: the plan within BASE alone errs by 0.33 m,
    over a 0.3 m bound; the plan made for the bound meets it."""
    from tofly.verify import limit_violation

    lim = dataclasses.replace(BASE, tracking=CF, max_tracking_error=0.3)
    assert "predicted tracking error" in str(limit_violation(without, lim))
    assert limit_violation(tofly.plan(WP, limits=lim, gravity=G), lim) is None


def test_a_plan_that_fails_the_check_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """With no allowance left (the check's tolerance set below −100 %), every tightened round, IPOPT's own
    thrust and the retry on twice the ramps fail the own-thrust check, and the plan is refused with a
    SolverError rather than returned."""
    from tofly import direct_plan

    monkeypatch.setattr(direct_plan, "CHECK_RTOL", -2.0)
    lim = tofly.Limits(accel_max=AMAX, max_thrust_rate=15.0, tracking=CF, max_tracking_error=0.3)
    with pytest.raises(tofly.SolverError, match="predicted tracking error") as raised:
        tofly.plan(WP[:2], limits=lim, gravity=G)
    assert type(raised.value) is tofly.SolverError


def test_a_swinging_programme_falls_back_on_ipopts_thrust_and_finer_ramps() -> None:
    """benches/fuzz_tracking.py's case 8 (seed 7): a bound 3.6 times under the plain plan's error on ramps of
    0.35 s, where the programme's answer swings between refreezes (0.112 m own-thrust error against the
    programme's 0.082 m). Planned on twice the ramps with IPOPT's own thrust: measured 8.358 s at 1.0072 of
    the bound; checked here within the allowance, through the states and the other limits."""
    wp = np.array([[-3.4976327851865423, -5.492625962167522, 1.757725350228671],
                   [3.8353198513597904, -13.0691924187791, 0.6711687925182845],
                   [0.5418479535468625, -22.245435935383732, 4.500692854759345]])
    lim = tofly.Limits(accel_max=15.81135710339828, max_thrust_rate=9.59723491274228,
                       max_tilt=68.20150442192343, tracking=CF, max_tracking_error=0.08402597998600578)
    v0 = np.array([-0.6080513801040976, 0.6677659276500113, -0.2535523522692376])
    traj = tofly.plan(wp, limits=lim, gravity=G, start_velocity=v0)
    assert CF.largest_error(traj) <= lim.max_tracking_error * (1 + CHECK_RTOL) + CHECK_ATOL
    assert len(traj.piece_durations) == 2 * 2 * NS and "own thrust" in traj.optimizer.init
    np.testing.assert_allclose(traj.sample(traj.waypoint_times).position, wp, atol=1e-6)
    np.testing.assert_allclose(traj.sample(np.array([0.0])).velocity[0], v0, atol=1e-6)


@pytest.mark.parametrize("h", [0.05, 0.1])
def test_the_nlps_ramp_is_the_propagator(h: float) -> None:
    """IPOPT's RK4 ramp (``_error_ramp``, ψ = φ + a_ref) against the exact propagator (``step``, φ form)
    at the same mid thrust, from random states. RK4's error is O((λh)⁵) per step with λ ≈ 1/tau_along ≈
    9 1/s: measured 4.3e-5 (h = 0.05 s, a step of 0.025 s in each half) and 7.9e-4 (h = 0.1 s); the bounds
    allow about 5×, far below the state's ~0.1-1 (m, m/s, m/s²)."""
    from tofly.direct_plan import _error_ramp

    ramp = _error_ramp(CF, G, 2)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(20):
        u0 = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(5, 15)])
        u1 = u0 + 2 * rng.normal(size=3)
        v0 = 3 * rng.normal(size=3)
        e0, de0, phi0 = 0.1 * rng.normal(size=3), 0.3 * rng.normal(size=3), rng.normal(size=3)
        full = np.concatenate([e0, de0, phi0, v0, u0 + G, (u1 - u0) / h])
        um = (u0 + u1) / 2
        y0 = np.concatenate([e0, de0, phi0 + u0 + G])
        mid, end = (np.asarray(z).ravel() for z in ramp(y0, u0, u1, v0, h))
        pairs = ((mid, CF.step(um, h / 2) @ full, um + G), (end, CF.step(um, h) @ full, u1 + G))
        for got, x, a in pairs:
            want = np.concatenate([x[:6], x[6:9] + a])
            worst = max(worst, float(np.max(np.abs(got - want))))
    assert worst <= {0.05: 2e-4, 0.1: 4e-3}[h]
    assert worst > 0.0  # RK4, not the propagator itself


def test_a_bound_that_does_not_bind_changes_nothing(without: tofly.Trajectory) -> None:
    """A bound above the plan's own predicted error (0.33 m within BASE): the plan within the other limits
    is returned as it is, with its own converged report, and the tracked limits."""
    lim = dataclasses.replace(BASE, tracking=CF, max_tracking_error=0.5)
    traj = tofly.plan(WP, limits=lim, gravity=G)
    np.testing.assert_array_equal(traj.segment_durations, without.segment_durations)
    assert traj.limits == lim and traj.optimizer is not None and traj.optimizer.converged
    assert CF.largest_error(traj) <= 0.5
