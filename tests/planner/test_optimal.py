"""Tests of ``tofly.plan(method="optimal")``: waypoint velocities that minimise the total time.

Independent checks: the totals are compared with the PMP extension and a fine NLP (K = 5), which
reach their velocities by a different route (IPOPT on a discretised problem); stationarity is checked
by central differences of two-point times from :func:`tofly.steer`, not by the optimiser's own
gradient; the flight is re-integrated from the start by SciPy's DOP853 on the sampled thrust.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import tofly
from cases import PAPER, PMM_TRACK_DIR, PMM_TRACKS, load_pmm_track
from reference import integrate_waypoints
from tofly.survey import zigzag

TRACKS = PMM_TRACK_DIR
PMM = {"accel_max": 34.32, "gravity": (0.0, 0.0, -9.8066)}
#: Normalised costate jump the issue asks for at convergence with no active cap.
JUMP_TOL = 1e-6


def _random_path(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-12.0, 12.0, (n, 3)), axis=0)


CASES = {
    "survey 5x4": (zigzag(), PAPER, None),
    "random 3D": (_random_path(3, 9), {"accel_max": 20.0, "gravity": (0.0, 0.0, -9.81)}, None),
    "reversal": (np.array([[0.0, 0, 5], [12.0, 0, 5], [0.0, 0, 5], [12.0, 3, 5]]), PAPER, None),
    "collinear": (np.array([[0.0, 0, 5], [10.0, 0, 5], [20.0, 0, 5], [30.0, 0, 5]]), PAPER, None),
    "capped survey": (zigzag(4, 3), PAPER, 7.0),
    "two waypoints": (np.array([[0.0, 0, 0], [12.0, -5, 3]]), PAPER, None),
}


@pytest.fixture(scope="module")
def plans() -> dict[str, dict[str, tofly.Trajectory]]:
    out = {}
    for name, (wp, limits, cap) in CASES.items():
        out[name] = {
            "optimal": tofly.plan(wp, speed_cap=cap, **limits),
            "pmp": tofly.plan(wp, speed_cap=cap, method="pmp", **limits),
            "nlp5": tofly.plan(wp, speed_cap=cap, method="nlp", switching_points=5, **limits),
        }
    return out


def _jumps(traj: tofly.Trajectory) -> np.ndarray:
    """(N-2,) normalised costate jump ``accel_max ‖Δq‖`` at each interior waypoint."""
    return traj.accel_max * np.linalg.norm(traj.costate_jumps, axis=1)


@pytest.mark.parametrize("name", list(CASES))
def test_optimal_is_no_slower_than_pmp_and_a_fine_nlp(plans, name):
    p = plans[name]
    t_opt = p["optimal"].duration
    # Each total is a sum of exact or IPOPT-converged times; 1e-12 relative is rounding only, so a
    # slower optimum than either method fails.
    assert t_opt <= p["pmp"].duration * (1 + 1e-12), (t_opt, p["pmp"].duration)
    assert t_opt <= p["nlp5"].duration * (1 + 1e-12), (t_opt, p["nlp5"].duration)
    assert p["optimal"].optimizer.stop != "max_iterations"


@pytest.mark.parametrize("name", ["survey 5x4", "random 3D", "reversal", "collinear", "two waypoints"])
def test_costate_is_continuous_at_convergence(plans, name):
    traj = plans[name]["optimal"]
    assert traj.optimizer.converged
    jumps = _jumps(traj)
    assert np.all(jumps <= JUMP_TOL), jumps
    # The PMP extension of the paper is visibly not costate-continuous (except with no interior point).
    if len(jumps):
        assert np.max(_jumps(plans[name]["pmp"])) > 100 * JUMP_TOL


@pytest.mark.parametrize("name", ["survey 5x4", "random 3D"])
def test_total_time_is_stationary_by_finite_differences(plans, name):
    """Central differences of ``T_{i-1} + T_i`` in ``v_i`` from independent two-point solves."""
    traj = plans[name]["optimal"]
    wp, vel = traj.waypoints, traj.waypoint_velocities
    limits = {"accel_max": traj.accel_max, "gravity": traj.gravity}

    def local(i: int, vi: np.ndarray) -> float:
        a = tofly.steer(wp[i - 1], vel[i - 1], wp[i], vi, **limits).duration
        b = tofly.steer(wp[i], vi, wp[i + 1], vel[i + 1], **limits).duration
        return a + b

    def central(i: int, k: int, h: float) -> float:
        dv = np.zeros(3)
        dv[k] = h
        return (local(i, vel[i] + dv) - local(i, vel[i] - dv)) / (2 * h)

    # Each two-point time (~1 s) is certified to a gauge within 1e-13 of one; measured, the times
    # scatter by ~3e-13 s under tiny changes of the data, so a central difference carries
    # noise(h) ≈ 1e-12/h s²/m. Truncation is h²T'''/6. T''' is ≲ 1e3 at most waypoints, where
    # h = 1e-5 m/s keeps both ≲ 1e-7 and the check is tight: |FD| ≤ 1e-6/accel_max + 3 noise, a
    # normalised jump of ~4e-6. But the survey's first waypoint lies just short of a cliff of its
    # segment from rest (1e-4 m/s faster in x, that segment's time jumps by 8 ms) where T''' ≈ 2e8;
    # there the best step is ~3e-7 m/s and the check resolves only ~1e-5 s²/m. So: the largest h
    # (ladder of √10 steps) whose FD(h) and FD(2h) agree to within 1e-7 + 3 noise (the step does not
    # straddle strong curvature), then Richardson (4 FD(h) − FD(2h))/3 against the bound for that h;
    # and nine in ten components must pass at the tight h = 1e-5. The PMP plan's jumps are above 1e-4
    # (previous test), so it would fail.
    rng = np.random.default_rng(5)
    a = traj.accel_max
    tight = total = 0
    for i in range(1, len(wp) - 1):
        for k in range(3):
            for h in (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8):
                noise = 1e-12 / h
                d1, d2 = central(i, k, h), central(i, k, 2 * h)
                if abs(d1 - d2) <= 1e-7 + 3 * noise:
                    break
            else:
                pytest.fail(f"waypoint {i}, axis {k}: no step gives consistent differences ({d1}, {d2})")
            richardson = (4 * d1 - d2) / 3
            assert abs(richardson) <= 1e-6 / a + 3 * noise, (i, k, h, richardson)
            total += 1
            tight += h == 1e-5
        # A minimum, not a saddle: a random 1 % speed perturbation never lowers the local total. The
        # total is computed to ~1e-13 s; 1e-12 s of slack covers that.
        e = rng.normal(size=3)
        step = 0.01 * (np.linalg.norm(vel[i]) + 1.0) * e / np.linalg.norm(e)
        assert local(i, vel[i] + step) >= local(i, vel[i]) - 1e-12
        assert local(i, vel[i] - step) >= local(i, vel[i]) - 1e-12
    assert tight * 10 >= total * 9, f"only {tight} of {total} components checked at h = 1e-5"


@pytest.mark.parametrize("name", ["survey 5x4", "random 3D", "collinear", "capped survey"])
def test_independent_integration_passes_every_waypoint(plans, name):
    traj = plans[name]["optimal"]
    ends = integrate_waypoints(traj, per_segment=False)
    for i, (r, v) in enumerate(ends):
        # DOP853 at rtol 1e-12 from the start over the whole flight: ~1e-9 m; 1e-6 m is the bound of
        # the verification the plan passed.
        assert np.linalg.norm(r - traj.waypoints[i + 1]) <= 1e-6, i
        assert np.linalg.norm(v - traj.waypoint_velocities[i + 1]) <= 1e-6, i


def test_thrust_direction_is_continuous_through_the_waypoints(plans):
    traj = plans["survey 5x4"]["optimal"]
    n = len(traj.waypoints)
    for i in range(1, n - 1):
        before = traj.segments[i - 1].sample(traj.segments[i - 1].duration).thrust[0]
        after = traj.segments[i].sample(0.0).thrust[0]
        q = np.linalg.norm(traj.segments[i].sensitivities.start_velocity) * traj.accel_max
        jump = _jumps(traj)[i - 1]
        # u = −a q/‖q‖, so a jump Δq turns u by at most 2‖Δq‖/‖q‖ (both normalised). Where ‖q‖ → 0 at
        # the waypoint (the thrust flips exactly there, as on each survey line's middle point) the
        # direction is genuinely discontinuous and is not checked; 1e-12 absorbs rounding.
        if q > 1e-3:
            turn = np.linalg.norm(after - before) / traj.accel_max
            assert turn <= 2 * jump / q + 1e-12, (i, turn, jump, q)


@pytest.mark.parametrize("cap", [2.0, 4.0])
def test_tight_caps_converge(cap):
    # Every interior waypoint on its cap: the model needs the sphere's curvature (−∇T·u/c) P, without
    # which Newton wandered at a jump of ~1e-6 to the iteration limit.
    traj = tofly.plan(zigzag(4, 3), speed_cap=cap, **PAPER)
    assert traj.optimizer.converged and traj.optimizer.init == "heuristic"
    assert traj.duration <= tofly.plan(zigzag(4, 3), speed_cap=cap, method="pmp", **PAPER).duration


def test_a_failed_fallback_keeps_the_verified_plan(monkeypatch):
    plan_module = importlib.import_module("tofly.planner")

    def failing_nlp(*args: object, **kwargs: object) -> None:
        raise tofly.SolverError("IPOPT failed (simulated)")

    monkeypatch.setattr(plan_module, "_nlp", failing_nlp)
    traj = tofly.plan(_tilted_row(), **PAPER)  # the cheap starts stall here (next test)
    assert traj.optimizer.init == "heuristic" and not traj.optimizer.converged
    assert traj.duration > 0


def test_caps_hold_and_are_active_with_kkt_signs(plans):
    traj = plans["capped survey"]["optimal"]
    cap = 7.0
    assert traj.optimizer.converged
    speeds = np.linalg.norm(traj.waypoint_velocities, axis=1)
    # The optimiser projects onto the cap exactly (1e-12 for the rescale's rounding).
    assert np.all(speeds <= cap * (1 + 1e-12))
    active = speeds[1:-1] >= cap * (1 - 1e-9)
    assert np.any(active) and not np.all(active)
    for k, grad in enumerate(traj.costate_jumps):
        v = traj.waypoint_velocities[k + 1]
        if active[k]:
            u = v / np.linalg.norm(v)
            # KKT on the sphere: the gradient points inwards (more speed would save time) and has no
            # tangential part, to the same tolerance as the free jumps.
            assert grad @ u <= 0.0
            tangential = grad - (grad @ u) * u
            assert traj.accel_max * np.linalg.norm(tangential) <= JUMP_TOL
        else:
            assert traj.accel_max * np.linalg.norm(grad) <= JUMP_TOL


def _tilted_row() -> np.ndarray:
    """30 waypoints 10 m apart on a line climbing at 75°, for the paper's drone (which barely hovers): the
    cheap starts stall there (no descent, and the polish from their stall does not converge), the NLP's
    start does not. (A row of 16 waypoints at 60° stalled too, until the polish came after two halvings of
    a line search instead of four; rows for pmm's drone climbing at 10° and 20° until its damped steps
    were cut back before more damping.)"""
    a = np.radians(75.0)
    return np.array([[10.0 * i * np.cos(a), 0.0, 20.0 + 10.0 * i * np.sin(a)] for i in range(30)])


def test_a_start_that_does_not_converge_falls_back_to_the_nlp():
    # (Collinear waypoints across gravity with the paper's weak drone used to stall at a corner of the
    # total time, 5.6292 s against the optimum's 5.6219 s; the polish now reaches it from the cheap start,
    # tests/planner/test_collinear.py.) plan() retries from the NLP's velocities and converges.
    traj = tofly.plan(_tilted_row(), **PAPER)
    assert traj.optimizer.init == "nlp (fallback)" and traj.optimizer.converged
    assert np.all(_jumps(traj) <= JUMP_TOL)


def test_init_from_the_nlp_only_improves_on_pmp():
    wp = zigzag(4, 3)
    pmp = tofly.plan(wp, method="pmp", **PAPER)
    opt = tofly.plan(wp, init="nlp", **PAPER)
    assert opt.optimizer.init == "nlp" and opt.nlp is not None
    # The Newton iteration only accepts descent steps from the NLP's velocities.
    assert opt.duration <= pmp.duration
    heuristic = tofly.plan(wp, **PAPER)
    # Both starts reach the same optimum; the totals agree to the tolerance of the stationarity (a
    # costate jump of 1e-9 moves the total by ~1e-18 s), so 1e-9 s is loose.
    assert opt.duration == pytest.approx(heuristic.duration, abs=1e-9)


@pytest.mark.parametrize("name", sorted(PMM_TRACKS))
def test_faster_than_pmm_uav_planner_on_its_tracks(name):
    path = TRACKS / f"{name}.yaml"
    if not path.exists():
        pytest.skip(f"{path} not found (the shared benchmarks sit beside the repository)")
    wp = load_pmm_track(path)
    traj = tofly.plan(wp, **PMM)
    assert traj.optimizer.converged
    assert np.all(_jumps(traj) <= JUMP_TOL)
    # pmm_uav_planner's flight times (shared/benchmarks/README.md) for the same limits.
    assert traj.duration < PMM_TRACKS[name]


def test_a_thousand_waypoints():
    rows = []
    for j in range(500):
        xs = (0.0, 200.0) if j % 2 == 0 else (200.0, 0.0)
        rows += [(x, 10.0 * j, 20.0) for x in xs]
    wp = np.array(rows)
    traj = tofly.plan(wp, accel_max=19.6, gravity=(0.0, 0.0, -9.81), speed_cap=15.0)
    assert len(traj.segments) == 999
    assert traj.optimizer.converged
    speeds = np.linalg.norm(traj.waypoint_velocities, axis=1)
    assert np.all(speeds <= 15.0 * (1 + 1e-12))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"init": "magic"}, "init"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": float("nan")}, "tolerance"),
        ({"max_iterations": -1}, "max_iterations"),
        ({"max_iterations": 2.5}, "max_iterations"),
        ({"speed_cap": -1.0}, "speed_cap"),
        ({"start_velocity": (1.0, np.nan, 0.0)}, "start_velocity"),
        ({"switching_points": 0}, "switching_points"),
        ({"progress": 5}, "progress"),
        ({"max_iterations": 2**70}, "max_iterations"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(tofly.InvalidInputError, match=match):
        tofly.plan(zigzag(3, 2), **kwargs, **PAPER)


@pytest.mark.parametrize("name", ["survey 5x4", "random 3D", "capped survey"])
def test_every_segment_is_the_cold_minimum(plans, name):
    """The optimiser warm-starts each trial solve from the previous iterate; a warm start that landed
    on a slower extremal would be a bug. Each returned segment must equal a cold, certified solve."""
    traj = plans[name]["optimal"]
    wp, vel = traj.waypoints, traj.waypoint_velocities
    for i, seg in enumerate(traj.segments):
        limits = {"accel_max": traj.accel_max, "gravity": traj.gravity}
        cold = tofly.steer(wp[i], vel[i], wp[i + 1], vel[i + 1], **limits)
        # Both stop at a gauge within 1e-13 of one: ~1e-12 relative in T here (thrust to spare); a
        # slower extremal differs by orders of magnitude more than 1e-10.
        assert seg.duration == pytest.approx(cold.duration, rel=1e-10), i


def test_verification_catches_a_wrong_trajectory(plans):
    """The check every plan passes before it is returned must fail on a trajectory that is off."""
    import dataclasses

    from tofly.verify import verify as _verify

    traj = plans["survey 5x4"]["optimal"]
    n = len(traj.waypoints)
    free = np.full(n, np.inf)
    _verify(traj, free)  # the real one passes
    moved = traj.waypoints.copy()
    moved[3, 1] += 1e-3  # 1 mm: far above the 1e-6 m tolerance
    with pytest.raises(tofly.SolverError, match="misses waypoint 3"):
        _verify(dataclasses.replace(traj, waypoints=moved), free)
    vel = traj.waypoint_velocities.copy()
    vel[5] += 1e-4  # a velocity jump at waypoint 5
    with pytest.raises(tofly.SolverError, match="waypoint 5"):
        _verify(dataclasses.replace(traj, waypoint_velocities=vel), free)
    speeds = np.linalg.norm(traj.waypoint_velocities, axis=1)
    caps = np.full(n, np.inf)
    caps[7] = 0.9 * speeds[7]
    with pytest.raises(tofly.SolverError, match="waypoint 7 exceeds its cap"):
        _verify(traj, caps)
    # A bound 1 % below the thrust flown (the segments fly at accel_max throughout).
    with pytest.raises(tofly.SolverError, match=r"thrust exceeds accel_max by 1\.01"):
        _verify(dataclasses.replace(traj, accel_max=traj.accel_max * 0.99), free)


@pytest.mark.parametrize("case", ["cold", "warm, not converged", "nlp fallback", "init nlp"])
def test_the_plan_returned_is_the_plan_checked(plans, monkeypatch, case):
    """tofly.plan checks the plan it returns, and only that one, on every path of the optimal method:
    where several plans are made (a warm run that does not converge, then the cold starts, then the NLP's
    start), the check sees the returned trajectory's own segments."""
    from tofly import planner

    traj = plans["survey 5x4"]["optimal"]
    wp = traj.waypoints
    made, checked = [], []
    optimise, check = planner._optimise, planner.verify_as_made
    monkeypatch.setattr(planner, "_optimise", lambda *a, **k: made.append(optimise(*a, **k)) or made[-1])
    monkeypatch.setattr(planner, "verify_as_made", lambda plan, *a: checked.append(plan) or check(plan, *a))
    kwargs: dict = {
        "cold": {},
        # max_iterations=0: no run converges from a start that is not stationary, so every start runs.
        "warm, not converged": {"hint": plans["capped survey"]["optimal"], "max_iterations": 0},
        "nlp fallback": {"max_iterations": 0},
        "init nlp": {"init": "nlp"},
    }[case]
    if case.startswith("warm"):
        # The hint's own waypoints, ahead of a new start: its velocities are another problem's.
        hint = kwargs["hint"]
        wp = np.vstack([hint.waypoints[0] - [0.0, 3.0, 0.0], hint.waypoints[1:]])
    out = tofly.plan(wp, **PAPER, **kwargs)
    expected = {"cold": 1, "warm, not converged": 3, "nlp fallback": 2, "init nlp": 1}[case]
    assert len(made) == expected
    assert len(checked) == 1
    np.testing.assert_array_equal(checked[0].durations, out.segment_durations)
    np.testing.assert_array_equal(checked[0].velocities, out.waypoint_velocities)


