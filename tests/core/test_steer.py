"""Tests of the two-point solver through the Python API, against independent references.

The Rust crate has the large seeded harness (10,000+ cases, ODE-checked); these tests check the
Python surface and compare with the SciPy ODE integrator and the clarabel SOCP reference in
``tests/reference.py``, which share no code with tofly.
"""

from __future__ import annotations

import importlib
import warnings

import numpy as np
import pytest
import tofly
from cases import PAPER
from reference import closed_form_rest_to_rest_1d, integrate_thrust, min_time_reference

G0 = (0.0, 0.0, 0.0)


def _random_case(rng: np.random.Generator) -> dict:
    regime = rng.integers(4)
    amax, g = [(10.5, (0, 0, -9.8)), (29.43, (0, 0, -9.81)), (5.0, G0), (10.5, (0, 0, -9.8))][regime]
    v_scale = 0.0 if regime == 3 else 5.0  # regime 3: hover to hover
    return {
        "start_position": rng.uniform(-10, 10, 3),
        "start_velocity": rng.uniform(-v_scale, v_scale, 3),
        "end_position": rng.uniform(-10, 10, 3),
        "end_velocity": rng.uniform(-v_scale, v_scale, 3),
        "accel_max": amax,
        "gravity": g,
    }


def _solve(case: dict) -> tofly.Segment:
    return tofly.steer(
        case["start_position"],
        case["start_velocity"],
        case["end_position"],
        case["end_velocity"],
        accel_max=case["accel_max"],
        gravity=case["gravity"],
    )


def test_sample_shapes_and_acceleration_is_thrust_plus_gravity():
    seg = tofly.steer((0, 0, 0), (1, 0, 0), (10, 5, 2), (0, 2, 0), **PAPER)
    t = np.linspace(0.0, seg.duration, 7)
    s = seg.sample(t)
    for arr in (s.position, s.velocity, s.acceleration, s.thrust):
        assert arr.shape == (7, 3) and arr.dtype == np.float64
    # The same numbers added in a different order: rounding only.
    np.testing.assert_allclose(s.acceleration, s.thrust + np.array(PAPER["gravity"]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s.thrust, axis=1), 10.5, rtol=1e-14)
    assert seg.sample(0.5 * seg.duration).position.shape == (1, 3)
    assert seg.sample([0.0, seg.duration]).position.shape == (2, 3)


def test_boundary_states_are_met():
    seg = tofly.steer((1, 2, 3), (0, -1, 0), (-4, 6, 1), (2, 0, 1), **PAPER)
    s = seg.sample([0.0, seg.duration])
    # The solver verifies to 1e-9 of the problem's scale (~100 m here), and stops at 1e-13.
    np.testing.assert_allclose(s.position[0], (1, 2, 3), atol=1e-12)
    np.testing.assert_allclose(s.position[1], (-4, 6, 1), atol=1e-9)
    np.testing.assert_allclose(s.velocity[1], (2, 0, 1), atol=1e-9)


def test_ode_integration_of_the_sampled_thrust_reaches_the_goal():
    """200 seeded random cases over four regimes, integrated by SciPy's DOP853."""
    rng = np.random.default_rng(20261213)
    for _ in range(200):
        case = _random_case(rng)
        seg = _solve(case)
        T = seg.duration

        def thrust(t: float, seg: tofly.Segment = seg) -> np.ndarray:
            return seg.sample(t).thrust[0]

        r, v = integrate_thrust(thrust, case["start_position"], case["start_velocity"], case["gravity"], T)
        scale_r = np.linalg.norm(case["end_position"] - case["start_position"]) + case["accel_max"] * T**2
        scale_v = np.linalg.norm(case["end_velocity"] - case["start_velocity"]) + case["accel_max"] * T
        # DOP853 at rtol 1e-12 resolves the thrust's fast turns to about 1e-10 of the motion;
        # the brief asks for 1e-7 relative to the problem's scale.
        assert np.linalg.norm(r - case["end_position"]) <= 1e-7 * scale_r, case
        assert np.linalg.norm(v - case["end_velocity"]) <= 1e-7 * scale_v, case


@pytest.mark.parametrize(
    "case",
    [
        # The paper's drone, a random-looking move with velocities.
        dict(
            start_position=(0, 0, 0), start_velocity=(2, -1, 0), end_position=(8, 6, 3),
            end_velocity=(0, 3, 1), **PAPER,
        ),
        # Agile drone, hover to hover.
        dict(
            start_position=(0, 0, 0), start_velocity=(0, 0, 0), end_position=(5, -4, 2),
            end_velocity=(0, 0, 0), accel_max=29.43, gravity=(0, 0, -9.81),
        ),
        # The published TOP-UAV case, zero gravity.
        dict(
            start_position=(0.1, 2.0, 4.3), start_velocity=(0.1, -1.9, -0.4), end_position=(3.6, 0.4, 2.6),
            end_velocity=(0.1, -1.8, 0.6), accel_max=1.0, gravity=G0,
        ),
    ],
)
def test_minimum_against_discretised_convex_reference(case):
    """T ≤ T_ref (the reference's piecewise-constant thrust is feasible, so its first time is an
    upper bound) and T ≥ T_ref (1 − 1e-4) (with N = 300 pieces the reference sits 2e-6 to 4e-5
    above the exact time, math.md)."""
    seg = _solve(case)
    t_ref = min_time_reference(
        case["start_position"], case["start_velocity"], case["end_position"], case["end_velocity"],
        case["accel_max"], case["gravity"], N=300,
    )
    # 1e-9 relative: the reference's own bisection tolerance.
    assert seg.duration <= t_ref * (1 + 1e-9)
    assert seg.duration >= t_ref * (1 - 1e-4)


