"""Tests of :func:`tofly.plan` (paper section III): NLP direct interpolation and the PMP extension.

Checks are independent of tofly's sampling code: SciPy's DOP853 integrates the returned thrust
(``tests/reference.py``), and finite differences of two-point times check the costate jumps.
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from cases import PAPER
from reference import integrate_waypoints, min_time_reference
from tofly.survey import zigzag


@pytest.fixture(scope="module")
def survey_plans(survey_5x4: np.ndarray, paper: dict[str, object]) -> dict[str, tofly.Trajectory]:
    return {m: tofly.plan(survey_5x4, method=m, **paper) for m in ("nlp", "pmp")}


def test_paper_survey_totals_match_math_notes(survey_plans):
    # math.md: NLP with one switching point 29.219 s, PMP with its velocities 29.024 s (5x4 zig-zag,
    # 10 m by 8 m cells), from a prototype and rounded to milliseconds. The NLP optimum is unique, so
    # 1 ms; the PMP figure depends on the prototype's two-point accuracy, and ours (exact, certified)
    # is 1.0 ms lower, so 2 ms, and never above the prototype's.
    assert survey_plans["nlp"].duration == pytest.approx(29.219, abs=1e-3)
    assert survey_plans["pmp"].duration == pytest.approx(29.024, abs=2e-3)
    assert survey_plans["pmp"].duration <= 29.024
    assert survey_plans["pmp"].duration <= survey_plans["nlp"].duration


def test_pmp_segments_are_no_slower_than_nlp_segments(survey_plans):
    nlp, pmp = survey_plans["nlp"], survey_plans["pmp"]
    # Same boundary velocities, and the NLP's pieces are a feasible control for them: the exact
    # minimum time can only be shorter (up to the NLP's 1e-9 solve tolerance) ...
    assert np.all(pmp.segment_durations <= nlp.segment_durations * (1 + 1e-7))
    # ... and a one-switch discretisation is close to optimal, so not by much (paper, Fig. 5).
    assert np.all(pmp.segment_durations >= 0.9 * nlp.segment_durations)


def test_pmp_never_slower_than_nlp_on_a_100_waypoint_survey():
    """The NLP pushes segments to the edge of reachability; the PMP extension must not fall off it
    onto a slower extremal (it once turned a 0.83 s segment into 21.7 s here)."""
    traj = tofly.plan(zigzag(10, 10, 20.0, 20.0), method="pmp", **PAPER)
    # Per segment: the NLP's pieces are feasible for the same boundary velocities (with the 1e-7
    # margin of plan.NLP_MARGIN), so the exact minimum is at most the NLP's time.
    assert np.all(traj.segment_durations <= traj.nlp.segment_durations)
    assert traj.duration <= traj.nlp.total_time


@pytest.mark.parametrize("method", ["nlp", "pmp"])
def test_independent_integration_passes_every_waypoint(survey_plans, method):
    traj = survey_plans[method]
    ends = integrate_waypoints(traj, per_segment=(method == "nlp"))
    for i, (r, v) in enumerate(ends):
        # PMP: velocity continuous by construction, so integrating the whole flight from the start
        # must land on every waypoint; DOP853 at rtol 1e-12 gives ~1e-9 m over 29 s. NLP: per
        # segment, IPOPT's constraint defect (~1e-8 m) dominates. 1e-6 m is the brief's bound.
        assert np.linalg.norm(r - traj.waypoints[i + 1]) <= 1e-6, (method, i)
        assert np.linalg.norm(v - traj.waypoint_velocities[i + 1]) <= 1e-6, (method, i)
    np.testing.assert_allclose(traj.waypoint_velocities[-1], 0.0, atol=1e-9)


def test_thrust_bound_and_sample_shapes(survey_plans):
    for traj in survey_plans.values():
        t = np.linspace(0, traj.duration, 2001)
        s = traj.sample(t)
        assert s.position.shape == (2001, 3)
        assert np.max(np.linalg.norm(s.thrust, axis=1)) <= 10.5 * (1 + 1e-9)
        np.testing.assert_allclose(s.acceleration, s.thrust + np.array(PAPER["gravity"]), atol=1e-12)


def test_costate_jumps_are_the_gradient_of_the_total_time(survey_plans):
    traj = survey_plans["pmp"]
    jumps = traj.costate_jumps
    wp, vel = traj.waypoints, traj.waypoint_velocities
    # Waypoint 1 sits next to a nearly bang-bang segment where T has a third derivative of ~1e5, so
    # the step must be small: at h = 1e-7 the truncation there is ~1e-9, and rounding of T (~1e-13 s)
    # contributes ~1e-6 at most.
    h = 1e-7
    for i in (1, 5, 12):
        for k in range(3):
            dv = np.zeros(3)
            dv[k] = h

            def local(vi: np.ndarray, i: int = i) -> float:
                a = tofly.steer(wp[i - 1], vel[i - 1], wp[i], vi, **PAPER).duration
                b = tofly.steer(wp[i], vi, wp[i + 1], vel[i + 1], **PAPER).duration
                return a + b

            fd = (local(vel[i] + dv) - local(vel[i] - dv)) / (2 * h)
            assert fd == pytest.approx(jumps[i - 1, k], abs=1e-6)


def test_hamiltonian_is_constant_on_each_segment_and_differs_between(survey_plans):
    traj = survey_plans["pmp"]
    h = traj.hamiltonians
    assert h.shape == (19,) and np.all(np.isfinite(h))
    # Independently of the sensitivities: the paper's H = 1 + p·v + q·(u + g) in units scaled by
    # accel_max, with q(t) = −(η − ξ t), p = −ξ and ‖η‖ = 1 from the navigation vectors, on the
    # sampled state. Constant along each segment and equal to the reported value, to rounding.
    a = traj.accel_max
    for i, seg in enumerate(traj.segments):
        eta, xi = seg.navigation_vectors
        t = np.linspace(0.0, seg.duration, 7)
        s = seg.sample(t)
        q = -(eta[None, :] - xi[None, :] * t[:, None])
        hp = 1.0 + (s.velocity / a) @ (-xi) + np.sum(q * (s.acceleration / a), axis=1)
        np.testing.assert_allclose(hp, h[i], rtol=1e-9, atol=1e-9)
    # The paper's Fig. 2: H in its normalisation jumps between segments (it does so even at the
    # optimum, since ‖η‖ = 1 rescales each segment; the optimality measure is the costate jump).
    assert np.ptp(h) > 1e-3
    assert np.all(np.isnan(survey_plans["nlp"].hamiltonians))


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_switching_points(k):
    wp = zigzag(3, 2)
    nlp = tofly.plan(wp, method="nlp", switching_points=k, **PAPER)
    pmp = tofly.plan(wp, method="pmp", switching_points=k, **PAPER)
    assert nlp.nlp.piece_durations.shape == (5, k + 1)
    # PMP with the NLP's velocities is exact per segment: never slower than its own NLP.
    assert pmp.duration <= nlp.duration * (1 + 1e-7)


def test_speed_caps_are_respected_and_active():
    wp = zigzag(4, 2)
    free = tofly.plan(wp, method="pmp", **PAPER)
    cap = 0.5 * float(np.max(np.linalg.norm(free.waypoint_velocities, axis=1)))
    capped = tofly.plan(wp, speed_cap=cap, method="pmp", **PAPER)
    speeds = np.linalg.norm(capped.sample(capped.waypoint_times).velocity, axis=1)
    # IPOPT satisfies the inequality to ~1e-9 relative; verification allows 1e-6.
    assert np.all(speeds <= cap * (1 + 1e-6))
    assert np.any(speeds >= cap * (1 - 1e-4))  # active somewhere
    assert capped.duration > free.duration


def test_two_waypoints_match_the_convex_reference():
    wp = np.array([[0.0, 0.0, 0.0], [12.0, -5.0, 3.0]])
    traj = tofly.plan(wp, **PAPER)
    t_ref = min_time_reference(wp[0], (0, 0, 0), wp[1], (0, 0, 0), 10.5, PAPER["gravity"], N=300)
    # The SOCP with 300 pieces is an upper bound within ~4e-5 of the exact time (math.md).
    assert t_ref * (1 - 1e-4) <= traj.duration <= t_ref * (1 + 1e-9)


def test_collinear_waypoints():
    wp = np.array([[0.0, 0.0, 5.0], [10.0, 0.0, 5.0], [20.0, 0.0, 5.0], [30.0, 0.0, 5.0]])
    traj = tofly.plan(wp, **PAPER)
    assert traj.duration > 0
    ends = integrate_waypoints(traj, per_segment=False)
    for i, (r, _) in enumerate(ends):
        # As in the survey test: DOP853 from the start over the whole flight.
        assert np.linalg.norm(r - wp[i + 1]) <= 1e-6, i


def test_random_3d_path():
    rng = np.random.default_rng(11)
    wp = np.cumsum(rng.uniform(-8, 8, (8, 3)), axis=0)
    traj = tofly.plan(wp, accel_max=20.0, gravity=(0, 0, -9.81))
    ends = integrate_waypoints(traj, per_segment=False)
    assert np.linalg.norm(ends[-1][0] - wp[-1]) <= 1e-6


def test_duplicate_consecutive_waypoints_are_rejected():
    wp = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    with pytest.raises(tofly.InvalidInputError, match="uplicate"):
        tofly.plan(wp, **PAPER)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"waypoints": np.zeros((1, 3))}, "waypoints"),
        ({"waypoints": np.zeros((3, 2))}, "waypoints"),
        ({"waypoints": [[0, 0, 0], [1, np.nan, 0]]}, "waypoints"),
        ({"waypoints": [[0, 0, 0], [1, 0, 0]], "method": "magic"}, "method"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(tofly.InvalidInputError, match=match):
        tofly.plan(**kwargs, **PAPER)


def test_plan_refuses_complex_boolean_and_unrepresentable_numbers():
    import warnings

    wp = [(0, 0, 10), (10, 0, 10), (20, 0, 10)]
    cases = [
        ({"waypoints": np.array(wp, dtype=complex)}, "waypoints must hold real numbers"),
        ({"waypoints": [(0, 0, 10), (10, 0, True), (20, 0, 10)]}, "waypoints must hold real numbers"),
        ({"accel_max": True}, "accel_max"),
        # Issue 13: 1e308 was reported as "end_velocity must be finite" and an altitude of 1e308 as
        # "waypoints coincide"; both are beyond the core's range of ±1e152 and must say so.
        ({"accel_max": 1e308}, "accel_max must be a positive number up to 1e\\+152, got 1e\\+308"),
        ({"waypoints": [(0, 0, 1e308), (10, 0, 10)]}, "within ±1e\\+152 m, got 1e\\+308"),
    ]
    for kwargs, match in cases:
        args = {"waypoints": wp, "accel_max": 10.5} | kwargs
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(tofly.InvalidInputError, match=match):
                tofly.plan(args.pop("waypoints"), **args)


def test_plain_input_takes_the_cheap_checks_with_the_full_checks_result():
    """waypoint_problem's cheap path (float64 arrays and tuples of floats: a real-time loop's input)
    returns what the full checks return for the same values given as lists; any plain input that one
    of the full checks refuses still gets that check's message."""
    from tofly._validate import _plain_problem, waypoint_problem

    wp = np.array([[0.0, 0, 10], [10.0, 0, 10], [20.0, 5, 12]])
    args = (34.32, (0.0, 0.0, -9.8066), np.array([1.0, 0.0, 0.0]), (0.0, 0, 0.0), None)
    fast = _plain_problem(wp, *args)
    assert fast is not None
    full = waypoint_problem(wp.tolist(), 34.32, [0.0, 0.0, -9.8066], [1.0, 0.0, 0.0], [0, 0, 0], None)
    for a, b in zip(fast, full, strict=True):
        np.testing.assert_array_equal(a, b)
        assert type(a) is type(b)
        assert getattr(a, "dtype", None) == getattr(b, "dtype", None)
    assert fast[0] is not wp  # a copy: the caller may change its array after planning
    bad_wp = wp.copy()
    bad_wp[1, 2] = np.nan
    close = wp.copy()
    close[1] = close[0] + 1e-9
    refused = [
        ((bad_wp, *args), "waypoints contain NaN or inf"),
        ((close, *args), "waypoints 0 and 1 are"),
        ((wp, 1e308, *args[1:]), "accel_max must be a positive number"),
        ((wp, 34.32, (0.0, 0.0, np.inf), *args[2:]), "gravity contains NaN or inf"),
        ((wp, 34.32, args[1], (1.0, True, 0.0), *args[3:]), "start_velocity must hold real numbers"),
        ((wp, 34.32, args[1], args[2], (0.0, 0.0, 1e200), None), "end_velocity must have components"),
    ]
    for call, match in refused:
        assert _plain_problem(*call) is None
        with pytest.raises(tofly.InvalidInputError, match=match):
            waypoint_problem(*call)
