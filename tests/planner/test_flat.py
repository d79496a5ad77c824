"""Flat outputs and the feasibility report (:mod:`tofly.flat`, issue 16 parts 1 and 2).

Every check is against a computation that does not use tofly.flat's formulas: finite differences of
the sampled acceleration (jerk, snap) and of the attitude (body rates), the closed form of a vertical
rest-to-rest climb, the NLP's own piece thrusts, and dense independent samples.

Finite-difference tolerances (exact segments). On a segment the thrust direction is
``f(t) = q(t)/‖q(t)‖`` with ``q`` linear, analytic except where ``q(z)·q(z) = 0``: at the complex times
``t* ± i d/‖p‖``, at distance ``ρ(t) = ‖q(t)‖/‖p‖`` from ``t``. On the circle of radius ``ρ/2`` each
component of ``f`` has modulus ≤ 3 (``|q_i| ≤ 1.5 ‖p‖ρ``, ``|q·q| ≥ ‖p‖²ρ²/4``), so Cauchy's estimate
gives ``‖a⁽ᵏ⁾‖ = A ‖f⁽ᵏ⁾‖ ≤ A 3√3 k! (2/ρ)ᵏ``, taken with ``ρ − h`` over the stencil. The sampled
acceleration is trusted to ``ε_a = 8 ε (A (1 + κ) + ‖g‖)`` per component, ``κ = (‖q(0)‖ + ‖p‖ t)/‖q(t)‖``
the amplification of rounding in ``q(0) − p t`` (an error model of the Rust sampler, not a bound).

- jerk by ``(a(t+h) − a(t−h))/2h``: error ≤ ``h²/6 M₃ + √3 ε_a/h``, smallest at ``h³ = 3 ε_a/M₃``;
- snap by ``(a(t+h) − 2a(t) + a(t−h))/h²``: error ≤ ``h²/12 M₄ + 4√3 ε_a/h²``, at ``h⁴ = 48 ε_a/M₄``.

The measured errors are 20-100 times below these tolerances (the Cauchy bound is loose by about that
much); a wrong sign or factor in the formulas is off by the size of the jerk or snap itself.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import tofly
from cases import PAPER
from scipy.spatial.transform import Rotation
from tofly.flat import (
    JUMP_RTOL,
    FeasibilityReport,
    FlatOutputs,
    YawPolicy,
    feasibility,
    flat_outputs,
)
from tofly.minsnap import fit_to_thrust, minimum_snap

EPS = float(np.finfo(float).eps)
A = float(PAPER["accel_max"])
G = np.array(PAPER["gravity"], float)


def random_steers(n: int = 6, seed: int = 3) -> list[tofly.Segment]:
    rng = np.random.default_rng(seed)
    return [
        tofly.steer(*(rng.normal(0, s, 3) for s in (5, 2, 5, 2)), **PAPER)
        for _ in range(n)
    ]


@pytest.fixture(scope="module")
def steers() -> list[tofly.Segment]:
    return random_steers()


@pytest.fixture(scope="module")
def plans(survey_5x4: np.ndarray) -> dict[str, tofly.Flight]:
    out: dict[str, tofly.Flight] = {
        m: tofly.plan(survey_5x4, method=m, **PAPER) for m in ("optimal", "pmp", "nlp")
    }
    # Min-snap on the optimal plan's segment times, scaled to touch the thrust bound (min_snap_plan's
    # time allocation takes 10 s; the flat outputs do not care how the times were chosen).
    times = out["optimal"].segment_durations
    out["minsnap"] = fit_to_thrust(minimum_snap(survey_5x4, times, gravity=G), A, G)
    return out


def exact_points(traj: object) -> list[tuple[float, tofly.Segment, float]]:
    """(global time, segment, local time) at 9 interior points of every segment, away from the ends and
    from ‖q‖ ≈ 0 (‖q‖ ≥ 1e-3 of the segment's costate scale)."""
    if isinstance(traj, tofly.Segment):
        segs, starts = [traj], [0.0]
    else:
        segs, starts = list(traj.segments), list(traj.waypoint_times)
    out = []
    for seg, t0 in zip(segs, starts, strict=False):
        p, q0 = seg.costates(0.0)
        scale = np.linalg.norm(q0) + np.linalg.norm(p) * seg.duration
        for tau in np.linspace(0.05, 0.95, 9) * seg.duration:
            if np.linalg.norm(seg.costates(tau)[1]) >= 1e-3 * scale:
                out.append((t0 + tau, seg, tau))
    return out


def costate_scales(seg: tofly.Segment, tau: float) -> tuple[float, float]:
    """ρ = ‖q‖/‖p‖ (s, the distance to the complex singularity) and κ (rounding amplification)."""
    p, q0 = seg.costates(0.0)
    q = seg.costates(tau)[1][0]
    pn = np.linalg.norm(p)
    return np.linalg.norm(q) / pn, (np.linalg.norm(q0) + pn * tau) / np.linalg.norm(q)


def cauchy(k: int, rho: float) -> float:
    """Bound on ‖a⁽ᵏ⁾‖ at distance ρ from the singularity."""
    return A * 3 * math.sqrt(3) * math.factorial(k) * (2 / rho) ** k


def trajectories(steers: list[tofly.Segment], plans: dict[str, tofly.Flight]) -> list[tuple[str, object]]:
    return [(f"steer{i}", s) for i, s in enumerate(steers[:3])] + [("optimal", plans["optimal"])]


# --------------------------------------------------------------------------------------------------
# Jerk and snap of exact segments


def test_exact_jerk_against_finite_differences_of_the_acceleration(steers, plans):
    checked = 0
    for name, traj in trajectories(steers, plans) + [("pmp", plans["pmp"])]:
        for t, seg, tau in exact_points(traj):
            rho, kappa = costate_scales(seg, tau)
            ea = 8 * EPS * (A * (1 + kappa) + np.linalg.norm(G))
            h = (3 * ea / cauchy(3, rho)) ** (1 / 3)
            assert h < rho / 4 and h < tau < seg.duration - h
            tol = h * h / 6 * cauchy(3, rho - h) + math.sqrt(3) * ea / h
            a = seg.sample([tau - h, tau + h]).acceleration
            jerk = flat_outputs(traj, [t]).jerk[0]
            err = np.linalg.norm((a[1] - a[0]) / (2 * h) - jerk)
            assert err <= tol, (name, t, err, tol, np.linalg.norm(jerk))
            checked += 1
    assert checked > 150


def test_exact_snap_against_second_differences_of_the_acceleration(steers, plans):
    checked = 0
    for name, traj in trajectories(steers, plans) + [("pmp", plans["pmp"])]:
        for t, seg, tau in exact_points(traj):
            rho, kappa = costate_scales(seg, tau)
            ea = 8 * EPS * (A * (1 + kappa) + np.linalg.norm(G))
            h = (48 * ea / cauchy(4, rho)) ** 0.25
            assert h < rho / 4 and h < tau < seg.duration - h
            tol = h * h / 12 * cauchy(4, rho - h) + 4 * math.sqrt(3) * ea / h**2
            a = seg.sample([tau - h, tau, tau + h]).acceleration
            snap = flat_outputs(traj, [t]).snap[0]
            err = np.linalg.norm((a[2] - 2 * a[1] + a[0]) / h**2 - snap)
            assert err <= tol, (name, t, err, tol, np.linalg.norm(snap))
            checked += 1
    assert checked > 150


def test_exact_jerk_is_perpendicular_to_the_thrust_and_snap_keeps_the_norm(steers):
    # ‖u‖ = A is constant on a segment: u·u̇ = 0 and u·ü = −‖u̇‖² (to rounding).
    for seg in steers:
        f = flat_outputs(seg, np.linspace(0, seg.duration, 101))
        scale = A * np.abs(f.jerk).max()
        np.testing.assert_allclose(np.sum(f.thrust * f.jerk, axis=1), 0, atol=1e-12 * scale)
        lhs = np.sum(f.thrust * f.snap, axis=1)
        np.testing.assert_allclose(lhs, -np.sum(f.jerk**2, axis=1), rtol=1e-10, atol=1e-12)


# --------------------------------------------------------------------------------------------------
# Attitude


def horizontal_basis(up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ref = np.array([1.0, 0, 0]) if abs(up[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = ref - (ref @ up) * up
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1)


def wrapped(x: np.ndarray) -> np.ndarray:
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def check_attitude(f: FlatOutputs, convention: str) -> None:
    ok = ~f.free_fall
    assert ok.any()
    np.testing.assert_allclose(np.linalg.norm(f.attitude[ok], axis=1), 1.0, rtol=0, atol=1e-15)
    rot = Rotation.from_quat(f.attitude[ok])
    b = f.thrust[ok] / np.linalg.norm(f.thrust[ok], axis=1)[:, None]
    np.testing.assert_allclose(rot.apply([0, 0, 1.0]), b, rtol=0, atol=1e-12)
    e1, e2 = horizontal_basis(f.up)
    xb, yb = rot.apply([1.0, 0, 0]), rot.apply([0, 1.0, 0])
    psi = f.yaw[ok]
    if convention == "zyx":
        heading = np.arctan2(xb @ e2, xb @ e1)
        above = b @ f.up > 1e-6
        below = b @ f.up < -1e-6
        assert np.all(np.abs(wrapped(heading[above] - psi[above])) <= 1e-12)
        assert np.all(np.abs(wrapped(heading[below] - psi[below] - np.pi)) <= 1e-12)
    else:
        xc = np.cos(psi)[:, None] * e1 + np.sin(psi)[:, None] * e2
        np.testing.assert_allclose(np.sum(yb * xc, axis=1), 0, atol=1e-12)  # y_b ⊥ x_c
        assert np.all(np.sum(xb * xc, axis=1) > 0)
    # No sign flips between consecutive quaternions.
    assert np.all(np.sum(f.attitude[ok][1:] * f.attitude[ok][:-1], axis=1) >= 0)


@pytest.mark.parametrize("convention", ["zyx", "mellinger"])
@pytest.mark.parametrize("name", ["optimal", "pmp", "nlp", "minsnap"])
def test_attitude_has_body_z_along_the_thrust_and_heading_the_yaw(plans, name, convention):
    traj = plans[name]
    t = np.linspace(0, traj.duration, 2001)
    for yaw in (0.4, "velocity", np.array([20.0, 12.0, 0.0])):
        check_attitude(flat_outputs(traj, t, yaw=yaw, attitude=convention), convention)


def test_attitude_on_random_steers_and_the_zyx_euler_yaw(steers):
    for seg in steers:
        t = np.linspace(0, seg.duration, 301)
        f = flat_outputs(seg, t, yaw=lambda s: 0.5 * s - 1.0)
        check_attitude(f, "zyx")
        check_attitude(flat_outputs(seg, t, yaw=-2.0, attitude="mellinger"), "mellinger")
        # With gravity along −z, the yaw is the ZYX Euler yaw while the thrust points up.
        up = f.thrust[:, 2] > 1e-6
        euler = Rotation.from_quat(f.attitude[up]).as_euler("ZYX")[:, 0]
        assert np.all(np.abs(wrapped(euler - f.yaw[up])) <= 1e-12)


# --------------------------------------------------------------------------------------------------
# Body rates against the attitude's derivative


def body_rate_errors(traj: object, times: np.ndarray, yaw: object, convention: str,
                     segment_rho: bool) -> float:
    """Largest error / tolerance of the body rates against R(t)ᵀ log(R(t+h) R(t−h)ᵀ)/2h.

    The rates vary on the time scale 1/λ, λ = max(1 rad/s, ‖ω‖, ‖ḃ‖, ‖a‖/‖v‖, and 1/ρ on exact
    segments). The central formula's truncation is O(h² λ³) and the rounding of the quaternions O(ε/h);
    with h = ε^(1/3)/λ the tolerance 100 (h² λ³ + ε/h) ≈ 7e-9 λ allows a constant of 100 in both.
    """
    t = np.asarray(times, float)
    f0 = flat_outputs(traj, t, yaw=yaw, attitude=convention)
    lam = np.maximum.reduce([
        np.ones(t.size), np.linalg.norm(f0.body_rates, axis=1),
        np.linalg.norm(f0.jerk, axis=1) / f0.collective_thrust,
        np.linalg.norm(f0.acceleration, axis=1) / np.linalg.norm(f0.velocity, axis=1),
    ])
    if segment_rho:
        for j, x in enumerate(t):
            if isinstance(traj, tofly.Segment):
                seg, tau = traj, x
            else:
                i = int(traj.segment_index(np.array([x]))[0])
                seg, tau = traj.segments[i], x - traj.waypoint_times[i]
            lam[j] = max(lam[j], 1.0 / costate_scales(seg, tau)[0])
    h = EPS ** (1 / 3) / lam
    stencil = np.stack([t - h, t, t + h], axis=1).ravel()
    assert np.all(np.diff(stencil) > 0)
    f = flat_outputs(traj, stencil, yaw=yaw, attitude=convention)
    q = f.attitude.reshape(-1, 3, 4)
    r0, r1, r2 = (Rotation.from_quat(q[:, k]) for k in range(3))
    world = (r2 * r0.inv()).as_rotvec() / (2 * h[:, None])
    err = np.linalg.norm(r1.inv().apply(world) - f.body_rates[1::3], axis=1)
    return float(np.max(err / (100 * (h * h * lam**3 + EPS / h))))


def interior_times(traj: object, n: int, breaks: np.ndarray) -> np.ndarray:
    """n times in [0.3, T − 0.3] s at least 1 ms from every break (waypoint, piece boundary)."""
    t = np.linspace(0.3, traj.duration - 0.3, n)
    return t[np.min(np.abs(breaks[:, None] - t[None, :]), axis=0) > 1e-3]


@pytest.mark.parametrize("convention", ["zyx", "mellinger"])
def test_body_rates_against_finite_differences_of_the_attitude(plans, steers, convention):
    yaws = (0.7, YawPolicy.velocity(), np.array([20.0, 12.0, 0.0]), lambda t: 0.3 * np.sin(t))
    for name in ("optimal", "minsnap"):
        traj = plans[name]
        times = interior_times(traj, 300, traj.waypoint_times)
        for yaw in yaws:
            assert body_rate_errors(traj, times, yaw, convention, name == "optimal") <= 1.0, (name, yaw)
    for seg in steers[:3]:
        times = np.linspace(0.05, 0.95, 25) * seg.duration
        assert body_rate_errors(seg, times, "velocity", convention, True) <= 1.0


def test_body_rates_inside_nlp_pieces_come_from_the_yaw_alone(plans):
    """Constant thrust: ω ∥ b (no roll or pitch rate), and its size agrees with the attitude's derivative."""
    traj = plans["nlp"]
    breaks = np.array([j.time for j in flat_outputs(traj, [0.0, traj.duration]).thrust_jumps])
    times = interior_times(traj, 400, np.concatenate([traj.waypoint_times, breaks]))
    for convention in ("zyx", "mellinger"):
        f = flat_outputs(traj, times, yaw="velocity", attitude=convention)
        assert np.all(f.body_rates[:, :2] == 0)
        assert np.max(np.abs(f.body_rates[:, 2])) > 0.1
        assert body_rate_errors(traj, times, "velocity", convention, False) <= 1.0


# --------------------------------------------------------------------------------------------------
# Min-snap and the NLP


def test_minsnap_jerk_against_finite_differences_of_its_acceleration(plans):
    """h²/6 max‖r⁽⁵⁾‖ + √3 ε_a/h, with both bounds from the coefficients: |r⁽⁵⁾| ≤ Σ|c_k| k!/(k−5)!/T⁵,
    and ε_a = 16 ε (Σ|c_k| k(k−1)/T² + ‖jerk‖ (|t| + T)) for the rounding of the polynomial and of τ."""
    traj = plans["minsnap"]
    k = np.arange(8)
    for i, (t0, dt) in enumerate(zip(traj.waypoint_times, traj.segment_durations, strict=False)):
        c = np.abs(traj.coefficients[i])  # (8, 3)
        m5 = np.linalg.norm((c * np.array([math.perm(j, 5) for j in k])[:, None]).sum(axis=0)) / dt**5
        a_sum = np.linalg.norm((c * (k * (k - 1))[:, None]).sum(axis=0)) / dt**2
        for t in t0 + np.linspace(0.05, 0.95, 7) * dt:
            jerk = flat_outputs(traj, [t]).jerk[0]
            ea = 16 * EPS * (a_sum + np.linalg.norm(jerk) * (abs(t) + dt))
            h = (3 * ea / m5) ** (1 / 3)
            a = traj.evaluate([t - h, t + h], order=2)
            err = np.linalg.norm((a[1] - a[0]) / (2 * h) - jerk)
            assert err <= h * h / 6 * m5 + math.sqrt(3) * ea / h, (i, t, err)
    assert flat_outputs(traj, [0.0, traj.duration]).thrust_jumps == ()


def nlp_boundaries(traj: tofly.PiecewiseThrustTrajectory) -> list[tuple[float, np.ndarray]]:
    """(time, thrust after − thrust before) at every boundary between pieces of positive duration."""
    pieces = []
    for i in range(traj.piece_durations.shape[0]):
        start = traj.waypoint_times[i]
        for k in range(traj.piece_durations.shape[1]):
            if traj.piece_durations[i, k] > 0:
                pieces.append((start, traj.piece_thrust[i, k]))
            start = start + traj.piece_durations[i, k]
    return [(t1, u1 - u0) for (_, u0), (t1, u1) in zip(pieces[:-1], pieces[1:], strict=True)
            if np.linalg.norm(u1 - u0) > JUMP_RTOL * traj.accel_max]


def test_nlp_thrust_jumps_are_the_differences_of_the_piece_thrusts(plans):
    traj = plans["nlp"]
    want = nlp_boundaries(traj)
    got = flat_outputs(traj, [0.0, traj.duration]).thrust_jumps
    assert len(got) == len(want) == 37
    for (t, du), jump in zip(want, got, strict=True):
        assert jump.time == pytest.approx(t, abs=1e-12)
        np.testing.assert_allclose(jump.delta, du, rtol=0, atol=1e-12)
    # A window holds only its own jumps.
    mid = [j for j in got if 10 <= j.time <= 20]
    assert [j.time for j in flat_outputs(traj, [10.0, 20.0]).thrust_jumps] == [j.time for j in mid]


def test_nlp_jerk_and_snap_vanish_and_jumps_are_right_limits(plans):
    traj = plans["nlp"]
    t = np.linspace(0, traj.duration, 5001)
    f = flat_outputs(traj, t)
    assert np.all(f.jerk == 0) and np.all(f.snap == 0)
    # At each jump the outputs are those of the piece that starts there.
    times = np.array([j.time for j in f.thrust_jumps])
    at = flat_outputs(traj, times)
    for (t_j, _), u in zip(nlp_boundaries(traj), at.thrust, strict=True):
        seg = int(traj.segment_index(np.array([t_j]))[0])
        ends = traj.waypoint_times[seg] + np.cumsum(traj.piece_durations[seg])
        k = int(np.searchsorted(ends, t_j + 1e-9))
        np.testing.assert_array_equal(u, traj.piece_thrust[seg, k])


def test_exact_thrust_jumps_at_waypoints(plans, steers):
    pmp = plans["pmp"]
    got = flat_outputs(pmp, [0.0, pmp.duration]).thrust_jumps
    segs = pmp.segments
    want = [segs[i + 1].sample(0.0).thrust[0] - segs[i].sample(segs[i].duration).thrust[0]
            for i in range(len(segs) - 1)]
    assert len(got) == len(want)
    for i, jump in enumerate(got):
        assert jump.time == pmp.waypoint_times[i + 1]
        np.testing.assert_allclose(jump.delta, want[i], rtol=0, atol=1e-12)
    # The optimal plan's costate is continuous (jumps ~1e-12 A, under JUMP_RTOL A); one segment has none.
    assert flat_outputs(plans["optimal"], [0.0, plans["optimal"].duration]).thrust_jumps == ()
    assert flat_outputs(steers[0], [0.0, steers[0].duration]).thrust_jumps == ()


# --------------------------------------------------------------------------------------------------
# Yaw policies


def test_yaw_policies(plans):
    traj = plans["optimal"]
    t = np.linspace(0, traj.duration, 4001)
    s = traj.sample(t)
    f = flat_outputs(traj, t, yaw=0.3)
    assert np.all(f.yaw == 0.3) and np.all(f.yaw_rate == 0)

    f = flat_outputs(traj, t, yaw="velocity")
    fast = np.hypot(s.velocity[:, 0], s.velocity[:, 1]) >= 0.5
    heading = np.arctan2(s.velocity[:, 1], s.velocity[:, 0])
    assert np.all(np.abs(wrapped(f.yaw[fast] - heading[fast])) <= 1e-12)
    assert np.all(np.abs(np.diff(f.yaw)) < np.pi)  # unwrapped
    slow = np.flatnonzero(~fast)
    assert slow.size and np.all(f.yaw_rate[slow] == 0)

    point = np.array([20.0, 12.0, 0.0])
    f = flat_outputs(traj, t, yaw=point)
    d = point - s.position
    assert np.all(np.abs(wrapped(f.yaw - np.arctan2(d[:, 1], d[:, 0]))) <= 1e-12)

    f = flat_outputs(traj, t, yaw=lambda x: 0.1 * x * x)
    np.testing.assert_allclose(f.yaw, 0.1 * t * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(f.yaw_rate, 0.2 * t, rtol=0, atol=1e-8)


def test_yaw_rates_of_velocity_and_look_at_against_finite_differences(plans):
    """Central differences of the heading with h = 1e-5 s: truncation h²/6 |ψ'''| ≲ 1e-10 · |ψ'''|, where
    |ψ'''| ≲ 6 λ³ with λ = ‖a‖/‖v_h‖ ≤ 40 /s at ≥ 0.5 m/s: ≤ 4e-6 rad/s; rounding 2ε/h ≈ 4e-11."""
    traj = plans["optimal"]
    h = 1e-5
    t = np.linspace(1.0, traj.duration - 1.0, 400)
    t = t[np.min(np.abs(traj.waypoint_times[:, None] - t[None, :]), axis=0) > 2 * h]
    for yaw in ("velocity", np.array([20.0, 12.0, 0.0])):
        f = flat_outputs(traj, t, yaw=yaw)
        lo, hi = flat_outputs(traj, t - h, yaw=yaw), flat_outputs(traj, t + h, yaw=yaw)
        fd = wrapped(hi.yaw - lo.yaw) / (2 * h)
        moving = np.hypot(f.velocity[:, 0], f.velocity[:, 1]) >= 0.5
        np.testing.assert_allclose(f.yaw_rate[moving], fd[moving], rtol=0, atol=4e-6)


def test_yaw_rate_limit_is_causal_and_bounded(plans):
    traj = plans["optimal"]
    t = np.linspace(0, traj.duration, 6001)
    free = flat_outputs(traj, t, yaw="velocity")
    limit = 0.3
    assert np.max(np.abs(free.yaw_rate)) > 2 * limit
    f = flat_outputs(traj, t, yaw=YawPolicy.velocity(rate_limit=limit))
    assert np.all(np.abs(np.diff(f.yaw)) <= limit * np.diff(t) + 1e-12)
    assert np.all(np.abs(f.yaw_rate) <= limit) and np.any(np.abs(f.yaw_rate) == limit)
    # Before the policy first turns faster than the limit, the limited yaw is the policy's.
    first = int(np.argmax(np.abs(np.diff(free.yaw)) > limit * np.diff(t)))
    assert first > 0
    np.testing.assert_array_equal(f.yaw[: first + 1], free.yaw[: first + 1])
    check_attitude(f, "zyx")


# --------------------------------------------------------------------------------------------------
# Frames, free fall, singular headings


def test_gravity_in_any_direction():
    g = (0.0, -9.81, 0.0)  # "up" is +y
    seg = tofly.steer((0, 0, 0), (1, 0, 0), (5, 3, -4), (0, 0, 2), accel_max=12.0, gravity=g)
    t = np.linspace(0, seg.duration, 201)
    f = flat_outputs(seg, t, yaw="velocity")
    np.testing.assert_array_equal(f.up, [0, 1.0, 0])
    check_attitude(f, "zyx")
    tilt = np.degrees(np.arccos(np.clip(f.thrust @ f.up / f.collective_thrust, -1, 1)))
    rep = feasibility(seg)
    assert rep.max_tilt.value == pytest.approx(tilt.max(), abs=0.2)
    assert body_rate_errors(seg, np.linspace(0.1, 0.9, 15) * seg.duration, "velocity", "zyx", True) <= 1
    zero_g = tofly.steer((0, 0, 0), (0, 0, 0), (3, 1, 0), (0, 0, 0), accel_max=2.0, gravity=(0, 0, 0))
    f0 = flat_outputs(zero_g, [0.0, zero_g.duration / 3])
    np.testing.assert_array_equal(f0.up, [0, 0, 1.0])
    check_attitude(f0, "zyx")


def hand_made_nlp(thrust: list[list[float]]) -> tofly.PiecewiseThrustTrajectory:
    """A one-segment piecewise-thrust trajectory with two 0.5 s pieces (only sampled, never verified)."""
    return tofly.PiecewiseThrustTrajectory(
        method="nlp", waypoints=np.array([[0.0, 0, 0], [0.0, 0, 0]]), segment_durations=np.array([1.0]),
        waypoint_velocities=np.zeros((2, 3)), accel_max=A, gravity=G, piece_durations=np.array([[0.5, 0.5]]),
        piece_thrust=np.array([thrust], float),
    )


def test_free_fall_and_a_singular_heading_are_flagged():
    traj = hand_made_nlp([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0]])  # free fall, then thrust along y
    f = flat_outputs(traj, [0.25, 0.75], yaw=0.0)
    assert f.free_fall.tolist() == [True, False]
    assert np.all(np.isnan(f.attitude[0])) and np.all(np.isnan(f.body_rates[0]))
    # zyx with yaw 0: b = y_c, the construction's singular axis. It falls back to x_b = x_c.
    assert f.heading_singular.tolist() == [False, True]
    rot = Rotation.from_quat(f.attitude[1])
    np.testing.assert_allclose(rot.apply([0, 0, 1.0]), [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rot.apply([1.0, 0, 0]), [1, 0, 0], atol=1e-15)
    assert np.isnan(f.body_rates[1, 2]) and np.all(f.body_rates[1, :2] == 0)
    assert len(f.thrust_jumps) == 1 and f.thrust_jumps[0].time == 0.5
    rep = feasibility(traj, samples=11)
    assert rep.free_fall_samples > 0 and rep.heading_singular_samples > 0
    assert rep.max_tilt.value == pytest.approx(90.0, abs=1e-12)
    assert any("vanishes" in n for n in rep.notes)


# --------------------------------------------------------------------------------------------------
# Feasibility


def test_feasibility_of_a_vertical_rest_to_rest_climb():
    """Bang-bang along the vertical: full thrust up (a = A − g) to the switch, then full thrust down
    (a = −(A + g)). Peak speed v = √(h (A² − g²)/A) at t_s = v/(A − g); tilt 0 then 180°."""
    h, g = 10.0, 9.8
    seg = tofly.steer((0, 0, 0), (0, 0, 0), (0, 0, h), (0, 0, 0), **PAPER)
    v = math.sqrt(h * (A * A - g * g) / A)
    ts = v / (A - g)
    assert seg.duration == pytest.approx(ts + v / (A + g), rel=1e-12)
    rep = feasibility(seg)
    assert rep.max_speed.value == pytest.approx(v, rel=1e-12)
    assert rep.max_speed.time == pytest.approx(ts, abs=1e-6)
    assert rep.max_climb_rate.value == pytest.approx(v, rel=1e-12)
    assert rep.max_descent_rate.value == pytest.approx(0.0, abs=1e-12)
    assert rep.max_tilt.value == pytest.approx(180.0, abs=1e-9)
    assert rep.max_tilt.time > ts
    f = flat_outputs(seg, np.linspace(0, seg.duration, 1001))
    tilt = np.degrees(np.arctan2(np.hypot(f.thrust[:, 0], f.thrust[:, 1]), f.thrust[:, 2]))
    np.testing.assert_allclose(tilt[f.time < ts - 1e-9], 0.0, atol=1e-9)
    np.testing.assert_allclose(tilt[f.time > ts + 1e-9], 180.0, atol=1e-9)
    # The switch: the costate passes within rounding of zero; the thrust rate is finite but huge, and said so.
    assert rep.thrust_jumps == () and rep.near_switch_samples >= 1
    assert rep.max_thrust_rate.time == pytest.approx(ts, abs=1e-9) and rep.max_thrust_rate.value > 1e9
    assert any("bang-bang switch" in n for n in rep.notes)


@pytest.mark.parametrize("name", ["optimal", "pmp", "nlp", "minsnap"])
def test_feasibility_on_the_survey_matches_a_dense_independent_sample(plans, name):
    traj = plans[name]
    rep = feasibility(traj, samples=2001)
    t = np.linspace(0, traj.duration, 400_001)
    s = traj.sample(t)
    dt = t[1] - t[0]
    speed = np.linalg.norm(s.velocity, axis=1)
    amax = np.linalg.norm(s.acceleration, axis=1).max()
    # The dense max is below the true max by at most max‖a‖ Δt/2; the report's refined max is a true value.
    assert speed.max() - 1e-9 <= rep.max_speed.value <= speed.max() + amax * dt / 2
    at_max = np.linalg.norm(traj.sample(rep.max_speed.time).velocity)
    assert at_max == pytest.approx(rep.max_speed.value, rel=1e-12)
    climb = s.velocity[:, 2]
    assert climb.max() - 1e-9 <= rep.max_climb_rate.value <= climb.max() + amax * dt / 2
    assert (-climb).max() - 1e-9 <= rep.max_descent_rate.value <= (-climb).max() + amax * dt / 2
    u = s.thrust
    tilt = np.degrees(np.arctan2(np.hypot(u[:, 0], u[:, 1]), u[:, 2]))
    # The tilt changes at most as fast as the thrust direction, ‖ḃ‖ ≤ ‖u̇‖/‖u‖ (133 rad/s on "optimal").
    turn = np.max(np.linalg.norm(flat_outputs(traj, t).jerk, axis=1) / np.linalg.norm(u, axis=1))
    assert tilt.max() - 1e-9 <= rep.max_tilt.value <= tilt.max() + np.degrees(turn * dt / 2)
    if name in ("pmp", "nlp"):
        assert rep.max_thrust_rate.value == math.inf and rep.thrust_jumps
        assert rep.largest_thrust_jump.value == max(np.linalg.norm(j.delta) for j in rep.thrust_jumps)
        assert rep.max_thrust_rate.time == rep.largest_thrust_jump.time
    else:
        assert math.isfinite(rep.max_thrust_rate.value) and rep.thrust_jumps == ()
        assert rep.largest_thrust_jump is None
        f = flat_outputs(traj, t[::10])
        dense_rate = np.linalg.norm(f.jerk, axis=1).max()
        assert dense_rate <= rep.max_thrust_rate.value * (1 + 1e-12)
    if name == "nlp":
        assert rep.max_smooth_thrust_rate.value == 0.0


def test_feasibility_report_prints_and_serialises(plans):
    rep = feasibility(plans["pmp"], samples=501, yaw="velocity")
    assert isinstance(rep, FeasibilityReport)
    text = str(rep)
    words = ("tilt", "body rate", "thrust rate", "speed", "climb rate", "descent rate", "thrust jumps: 18")
    for word in words:
        assert word in text
    d = rep.as_dict()
    assert d["max_thrust_rate"]["value"] == math.inf and len(d["thrust_jumps"]) == 18
    json.loads(json.dumps(d))  # inf is written as Infinity


# --------------------------------------------------------------------------------------------------
# Bad input


def test_bad_input_is_refused(plans, steers):
    seg = steers[0]
    with pytest.raises(tofly.InvalidInputError, match="flat outputs need"):
        flat_outputs(object(), [0.0])
    with pytest.raises(tofly.InvalidInputError, match="flat outputs need"):
        feasibility({"waypoints": []})
    with pytest.raises(tofly.InvalidInputError, match="finite"):
        flat_outputs(seg, [0.0, np.nan])
    with pytest.raises(tofly.InvalidInputError, match="duration"):
        flat_outputs(seg, [0.0, seg.duration + 1.0])
    with pytest.raises(tofly.InvalidInputError, match="duration"):
        flat_outputs(plans["nlp"], [-0.5])
    with pytest.raises(tofly.InvalidInputError, match="non-decreasing"):
        flat_outputs(seg, [0.2, 0.1])
    for bad in ({"yaw": 1}, "north", True, [1.0, 2.0], None):
        with pytest.raises(tofly.InvalidInputError, match="yaw"):
            flat_outputs(seg, [0.0], yaw=bad)
    with pytest.raises(tofly.InvalidInputError, match="yaw"):
        flat_outputs(seg, [0.0], yaw=lambda t: "east")
    with pytest.raises(tofly.InvalidInputError, match="rate_limit"):
        YawPolicy.velocity(rate_limit=0.0)
    with pytest.raises(tofly.InvalidInputError, match="point"):
        YawPolicy.look_at([0.0, np.inf, 0.0])
    with pytest.raises(tofly.InvalidInputError, match="attitude"):
        flat_outputs(seg, [0.0], attitude="xyz")
    with pytest.raises(tofly.InvalidInputError, match="samples"):
        feasibility(seg, samples=1)