@pytest.mark.slow
def test_minimum_against_convex_reference_many_random_cases():
    rng = np.random.default_rng(7)
    for _ in range(40):
        case = _random_case(rng)
        seg = _solve(case)
        t_ref = min_time_reference(
            case["start_position"], case["start_velocity"], case["end_position"], case["end_velocity"],
            case["accel_max"], case["gravity"], N=300,
        )
        assert t_ref * (1 - 1e-4) <= seg.duration <= t_ref * (1 + 1e-9), case


def test_published_top_uav_case_beats_per_axis_planners():
    seg = tofly.steer(
        (0.1, 2.0, 4.3), (0.1, -1.9, -0.4), (3.6, 0.4, 2.6), (0.1, -1.8, 0.6), accel_max=1.0, gravity=G0
    )
    # pmm_uav_planner needs 6.945 s with a per-axis split; the per-axis lower bound is 3.547 s.
    assert 3.547 < seg.duration < 6.945


@pytest.mark.parametrize("distance", [1e-3, 1.0, 1e3])
def test_rest_to_rest_zero_gravity_closed_form(distance):
    seg = tofly.steer((0, 0, 0), (0, 0, 0), (distance, 0, 0), (0, 0, 0), accel_max=2.0, gravity=G0)
    # Closed form 2 sqrt(d/a); the solver stops at gauge 1 ± 1e-13, i.e. T to ~1e-13.
    assert seg.duration == pytest.approx(closed_form_rest_to_rest_1d(distance, 2.0), rel=1e-12)


def test_start_equals_goal_is_zero_time():
    seg = tofly.steer((1, 2, 3), (4, 5, 6), (1, 2, 3), (4, 5, 6), **PAPER)
    assert seg.duration == 0.0
    s = seg.sample([0.0])
    np.testing.assert_array_equal(s.position[0], (1, 2, 3))


def test_hamiltonian_stays_zero_along_the_arc():
    seg = tofly.steer((0, 0, 0), (1, 2, 0), (6, -3, 2), (0, 0, -1), **PAPER)
    # The costates are scaled so that H(0) = 0; H(t) for t > 0 combines the sampled state with the
    # linear costate, so it stays zero only if sampling and costates agree: rounding of O(1) terms.
    t = np.linspace(0, seg.duration, 11)[1:]
    np.testing.assert_allclose(seg.hamiltonian(t), 0.0, atol=1e-12)


def test_sensitivities_match_central_finite_differences():
    base = dict(
        start_position=np.array([0.0, 0.0, 0.0]), start_velocity=np.array([1.0, 2.0, 0.0]),
        end_position=np.array([6.0, -3.0, 2.0]), end_velocity=np.array([0.0, 0.0, -1.0]), **PAPER,
    )
    sens = _solve(base).sensitivities
    h = 1e-5
    for key, grad in [
        ("start_position", sens.start_position), ("start_velocity", sens.start_velocity),
        ("end_position", sens.end_position), ("end_velocity", sens.end_velocity),
    ]:
        for i in range(3):
            plus, minus = dict(base), dict(base)
            plus[key] = base[key].copy()
            minus[key] = base[key].copy()
            plus[key][i] += h
            minus[key][i] -= h
            fd = (_solve(plus).duration - _solve(minus).duration) / (2 * h)
            # T is accurate to ~1e-13 s, so the quotient carries ~1e-8 of rounding; h² truncation is
            # ~1e-10 here.
            assert fd == pytest.approx(grad[i], abs=1e-7), (key, i)
    plus, minus = dict(base, accel_max=10.5 + h), dict(base, accel_max=10.5 - h)
    fd = (_solve(plus).duration - _solve(minus).duration) / (2 * h)
    assert fd == pytest.approx(sens.accel_max, abs=1e-7)
    for i in range(3):
        gp, gm = np.array(PAPER["gravity"]), np.array(PAPER["gravity"])
        gp[i] += h
        gm[i] -= h
        fd = (_solve(dict(base, gravity=gp)).duration - _solve(dict(base, gravity=gm)).duration) / (2 * h)
        assert fd == pytest.approx(sens.gravity[i], abs=1e-7), ("gravity", i)