def test_the_optimisers_plan_is_checked_as_it_comes_from_rust(plans, monkeypatch):
    """tofly.plan checks the optimiser's plan on its own segments (verify_as_made, before it becomes a
    Trajectory): that check fails on waypoints that are off, a lower thrust bound and a cap, as verify()
    does, and a failing check reaches the caller as SolverError."""
    from tofly import _core
    from tofly import verify as verify_module

    traj = plans["survey 5x4"]["optimal"]
    wp, n = traj.waypoints, len(traj.waypoints)
    g, zero, free = np.asarray(traj.gravity, float), np.zeros(3), np.full(n, np.inf)
    plan = _core.optimize_velocities(wp, zero, zero, accel_max=traj.accel_max, gravity=g, speed_caps=free)
    verify_module.verify_optimized(plan, wp, traj.accel_max, free)  # the real one passes
    moved = wp.copy()
    moved[3, 1] += 1e-3  # 1 mm: far above the 1e-6 m tolerance
    with pytest.raises(tofly.SolverError, match="misses waypoint 3"):
        verify_module.verify_optimized(plan, moved, traj.accel_max, free)
    with pytest.raises(tofly.SolverError, match=r"thrust exceeds accel_max by 1\.01"):
        verify_module.verify_optimized(plan, wp, traj.accel_max * 0.99, free)
    caps = free.copy()
    caps[7] = 0.9 * float(np.linalg.norm(plan.velocities[7]))
    with pytest.raises(tofly.SolverError, match="waypoint 7 exceeds its cap"):
        verify_module.verify_optimized(plan, wp, traj.accel_max, caps)
    # Made with its check (as tofly.plan makes it): the same result as the check called after, and
    # verify_as_made passes it and refuses the same cap; a plan made without one is refused.
    check = verify_module.SEGMENT_CHECK
    made = _core.optimize_velocities(
        wp, zero, zero, accel_max=traj.accel_max, gravity=g, speed_caps=free, check=check
    )
    kind, speeds = made.checked
    again = made.check(wp, accel_max=traj.accel_max, tolerances=check)
    assert kind == again[0] == "ok"
    np.testing.assert_array_equal(speeds, again[1])
    verify_module.verify_as_made(made, free)
    with pytest.raises(tofly.SolverError, match="waypoint 7 exceeds its cap"):
        verify_module.verify_as_made(made, caps)
    assert plan.checked is None
    with pytest.raises(tofly.SolverError, match="made without its check"):
        verify_module.verify_as_made(plan, free)
    # The segments' durations as the trajectory holds them: the segments' own.
    np.testing.assert_array_equal(plan.durations, [s.duration for s in plan.segments])
    # No thrust passes a tolerance of -1e-3 (the segments fly at accel_max): plan() raises.
    tight = _core.CheckTolerances(
        samples=21,
        thrust_tol=-1e-3,
        position_tol=1e-6,
        position_rtol=1e-12,
        velocity_rtol=1e-9,
        velocity_floor=1e-9,
    )
    monkeypatch.setattr(verify_module, "SEGMENT_CHECK", tight)
    with pytest.raises(tofly.SolverError, match="verification failed: thrust exceeds accel_max"):
        tofly.plan(wp, **PAPER)