def test_infeasible_when_thrust_cannot_beat_gravity():
    with pytest.raises(tofly.InfeasibleError, match="gravity"):
        tofly.steer((0, 0, 0), (0, 0, 0), (0, 0, 10), (0, 0, 0), accel_max=5.0, gravity=(0, 0, -9.81))


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        (((0, 0, np.nan), (0, 0, 0), (1, 1, 1), (0, 0, 0)), PAPER, "start_position must be finite"),
        (((0, 0, 0), (0, np.inf, 0), (1, 1, 1), (0, 0, 0)), PAPER, "start_velocity must be finite"),
        (((0, 0), (0, 0, 0), (1, 1, 1), (0, 0, 0)), PAPER, "start_position must be a sequence of 3"),
        (((0, 0, 0), (0, 0, 0), (1, 1, 1), (0, 0, 0, 0)), PAPER, "end_velocity must be a sequence of 3"),
        (((0, 0, 0), (0, 0, 0), (1, 1, 1), (0, 0, 0)), {"accel_max": 0.0}, "accel_max must be"),
        (((0, 0, 0), (0, 0, 0), (1, 1, 1), (0, 0, 0)), {"accel_max": -1.0}, "accel_max must be"),
        (((0, 0, 0), (0, 0, 0), (1, 1, 1), (0, 0, 0)), {"accel_max": float("nan")}, "accel_max must be"),
        (((0, 0, 0), (0, 0, 0), (1, 1, 1), (0, 0, 0)), {"accel_max": 5.0, "gravity": (0, 0)}, "gravity"),
    ],
)
def test_bad_input_is_a_clear_value_error(args, kwargs, match):
    with pytest.raises(tofly.InvalidInputError, match=match) as info:
        tofly.steer(*args, **kwargs)
    assert isinstance(info.value, ValueError) and isinstance(info.value, tofly.ToflyError)


def test_sample_times_outside_the_segment_are_rejected():
    seg = tofly.steer((0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0, 0), **PAPER)
    for bad in ([-0.1], [seg.duration * 1.01], [np.nan], [[0.0, 0.1]]):
        with pytest.raises(tofly.InvalidInputError):
            seg.sample(bad)


def test_exceptions_are_importable_from_their_module():
    for cls in (tofly.ToflyError, tofly.InvalidInputError, tofly.InfeasibleError, tofly.SolverError):
        assert getattr(importlib.import_module(cls.__module__), cls.__name__) is cls
        assert issubclass(cls, tofly.ToflyError)


def test_steer_many_matches_single_solves_and_isolates_bad_rows():
    rng = np.random.default_rng(3)
    b = 50
    r0, v0 = rng.uniform(-10, 10, (b, 3)), rng.uniform(-3, 3, (b, 3))
    rf, vf = rng.uniform(-10, 10, (b, 3)), rng.uniform(-3, 3, (b, 3))
    r0[7, 1] = np.nan  # invalid row
    amax = np.full(b, 10.5)
    amax[11] = 5.0  # cannot hover
    rf[11], vf[11], r0[11], v0[11] = (0, 0, 10), (0, 0, 0), (0, 0, 0), (0, 0, 0)
    res = tofly.steer_many(r0, v0, rf, vf, accel_max=amax, gravity=(0, 0, -9.8))
    assert res.status[7] == tofly.SteerStatus.INVALID_INPUT and np.isnan(res.duration[7])
    assert res.status[11] == tofly.SteerStatus.INFEASIBLE and "gravity" in res.message(11)
    for i in range(b):
        if i in (7, 11):
            continue
        assert res.status[i] == tofly.SteerStatus.SOLVED
        single = tofly.steer(r0[i], v0[i], rf[i], vf[i], accel_max=amax[i], gravity=(0, 0, -9.8))
        # The same deterministic code on the same input: identical to the last bit.
        assert res.duration[i] == single.duration
    with pytest.raises(tofly.InvalidInputError, match="shape"):
        tofly.steer_many(r0[:, :2], v0, rf, vf, accel_max=10.5)
    with pytest.raises(tofly.InvalidInputError, match="accel_max"):
        tofly.steer_many(r0, v0, rf, vf, accel_max=np.ones(3))


def test_batch_and_scalar_arguments_of_the_wrong_kind_are_clear_errors():
    ok = np.zeros((2, 3))
    with pytest.raises(tofly.InvalidInputError, match="start_positions"):
        tofly.steer_many(np.zeros(3), ok, ok, ok, accel_max=10.5)
    with pytest.raises(tofly.InvalidInputError, match="progress"):
        tofly.steer_many(ok, ok, ok, ok, accel_max=10.5, progress="yes")
    res = tofly.steer_many(ok, ok, ok + 1.0, ok, accel_max=10.5)
    with pytest.raises(tofly.InvalidInputError, match="out of range"):
        res.segment(-1)
    with pytest.raises(tofly.InvalidInputError, match="accel_max must be a real number"):
        tofly.steer((0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0, 0), accel_max="fast")
    # Data whose squares would overflow is refused rather than solved wrongly.
    with pytest.raises(tofly.InvalidInputError, match="beyond"):
        tofly.steer((0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0, 0), accel_max=1.0, gravity=(0, 0, -1e155))


def test_a_warm_start_hint_gives_the_cold_minimum():
    rng = np.random.default_rng(21)
    for _ in range(50):
        r0, rf = rng.uniform(-10, 10, (2, 3))
        v0, vf = rng.uniform(-4, 4, (2, 3))
        cold = tofly.steer(r0, v0, rf, vf, accel_max=10.5, gravity=(0, 0, -9.8))
        near = tofly.steer(r0, v0, rf + 0.01, vf, accel_max=10.5, gravity=(0, 0, -9.8))
        other = tofly.steer(rf, vf, r0, v0, accel_max=10.5, gravity=(0, 0, -9.8))
        for hint in (near, other):
            warm = tofly.steer(r0, v0, rf, vf, accel_max=10.5, gravity=(0, 0, -9.8), hint=hint)
            # Both stop at a gauge within 1e-13 of one (~1e-12 relative in T); a slower extremal
            # would differ by far more than 1e-10.
            assert warm.duration == pytest.approx(cold.duration, rel=1e-10)
    with pytest.raises(tofly.InvalidInputError, match="hint must be a Segment"):
        tofly.steer(r0, v0, rf, vf, accel_max=10.5, hint="previous")


def test_sample_segments_rejects_bad_indices():
    seg = tofly.steer((0, 0, 0), (0, 0, 0), (5, 0, 0), (0, 0, 0), accel_max=10.5)
    from tofly import _core

    s = _core.sample_segments([seg, seg], np.array([0, 1]), np.array([0.0, seg.duration]))
    np.testing.assert_allclose(s.position[1], (5, 0, 0), atol=1e-9)
    with pytest.raises(tofly.InvalidInputError, match="out of range"):
        _core.sample_segments([seg], np.array([1]), np.array([0.0]))
    with pytest.raises(tofly.InvalidInputError, match="same length"):
        _core.sample_segments([seg], np.array([0, 0]), np.array([0.0]))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        # Complex numbers lost their imaginary part with only a ComplexWarning (issue 13).
        ({"end_position": (1 + 1j, 0, 0)}, "end_position must be a sequence of 3 real numbers"),
        ({"end_position": np.array([1, 0, 0], dtype=complex)}, "end_position"),
        ({"start_velocity": (np.complex64(1), 0, 0)}, "start_velocity"),
        ({"gravity": np.zeros(3, dtype=complex)}, "gravity"),
        # True was taken as 1.0 m/s².
        ({"accel_max": True}, "accel_max must be a real number"),
        ({"accel_max": np.bool_(True)}, "accel_max must be a real number"),
        ({"accel_max": 10.5 + 0j}, "accel_max must be a real number"),
        ({"end_position": (True, 0, 0)}, "end_position"),
        # A hint that is not a Segment gave a TypeError.
        ({"hint": 5}, "hint must be a Segment"),
    ],
)
def test_complex_boolean_and_foreign_arguments_are_invalid_input(kwargs, match):
    args = {
        "start_position": (0, 0, 0),
        "start_velocity": (0, 0, 0),
        "end_position": (1, 0, 0),
        "end_velocity": (0, 0, 0),
        "accel_max": 10.5,
    } | kwargs
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way to the error
        with pytest.raises(tofly.InvalidInputError, match=match):
            tofly.steer(
                args.pop("start_position"),
                args.pop("start_velocity"),
                args.pop("end_position"),
                args.pop("end_velocity"),
                **args,
            )


@pytest.mark.parametrize(
    "times", [[0.1 + 1j], np.array([0.1], dtype=complex), "a", True, [True, False], None]
)
def test_sample_times_must_be_real_numbers(times):
    seg = tofly.steer((0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0, 0), accel_max=10.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(tofly.InvalidInputError, match="times must be"):
            seg.sample(times)


def test_a_climb_with_no_thrust_margin_is_refused_not_answered_wrongly():
    # Issue 13: accel_max = nextafter(9.81, 10) returned T 9.7 % below the analytic minimum with the end
    # point 36 m off the goal, and no error. The analytic minimum of this rest-to-rest climb: up at
    # a − g for t1, down at a + g for t2 with t1 (a − g) = t2 (a + g), h = ½ (a − g) t1 (1 + (a−g)/(a+g)).
    g, h = 9.81, 100.0
    for a in (np.nextafter(9.81, 10.0), 9.81 + 1e-12):
        with pytest.raises(tofly.PrecisionError, match="thrust margin over gravity"):
            tofly.steer((0, 0, 0), (0, 0, 0), (0, 0, h), (0, 0, 0), accel_max=a, gravity=(0, 0, -g))
    # With a margin of 1e-3 the same climb is solved, and T matches the closed form to 1e-10: the solve
    # stops at a gauge 1e-13 from one, which near hover moves T by ~1e-13/√margin ≈ 3e-12 of itself.
    a = g * (1 + 1e-3)
    up, dn = a - g, a + g
    t1 = np.sqrt(2 * h / (up * (1 + up / dn)))
    seg = tofly.steer((0, 0, 0), (0, 0, 0), (0, 0, h), (0, 0, 0), accel_max=a, gravity=(0, 0, -g))
    assert seg.duration == pytest.approx(t1 * (1 + up / dn), rel=1e-10)
    assert issubclass(tofly.PrecisionError, tofly.SolverError)


def test_steer_many_refuses_complex_and_boolean_rows():
    # Issue 13: complex rows were cast to their real part with only a ComplexWarning.
    ok = np.zeros((2, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for bad in (ok.astype(complex), ok.astype(bool), [[0, 0, 1j], [0, 0, 0]]):
            with pytest.raises(tofly.InvalidInputError, match=r"start_positions must be a \(B, 3\)"):
                tofly.steer_many(bad, ok, ok + 1, ok, accel_max=10.5)
        for amax in (True, np.array([10.5, 11.0], dtype=complex)):
            with pytest.raises(tofly.InvalidInputError, match="accel_max must be a real number"):
                tofly.steer_many(ok, ok, ok + 1, ok, accel_max=amax)


@pytest.mark.parametrize("direction", [(0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.6, 0.8), (0.1, 1.0, 0.0)])
def test_goals_beside_the_full_thrust_tip_are_solved(direction):
    # From rest to 10 m along x across gravity, the fastest flight is one constant full thrust,
    # reaching F = √(2 a L) x̂ with a = √(A² − g²): the tip of the reachable set, where a whole
    # family of normals maximises the gauge. Goals a hair beside F used to fail ("the certified
    # iteration did not converge": the gauge's Newton solve hit its step limit on the degenerate
    # maximiser) for 112 of 600 offsets between 2e-7 and 1e-4 m/s.
    A, G = 34.32, 9.8066
    g = np.array([0.0, 0.0, -G])
    a = np.sqrt(A * A - G * G)
    tip = np.array([np.sqrt(2 * a * 10.0), 0.0, 0.0])
    # Reaching x = 10 m from rest takes at least √(2L/a) whatever the end velocity (the fastest
    # flight to a point is that constant full thrust): an independent lower bound.
    t_point = np.sqrt(2 * 10.0 / a)
    e = np.asarray(direction) / np.linalg.norm(direction)
    for delta in np.geomspace(1e-8, 1e-4, 25):
        goal = tip + delta * e
        seg = tofly.steer((0, 0, 0), (0, 0, 0), (10, 0, 0), goal, accel_max=A, gravity=g)
        # Every returned time is a proven lower bound's iterate (a gauge within 1e-13 of one, or
        # within 1e-9 on the tangent path): never below the point's own bound but by rounding.
        assert seg.duration >= t_point * (1 - 1e-12)

        def thrust(t: float, seg: tofly.Segment = seg) -> np.ndarray:
            return seg.sample(t).thrust[0]

        r, v = integrate_thrust(thrust, (0, 0, 0), (0, 0, 0), g, seg.duration, breakpoints=())
        # The solver's own end-state tolerance is 1e-9 of the problem's scales (10 m, ~45 m/s);
        # DOP853 at rtol 1e-12 adds far less.
        np.testing.assert_allclose(r, (10, 0, 0), atol=1e-8)
        np.testing.assert_allclose(v, goal, atol=5e-8)


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_a_goal_that_one_constant_full_thrust_reaches_is_never_solved_slower(gravity):
    # Such a goal is on the tip of the reachable set: reached only tangentially, so a rounding of
    # the data (positions far from the origin, velocities computed in float64) could leave the gauge
    # a hair above one there, or refuse the 1D relaxation's single phase, and the certified iteration
    # then went on to a far slower extremal: 239 of 20,000 such goals came out up to 170 times slower
    # (a verified trajectory, but not the minimum), and 87 of 24,000 more 5 to 50 km out. The constant
    # thrust itself is a trajectory of that duration, so the minimum can only be shorter.
    rng = np.random.default_rng(20261224)
    g = np.array([0.0, 0.0, -gravity])
    for k in range(400):
        a = rng.uniform(max(1.0, 1.2 * gravity), 40.0)
        # Near the origin and 50 km out, where the rounding of the positions alone lifts the gauge
        # at the tip above 1 + 1e-11.
        t, r0, v0, r1, v1 = _constant_thrust_goal(rng, a, g, 500.0 * (1.0 if k % 2 else 100.0))
        seg = tofly.steer(r0, v0, r1, v1, accel_max=a, gravity=g)
        # 1e-9: the solver's end-state tolerance; a slower extremal is longer by factors.
        assert seg.duration <= t * (1 + 1e-9), (k, seg.duration, t)
        if k % 20 == 0:
            # The solver verifies to 1e-9 of the problem's scales; DOP853 adds far less.
            _assert_flies_to(seg, r0, v0, r1, v1, g, t, a, tol=1e-8)


def test_a_hint_never_lifts_a_goal_on_the_tip_past_its_minimum():
    # A hint's costate lifts the solver's lower bound to the first root of its certificate φ_λ. On a
    # goal that one constant full thrust reaches (as on a survey row flown at 60 m/s), φ_λ touches zero
    # there only tangentially, and its rounding kept it a hair above: the bound went on to the next
    # root, and the answer was a verified but far slower extremal (490 of 20,000 seeded tip goals,
    # hinted with their own cold answers, came out slower, one 3,000 times; the optimiser's polish hints
    # every segment so). The constant thrust is a trajectory of duration t, so the minimum is ≤ t.
    rng = np.random.default_rng(20261226)
    g = np.array([0.0, 0.0, -9.8])
    for k in range(3000):
        a = float(rng.choice([10.5, 20.0, 34.32]))
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        v0 = rng.normal(size=3) * rng.choice([1.0, 10.0, 60.0])
        t = rng.uniform(0.05, 2.0)
        r0 = rng.normal(size=3) * 100.0
        acc = a * d + g
        r1, v1 = r0 + v0 * t + 0.5 * acc * t * t, v0 + acc * t
        cold = tofly.steer(r0, v0, r1, v1, accel_max=a, gravity=g)
        warm = tofly.steer(r0, v0, r1, v1, accel_max=a, gravity=g, hint=cold)
        # 1e-9: the solver's end-state tolerance; a slower extremal is longer by factors.
        assert cold.duration <= t * (1 + 1e-9), (k, cold.duration, t)
        assert warm.duration <= t * (1 + 1e-9), (k, warm.duration, t)
        if k % 100 == 0:
            _assert_flies_to(warm, r0, v0, r1, v1, g, t, a, tol=1e-8)


def test_a_hint_never_leaves_the_sliver_of_times_a_goal_beside_the_tip_is_reachable_in():
    # Leg 14 of a 39-waypoint row climbing at 12° (benches/bench_random_plans.py, plan 84), flown at
    # 65 m/s: its goal is 4e-7 m off the tip, reachable within about 1e-11 of T* = 0.149 s and then
    # not before 14.66 s. Hinted with its own answer, the lifted bound rounded past that sliver and
    # the answer was 14.66 s; the optimiser's polish then refused the plan's minimum. The cold answer,
    # checked here by DOP853, is a trajectory of its duration, so no minimum is longer.
    r0 = np.array([136.8975017097033, 0.0, 79.30996461345156])
    r1 = np.array([146.67589468896784, 0.0, 81.40353351441237])
    v0 = np.array([64.42511233569459, -1.211267104687638e-18, 13.793517695957348])
    v1 = np.array([66.68633606405668, 2.0274019931128255e-18, 14.27763645549385])
    g = np.array([0.0, 0.0, -9.8])
    # The velocity bound: no time below the smallest root of ‖Δv − g T‖ = A T matches the end velocity.
    dv = v1 - v0
    quad = np.polynomial.Polynomial([dv @ dv, -2.0 * (dv @ g), g @ g - 20.0**2])
    lower = min(r.real for r in quad.roots() if r.real > 0)
    cold = tofly.steer(r0, v0, r1, v1, accel_max=20.0, gravity=g)
    _assert_flies_to(cold, r0, v0, r1, v1, g, cold.duration, 20.0, tol=1e-8)
    warm = tofly.steer(r0, v0, r1, v1, accel_max=20.0, gravity=g, hint=cold)
    # Both within 1e-6 of the bound, which the flown cold answer shows to be within that of T*: the
    # slower extremal is 98 times longer. (1e-6: the goal sits 4e-7 m off the tip, and the time to
    # reach it is that far from the bound at most; the solver's own tolerance is 1e-9.)
    # (1e-12 below: the rounding of the bound's root.)
    assert lower * (1 - 1e-12) <= cold.duration <= lower * (1 + 1e-6), (lower, cold.duration)
    assert warm.duration <= lower * (1 + 1e-6), (lower, warm.duration)


def test_a_goal_just_inside_the_tip_is_solved_at_its_minimum_not_a_loop_later():
    # A braking leg of a 42-waypoint row at 99 m/s (the pmm drone): 4e-9 inside the tip, reachable at
    # T* = 0.1024 s. The gauge stayed 1e-11 above one through T* (its rounding there), the iteration
    # went on to a loop at 11.54 s, and its tangent candidate at T* was tried with an unconverged
    # normal only. The witness: the extremal thrust A (b + a (T − t)) / ‖…‖, integrated here by DOP853,
    # reaches the goal at T.
    r0, r1 = np.array([260.0, 0.0, 20.0]), np.array([270.0, 0.0, 20.0])
    v0 = np.array([99.33140397893982, 4.625327752239824e-17, -4.4377642685888515e-5])
    v1 = np.array([95.96326927270196, -3.0527726655799556e-17, 1.1075807782981064e-5])
    a = np.array([0.008611631263795555, 2.770934370029637e-17, -0.0025648547109535383])
    b = np.array([-0.005278336309462924, -1.8496278668441437e-18, 0.00157378460821522])
    t, accel, g = 0.10240934199607331, 34.32, np.array([0.0, 0.0, -9.8066])

    def witness(s: float) -> np.ndarray:
        w = b + a * (t - s)
        return accel * w / np.linalg.norm(w)

    r, v = integrate_thrust(witness, r0, v0, g, t)
    # DOP853 at its tolerances: ~1e-12 m; 1e-9 of the leg and of the speed is the solver's own.
    assert np.linalg.norm(r - r1) <= 1e-9 * 10.0 and np.linalg.norm(v - v1) <= 1e-9 * 100.0
    for hint in (None, tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g)):
        seg = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g, hint=hint)
        # 1e-9: the solver's end-state tolerance; the loop is 113 times longer.
        assert seg.duration <= t * (1 + 1e-9), seg.duration
        _assert_flies_to(seg, r0, v0, r1, v1, g, t, accel, tol=1e-8)


def test_a_hinted_solve_that_fails_verification_gets_the_cold_answer():
    # A goal just inside the tip (a turning extremal, benches/bench_tip_hints.py's kind): hinted with its
    # own cold answer, the run converged at the same time with a normal a hair less accurate, whose end
    # velocity missed by 2.6e-8 m/s against 2.1e-8 allowed: a SolverError for a goal the cold solve
    # answers. The witness, integrated here by DOP853, reaches the goal at t.
    r0 = np.array([-56.07978336217818, 118.74595809019605, -47.382595968952536])
    v0 = np.array([0.8804974910147185, 0.9818411614533733, 0.7133981060430145])
    a = np.array([-7.187112811130469e-07, -1.7637405721757617e-07, 1.3519801521373256e-07])
    b = np.array([0.6090440228728989, 0.7355324488796597, 0.2967446627117102])
    t, accel, g = 0.5311492178392357, 20.0, np.array([0.0, 0.0, -9.8])

    def witness(s: float) -> np.ndarray:
        w = b + a * (t - s)
        return accel * w / np.linalg.norm(w)

    # The goal as the sweep drew it (its own DOP853 run, at rtol 1e-13): the failure hangs on its last bits.
    r1 = np.array([-53.893876304634986, 121.3425428718433, -47.54888580660323])
    v1 = np.array([7.3503614970480085, 8.79539145648932, -1.3395494959430052])
    r, v = integrate_thrust(witness, r0, v0, g, t)
    # DOP853 here against the sweep's: both ~1e-12; 1e-9 of the leg and the speed is the solver's own.
    assert np.linalg.norm(r - r1) <= 1e-9 * 3.4 and np.linalg.norm(v - v1) <= 1e-9 * 11.5
    cold = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g)
    warm = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g, hint=cold)
    for seg in (cold, warm):
        # 1e-9: the solver's end-state tolerance, and DOP853's error is far below it.
        assert seg.duration <= t * (1 + 1e-9), seg.duration
        _assert_flies_to(seg, r0, v0, r1, v1, g, t, accel, tol=1e-8)


@pytest.mark.parametrize(
    "r0, v0, r1, v1, a, b, t, accel",
    [
        (
            [114.99656357813576, -174.84482807333956, 55.84981602016471],
            [3.2315048699501703, -7.3712946520857745, 1.52704786216606],
            [116.57232783683195, -175.56383385206536, 52.510073242813476],
            [3.215050106086399, 4.429794621777859, -15.19015606064442],
            [5.053606779641542e-07, -6.682649535977168e-07, 5.243864080415177e-07],
            [-0.0009808565111507784, 0.7033659232714213, -0.7108272757154479],
            0.48887013170964827,
            34.32,
        ),
        (
            [4.439550021333591, -42.972447137209265, 32.72898028577549],
            [17.041781905801045, 10.086881689828303, -3.2769622813453823],
            [12.898091724465953, -40.40413628304548, 29.53296067001073],
            [16.94685642263099, 0.23326460751505174, -9.565482158890603],
            [-2.623780041789134e-07, 1.8209639476368045e-07, -3.0258891072600335e-07],
            [-0.00953582132538378, -0.9898604302569024, -0.14172295764367357],
            0.49772760388821646,
            20.0,
        ),
    ],
)
def test_a_certified_answer_whose_costate_misses_by_a_hair_is_corrected(r0, v0, r1, v1, a, b, t, accel):
    # Two goals just inside the tip (turning extremals with costates a of 1e-6, benches/bench_tip_hints.py's
    # kind, as its sweep drew them): the certified iteration stopped at their minimum time, but its normal,
    # ill-conditioned there, missed the end state by 1.4 and 2.3 times the tolerance: a SolverError for
    # goals that the witness, integrated here by DOP853, reaches at t.
    r0, v0, r1, v1, a, b = (np.array(x) for x in (r0, v0, r1, v1, a, b))
    g = np.array([0.0, 0.0, -9.8])

    def witness(s: float) -> np.ndarray:
        w = b + a * (t - s)
        return accel * w / np.linalg.norm(w)

    r, v = integrate_thrust(witness, r0, v0, g, t)
    # DOP853 here against the sweep's: both ~1e-12; 1e-9 of the leg and the speed is the solver's own.
    leg, speed = np.linalg.norm(r1 - r0) + np.linalg.norm(v0) * t, np.linalg.norm(v1) + accel * t
    assert np.linalg.norm(r - r1) <= 1e-9 * leg and np.linalg.norm(v - v1) <= 1e-9 * speed
    cold = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g)
    warm = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g, hint=cold)
    for seg in (cold, warm):
        # 1e-9: the solver's end-state tolerance, and DOP853's error is far below it.
        assert seg.duration <= t * (1 + 1e-9), seg.duration
        _assert_flies_to(seg, r0, v0, r1, v1, g, t, accel, tol=1e-8)


def test_a_correction_that_would_overshoot_is_cut_back():
    # A turning goal whose costate line nearly passes through the origin at the start (b ~ 6e-5 a), where the
    # end state is strongly nonlinear in the costates: the full Gauss-Newton step raised the velocity's miss
    # (3.5e-8 -> 5.8e-8 m/s against 3.1e-8 allowed), and the goal raised SolverError in every build until the
    # correction's steps were halved until they lower the miss (found by the second review's sweep). The
    # answer must exist and, integrated by DOP853, reach the goal; its generator's witness flies 1.2254041 s.
    r0, v0 = np.array([-84.0076182229216, 81.94584109606583, -70.03393785908601]), np.array(
        [1.3597741140169581, 0.46155021520792716, -0.5261417364658093]
    )
    r1, v1 = np.array([-79.51428837057234, 88.5560068599655, -64.58461348710179]), np.array(
        [5.973855674828867, 10.32699723407735, 9.420063943280457]
    )
    g, accel = np.array([0.0, 0.0, -9.8]), 20.0
    seg = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g)
    # 1e-9: the solver's end-state tolerance and the witness's time's rounding.
    assert seg.duration <= 1.2254041329856789 * (1 + 1e-9), seg.duration
    _assert_flies_to(seg, r0, v0, r1, v1, g, seg.duration, accel, tol=1e-8)


def test_a_hint_that_flies_the_goal_never_gets_a_far_slower_answer():
    # A goal 1e-9 of the leg off the tip (benches/bench_tip_hints.py --seed 21, goal 9956): one constant full
    # thrust d reaches the unmoved goal in t, so T* is within rounding of t. Hinted with its own cold answer,
    # the run's first root rounded past the sliver of times in which the goal is reachable and it answered
    # 7.98 s, 9.5 times t. The witness here is the constant thrust itself.
    r0 = np.array([83.00442638641415, -48.82671442371173, 11.99921703337106])
    v0 = np.array([7.322894398003778, 36.22786500191095, -61.79602745176771])
    r1 = np.array([88.18301909523045, -30.41192068528403, -44.50198945329664])
    v1 = np.array([5.025993717513961, 7.68410849898763, -72.93692229453242])
    d = np.array([-0.07979598460603851, -0.9916306672955763, -0.10149492854169186])
    t, accel, g = 0.838714013420645, 34.32, np.array([0.0, 0.0, -9.8])
    r, v = integrate_thrust(lambda s: accel * d, r0, v0, g, t)
    # The goal is the constant thrust's end moved by 1e-9 of the leg (DOP853 ~1e-12 m).
    assert np.linalg.norm(r - r1) <= 2e-9 * np.linalg.norm(r1 - r0) and np.linalg.norm(v - v1) <= 1e-9 * 80
    cold = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g)
    warm = tofly.steer(r0, v0, r1, v1, accel_max=accel, gravity=g, hint=cold)
    for seg in (cold, warm):
        # 1e-6 of t: the sweep's "slower" threshold, far above the solver's rounding at the tip (1e-9).
        assert seg.duration <= t * (1 + 1e-6), seg.duration
        _assert_flies_to(seg, r0, v0, r1, v1, g, t, accel, tol=1e-8)


def _constant_thrust_goal(rng: np.random.Generator, a: float, g: np.ndarray, extent: float) -> tuple:
    """A random goal that one constant full thrust ``a`` reaches in ``t``: (t, r0, v0, r1, v1)."""
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    v0 = rng.normal(size=3) * rng.uniform(0.0, 30.0)
    t = rng.uniform(0.05, 3.0)
    r0 = rng.uniform(-extent, extent, 3)
    acc = a * d + g
    return t, r0, v0, r0 + v0 * t + 0.5 * acc * t * t, v0 + acc * t


def _assert_flies_to(seg, r0, v0, r1, v1, g, t: float, a: float, tol: float) -> None:
    """DOP853 integration of the segment's thrust reaches (r1, v1) to ``tol`` of the problem's scales."""

    def thrust(s: float) -> np.ndarray:
        return seg.sample(s).thrust[0]

    r, v = integrate_thrust(thrust, r0, v0, g, seg.duration)
    scale = np.linalg.norm(r1 - r0) + np.linalg.norm(v0) * t
    assert np.linalg.norm(r - r1) <= tol * max(scale, 1.0)
    assert np.linalg.norm(v - v1) <= tol * max(np.linalg.norm(v1) + a * t, 1.0)


def test_below_hover_a_goal_that_one_constant_full_thrust_reaches_is_solved():
    # A drone that cannot hover (accel_max < |g|) reaches a given end velocity only within a window
    # of times [t1, t2], the roots of ‖Δv − g t‖ = A t. One constant full thrust d reaches its goal
    # at a root, on the tip of the reachable set: 16 of 20,000 such goals were reported unreachable
    # "at any time" and 12 failed verification, for the iteration's start had rounded just past the
    # root. The constant thrust is a trajectory of that duration, so the minimum can only be shorter,
    # and no time below t1 can match the end velocity (an independent lower bound, computed here).
    rng = np.random.default_rng(20261225)
    g = np.array([0.0, 0.0, -9.81])
    for k in range(3000):
        a = rng.uniform(1.0, 9.5)
        t, r0, v0, r1, v1 = _constant_thrust_goal(rng, a, g, 500.0)
        seg = tofly.steer(r0, v0, r1, v1, accel_max=a, gravity=g)
        dv = v1 - v0
        qa, qb, qc = g @ g - a * a, -2 * dv @ g, dv @ dv
        t1 = (-qb - np.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
        # 1e-9: the solver's end-state tolerance, as a fraction of the time; the window's root is
        # computed here in float64 to about 1e-12 of it.
        assert t1 * (1 - 1e-9) <= seg.duration <= t * (1 + 1e-9), (k, seg.duration, t1, t)
        if k % 100 == 0:
            # The solver verifies to 1e-9 of the problem's scales (more near hover, up to 1e-7);
            # DOP853 adds far less.
            _assert_flies_to(seg, r0, v0, r1, v1, g, t, a, tol=1e-7)
