"""Tests of the paper's waypoint NLP (Problem 2 with gravity), checked against independent integrations.

Every plan is re-flown here by code that shares nothing with ``tofly.nlp``: a per-piece loop of the
closed-form constant-acceleration solution, and scipy's ``solve_ivp`` on ``r' = v, v' = u + g``.

Tolerances, and why:
- IPOPT runs with ``tol = 1e-9`` on constraints that ``tofly.nlp`` scales per segment, so a waypoint is
  missed by about ``1e-9`` of the segment's length. Tests allow ``1e-6`` of it (``REL``), a thousand
  times looser, as solver suites do (solver 1e-8, tests 1e-6).
- Thrust norms may exceed ``accel_max`` by IPOPT's bound relaxation (1e-8) plus ``tol``; tests allow
  ``accel_max * (1 + 1e-6)`` as the brief asks. Speed caps likewise get a relative ``1e-6``.
- Times with a closed-form optimum are compared at ``1e-6`` relative: the objective converges to
  ``tol`` and the constraint error moves it by a comparable relative amount.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from cases import PMM_TRACK_DIR, PMM_TRACKS, load_pmm_track
from scipy.integrate import solve_ivp
from tofly.errors import InvalidInputError
from tofly.nlp import NlpResult, NlpSettings, solve_waypoint_nlp
from tofly.survey import zigzag

G = (0.0, 0.0, -9.8)
A_PAPER = 10.5  # the paper's drone: 10.5 N on 1 kg
REL = 1e-6  # relative position / velocity tolerance of a re-flown plan (see the module docstring)
THRUST_REL = 1e-6  # relative slack on ||u|| <= accel_max and on the speed caps


# --------------------------------------------------------------------------------------------------
# Independent re-flight


def fly_exact(res: NlpResult, r0: np.ndarray, v0: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fly the whole plan from (r0, v0), piece after piece, with the closed form of constant acceleration.

    Returns positions and velocities at each waypoint time, shape (N, 3) each.
    """
    r, v = np.array(r0, float), np.array(v0, float)
    rs, vs = [r.copy()], [v.copy()]
    for seg_dt, seg_u in zip(res.piece_durations, res.thrust, strict=True):
        for h, u in zip(seg_dt, seg_u, strict=True):
            a = u + g
            r = r + v * h + 0.5 * a * h * h
            v = v + a * h
        rs.append(r.copy())
        vs.append(v.copy())
    return np.array(rs), np.array(vs)


def fly_ivp(res: NlpResult, r0: np.ndarray, v0: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fly the plan with an adaptive Runge-Kutta integrator, restarted at each thrust switch."""
    y = np.concatenate([r0, v0]).astype(float)
    rs, vs = [y[:3].copy()], [y[3:].copy()]
    for seg_dt, seg_u in zip(res.piece_durations, res.thrust, strict=True):
        for h, u in zip(seg_dt, seg_u, strict=True):
            if h <= 0:
                continue
            acc = u + g
            sol = solve_ivp(
                lambda _t, s, acc=acc: np.concatenate([s[3:], acc]),
                (0.0, h),
                y,
                method="DOP853",
                rtol=1e-12,
                atol=1e-12 * (1.0 + np.abs(y)),
                max_step=h / 4,
            )
            assert sol.success
            y = sol.y[:, -1]
        rs.append(y[:3].copy())
        vs.append(y[3:].copy())
    return np.array(rs), np.array(vs)


def assert_valid_plan(
    res: NlpResult,
    waypoints: np.ndarray,
    accel_max: float,
    g: tuple[float, float, float] = G,
    v_start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    v_end: tuple[float, float, float] = (0.0, 0.0, 0.0),
    caps: np.ndarray | None = None,
    use_ivp: bool = False,
) -> None:
    """Check a plan against an independent re-flight: every waypoint hit, end velocity, bounds."""
    w = np.asarray(waypoints, float)
    g = np.asarray(g, float)
    n = len(w)
    assert res.success, res.status
    assert res.piece_durations.shape[0] == n - 1
    p = res.piece_durations.shape[1]
    assert res.thrust.shape == (n - 1, p, 3)
    assert res.waypoint_velocities.shape == (n, 3)
    assert res.segment_durations.shape == (n - 1,)
    np.testing.assert_array_equal(res.waypoints, w)
    assert np.all(res.piece_durations >= 0)
    # sums of the same floats in another order: rounding only
    np.testing.assert_allclose(res.segment_durations, res.piece_durations.sum(axis=1), rtol=1e-12)
    assert math.isclose(res.total_time, float(res.piece_durations.sum()), rel_tol=1e-12)
    assert np.max(np.linalg.norm(res.thrust, axis=-1)) <= accel_max * (1 + THRUST_REL)

    seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
    # Per segment, from the reported waypoint state: position error relative to the segment's length,
    # velocity error relative to sqrt(length * accel_max), the natural speed of the segment.
    for i in range(n - 1):
        one = dataclasses.replace(
            res, piece_durations=res.piece_durations[i : i + 1], thrust=res.thrust[i : i + 1]
        )
        rs, vs = fly_exact(one, w[i], res.waypoint_velocities[i], g)
        assert np.linalg.norm(rs[1] - w[i + 1]) <= REL * seg[i], f"segment {i} misses waypoint {i + 1}"
        assert np.linalg.norm(vs[1] - res.waypoint_velocities[i + 1]) <= REL * math.sqrt(seg[i] * accel_max)

    # The whole flight from the start state: errors may add up along the path, so the tolerance is
    # relative to the path's length (and its natural speed).
    fly = fly_ivp if use_ivp else fly_exact
    rs, vs = fly(res, w[0], np.asarray(v_start, float), g)
    path = float(seg.sum())
    assert np.max(np.linalg.norm(rs - w, axis=1)) <= REL * path
    speed_scale = math.sqrt(path * accel_max) + float(np.linalg.norm(v_start))
    assert np.linalg.norm(vs[-1] - np.asarray(v_end, float)) <= REL * speed_scale
    np.testing.assert_allclose(res.waypoint_velocities[0], v_start, rtol=0, atol=1e-12 * (1 + speed_scale))
    np.testing.assert_allclose(res.waypoint_velocities[-1], v_end, rtol=0, atol=1e-12 * (1 + speed_scale))
    if caps is not None:
        speed = np.linalg.norm(res.waypoint_velocities, axis=1)
        assert np.all(speed <= np.asarray(caps) * (1 + THRUST_REL) + 1e-12)


def bang_bang_time(d: np.ndarray, accel_max: float, g: np.ndarray) -> float:
    """Rest-to-rest time along the straight line ``d``, accelerating then braking at the largest rates.

    The largest acceleration along a unit ``e`` with ``||a e - g|| <= accel_max`` is
    ``e.g + sqrt((e.g)^2 + accel_max^2 - |g|^2)``; braking uses ``-e``.
    """
    dist = float(np.linalg.norm(d))
    e = d / dist
    eg = float(e @ g)
    root = math.sqrt(eg * eg + accel_max**2 - float(g @ g))
    acc, dec = eg + root, -eg + root
    return math.sqrt(2 * dist * (1 / acc + 1 / dec))


# --------------------------------------------------------------------------------------------------
# The paper's survey


def test_zigzag_survey_matches_the_reported_nlp_time():
    w = zigzag(5, 4, 10.0, 8.0, 10.0)
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    assert_valid_plan(res, w, A_PAPER, use_ivp=True)
    # math.md reports 29.219 s for this NLP with one switching point. The figure is rounded to 1 ms
    # (1.7e-5 relative) and came from another implementation, whose IPOPT may stop in a slightly
    # different local optimum; 1e-3 relative covers both and still rejects a worse extremal (a bad
    # start gave 29.33 s, 4e-3 above).
    assert res.total_time == pytest.approx(29.219, rel=1e-3)


def test_more_switching_points_are_never_slower():
    w = zigzag(5, 4, 10.0, 8.0, 10.0)
    times = []
    for k in (1, 2, 3, 4):
        res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, settings=NlpSettings(switching_points=k))
        assert_valid_plan(res, w, A_PAPER)
        assert res.piece_durations.shape == (len(w) - 1, k + 1)
        times.append(res.total_time)
    # More pieces contain the plans with fewer pieces, so the optimum cannot grow. IPOPT is local, so
    # allow 1e-4 relative for a neighbouring local optimum; the observed steps are about 1e-3 down.
    for a, b in zip(times, times[1:], strict=False):
        assert b <= a * (1 + 1e-4), times
    # Every plan with thrust bounded by accel_max is at least as slow as the true minimum time, which
    # math.md places near 29.02 s; allow 0.5 % below it for the unproven tail of that estimate.
    assert min(times) >= 29.02 * (1 - 5e-3)


# --------------------------------------------------------------------------------------------------
# Cases with a closed-form optimum


@pytest.mark.parametrize(
    "d",
    [(10.0, 0.0, 0.0), (0.0, 0.0, 7.0), (0.0, 0.0, -7.0), (6.0, -3.0, 4.0), (3.0, 4.0, -12.0)],
    ids=["horizontal", "up", "down", "diagonal-up", "diagonal-down"],
)
def test_two_waypoints_one_switch_is_bang_bang_along_the_chord(d):
    # With two constant pieces, rest to rest, both accelerations must be parallel to the chord (the
    # end conditions force it), so the best K = 1 plan is the straight bang-bang.
    w = np.array([(1.0, 2.0, 3.0), np.add((1.0, 2.0, 3.0), d)])
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    assert_valid_plan(res, w, A_PAPER, use_ivp=True)
    expected = bang_bang_time(np.asarray(d), A_PAPER, np.asarray(G))
    assert res.total_time == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("k", [1, 3])
def test_vertical_climb_is_bang_bang_for_every_k(k):
    # A vertical rest-to-rest move is a 1D bang-bang in continuous time (math.md), so extra pieces
    # cannot beat it: the NLP must return the bang-bang time for any K.
    w = np.array([(0.0, 0.0, 0.0), (0.0, 0.0, 25.0)])
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, settings=NlpSettings(switching_points=k))
    assert_valid_plan(res, w, A_PAPER)
    assert res.total_time == pytest.approx(bang_bang_time(w[1] - w[0], A_PAPER, np.asarray(G)), rel=1e-6)


@pytest.mark.parametrize("k", [1, 2])
def test_collinear_waypoints_without_gravity_fly_one_bang_bang(k):
    # Without gravity, the fastest rest-to-rest flight through points on a line, in order, is the
    # bang-bang over the whole length: it passes the inner points on the way, and needs one switch.
    w = np.outer([0.0, 1.5, 4.0, 4.5, 9.0, 12.0], (0.6, 0.0, 0.8)) + (5.0, -2.0, 1.0)
    res = solve_waypoint_nlp(
        w, accel_max=4.0, gravity=(0.0, 0.0, 0.0), settings=NlpSettings(switching_points=k)
    )
    assert_valid_plan(res, w, 4.0, g=(0.0, 0.0, 0.0))
    assert res.total_time == pytest.approx(2 * math.sqrt(12.0 / 4.0), rel=1e-6)
    # Inner velocities are along the line.
    unit = np.array([0.6, 0.0, 0.8])
    v = res.waypoint_velocities
    np.testing.assert_allclose(v - np.outer(v @ unit, unit), 0.0, atol=1e-6 * math.sqrt(12.0 * 4.0))


def test_collinear_vertical_waypoints_with_gravity():
    # Straight up through inner points: again one bang-bang over the whole climb.
    w = np.array([(0.0, 0.0, z) for z in (0.0, 2.0, 3.0, 7.0, 15.0)])
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    assert_valid_plan(res, w, A_PAPER)
    assert res.total_time == pytest.approx(bang_bang_time(w[-1] - w[0], A_PAPER, np.asarray(G)), rel=1e-6)


def test_collinear_horizontal_waypoints_with_gravity():
    # No closed form here (the optimum may leave the line); the plan must still be valid.
    w = np.array([(x, 0.0, 5.0) for x in (0.0, 3.0, 5.0, 11.0, 20.0)])
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, settings=NlpSettings(switching_points=2))
    assert_valid_plan(res, w, A_PAPER)
    # It cannot beat the straight bang-bang of a drone with gravity switched off (it has less thrust
    # to spend sideways) ...
    assert res.total_time >= 2 * math.sqrt(20.0 / A_PAPER)
    # ... and it should beat stopping at every waypoint.
    rest = sum(bang_bang_time(b - a, A_PAPER, np.asarray(G)) for a, b in zip(w, w[1:], strict=False))
    assert res.total_time < rest


# --------------------------------------------------------------------------------------------------
# Speed caps, boundary velocities, random paths, scale


def test_scalar_speed_cap_is_active_and_respected():
    w = zigzag(5, 4, 10.0, 8.0, 10.0)
    free = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    cap = 1.0
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, speed_cap=cap)
    assert_valid_plan(res, w, A_PAPER, caps=np.full(len(w), cap))
    assert np.max(np.linalg.norm(free.waypoint_velocities, axis=1)) > 2 * cap  # the cap binds
    speed = np.linalg.norm(res.waypoint_velocities[1:-1], axis=1)
    # Most inner waypoints are flown at the cap: an active constraint holds to IPOPT's tolerance.
    assert np.sum(speed >= cap * (1 - 1e-6)) >= len(speed) // 2
    assert res.total_time > free.total_time


def test_per_waypoint_caps_with_stops_and_no_caps():
    w = zigzag(4, 3, 12.0, 6.0, 5.0)
    n = len(w)
    caps = np.full(n, np.inf)
    caps[3] = 0.0  # a stop: the velocity there must be exactly zero
    caps[5] = 0.5
    caps[8] = 2.0
    caps[-1] = 0.0
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, speed_cap=caps, settings=NlpSettings(2))
    assert_valid_plan(res, w, A_PAPER, caps=caps)
    np.testing.assert_array_equal(res.waypoint_velocities[3], 0.0)
    assert np.linalg.norm(res.waypoint_velocities[5]) == pytest.approx(0.5, rel=1e-6)  # binding cap


def test_moving_start_and_end_velocities():
    w = np.array([(0.0, 0.0, 10.0), (20.0, 5.0, 12.0), (35.0, -5.0, 8.0), (50.0, 0.0, 10.0)])
    v0, vf = (6.0, 0.0, 1.0), (0.0, -4.0, 0.0)
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, start_velocity=v0, end_velocity=vf)
    assert_valid_plan(res, w, A_PAPER, v_start=v0, v_end=vf, use_ivp=True)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_3d_path(seed):
    rng = np.random.default_rng(seed)
    w = rng.uniform(-30.0, 30.0, size=(10, 3))
    v0 = rng.normal(size=3) * 2.0
    caps = np.where(rng.random(10) < 0.4, rng.uniform(0.5, 4.0, size=10), np.inf)
    caps[0] = max(caps[0], float(np.linalg.norm(v0)))
    k = 1 + seed % 3
    res = solve_waypoint_nlp(
        w,
        accel_max=15.0,
        gravity=(0.0, 0.0, -9.81),
        start_velocity=v0,
        speed_cap=caps,
        settings=NlpSettings(switching_points=k),
    )
    assert_valid_plan(res, w, 15.0, g=(0.0, 0.0, -9.81), v_start=v0, caps=caps, use_ivp=True)


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_scale_millimetres_to_kilometres(scale):
    # Positions times s at the same thrust: times grow by sqrt(s) (r = a t^2 / 2), and IPOPT must
    # converge on the scaled problem as on the unit one.
    w = zigzag(4, 3, 10.0, 8.0, 10.0)
    base = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    res = solve_waypoint_nlp(w * scale, accel_max=A_PAPER, gravity=G)
    assert_valid_plan(res, w * scale, A_PAPER)
    assert res.total_time == pytest.approx(base.total_time * math.sqrt(scale), rel=1e-6)


# --------------------------------------------------------------------------------------------------
# Failure, progress, results


def test_failure_is_reported_not_faked():
    w = zigzag(5, 4, 10.0, 8.0, 10.0)
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, settings=NlpSettings(max_iter=2))
    assert not res.success
    assert res.status == "Maximum_Iterations_Exceeded"


def test_thrust_below_weight_cannot_hold_altitude():
    # accel_max < |g|: a horizontal rest-to-rest move needs an average vertical thrust of |g|, which the
    # bound forbids, so no plan exists. IPOPT must say so rather than return one.
    w = np.array([(0.0, 0.0, 0.0), (10.0, 0.0, 0.0)])
    res = solve_waypoint_nlp(w, accel_max=8.0, gravity=G, settings=NlpSettings(max_iter=300))
    assert not res.success
    assert res.status != "Solve_Succeeded"


def test_progress_reports_every_iteration():
    calls = []
    w = zigzag(4, 3, 10.0, 8.0, 10.0)
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G, progress=lambda *a: calls.append(a))
    assert res.success
    assert len(calls) >= res.iterations + 1  # IPOPT reports iteration 0 too
    assert [c[0] for c in calls] == list(range(len(calls)))
    it, obj, inf_pr = calls[-1]
    assert isinstance(it, int) and isinstance(obj, float) and isinstance(inf_pr, float)
    assert obj == pytest.approx(res.total_time, rel=1e-9)  # the last iterate is the answer
    assert 0.0 <= inf_pr <= 1e-8  # converged: constraints hold to about IPOPT's tol
    # The same problem without a callback gives the same answer.
    plain = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    assert plain.total_time == pytest.approx(res.total_time, rel=1e-12)


def test_progress_exception_propagates():
    class Stop(Exception):
        pass

    def boom(it: int, obj: float, inf: float) -> None:
        if it == 3:
            raise Stop

    with pytest.raises(Stop):
        solve_waypoint_nlp(zigzag(3, 2, 10.0, 8.0, 10.0), accel_max=A_PAPER, gravity=G, progress=boom)
    # The cached solver still works afterwards, with and without a callback.
    assert solve_waypoint_nlp(zigzag(3, 2, 10.0, 8.0, 10.0), accel_max=A_PAPER, gravity=G).success


def test_results_are_frozen_and_deterministic():
    w = zigzag(3, 2, 10.0, 8.0, 10.0)
    a = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    b = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    assert a.total_time == b.total_time
    np.testing.assert_array_equal(a.thrust, b.thrust)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.total_time = 0.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        NlpSettings().tol = 1.0  # type: ignore[misc]
    assert a.solve_seconds > 0 and a.iterations > 0


# --------------------------------------------------------------------------------------------------
# Bad input


def test_duplicate_consecutive_waypoints_are_rejected():
    w = np.array([(0.0, 0.0, 0.0), (5.0, 0.0, 0.0), (5.0, 0.0, 0.0), (9.0, 1.0, 0.0)])
    with pytest.raises(InvalidInputError, match="waypoints 1 and 2 coincide"):
        solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    # A revisit that is not consecutive is fine.
    ok = solve_waypoint_nlp(np.array([(0, 0, 0), (5, 0, 0), (0, 0, 0)]), accel_max=A_PAPER, gravity=G)
    assert ok.success


W2 = np.array([(0.0, 0.0, 0.0), (10.0, 0.0, 0.0)])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"waypoints": [(0.0, 0.0, 0.0)]}, "at least 2 waypoints"),
        ({"waypoints": np.zeros((3, 2))}, "shape"),
        ({"waypoints": [(0, 0, 0), (1, np.nan, 0)]}, "NaN"),
        ({"waypoints": [(0, 0, 0), (1, np.inf, 0)]}, "NaN or inf"),
        ({"waypoints": "abc"}, "waypoints"),
        ({"accel_max": 0.0}, "accel_max"),
        ({"accel_max": -3.0}, "accel_max"),
        ({"accel_max": float("nan")}, "accel_max"),
        ({"accel_max": float("inf")}, "accel_max"),
        ({"accel_max": True}, "accel_max"),
        ({"accel_max": "10"}, "accel_max"),
        ({"gravity": (0.0, -9.8)}, "gravity"),
        ({"gravity": (0.0, 0.0, np.nan)}, "gravity"),
        ({"start_velocity": (0.0, 0.0, np.inf)}, "start_velocity"),
        ({"end_velocity": np.zeros(4)}, "end_velocity"),
        ({"speed_cap": -1.0}, "speed_cap"),
        ({"speed_cap": np.nan}, "speed_cap"),
        ({"speed_cap": np.ones(3)}, "speed_cap"),
        ({"speed_cap": [1.0, -1.0]}, "speed_cap"),
        ({"speed_cap": 1.0, "start_velocity": (2.0, 0.0, 0.0)}, "start_velocity"),
        ({"speed_cap": [np.inf, 0.5], "end_velocity": (0.0, 1.0, 0.0)}, "end_velocity"),
        ({"settings": {"switching_points": 2}}, "NlpSettings"),
        ({"progress": 42}, "progress"),
    ],
)
def test_bad_inputs_raise_invalid_input(kwargs, match):
    args = {"waypoints": W2, "accel_max": A_PAPER, "gravity": G} | kwargs
    waypoints = args.pop("waypoints")
    with pytest.raises(InvalidInputError, match=match):
        solve_waypoint_nlp(waypoints, **args)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"switching_points": 0},
        {"switching_points": 1.5},
        {"switching_points": True},
        {"tol": 0.0},
        {"tol": float("nan")},
        {"max_iter": 0},
        {"print_level": 13},
    ],
)
def test_bad_settings_raise_invalid_input(kwargs):
    with pytest.raises(InvalidInputError):
        NlpSettings(**kwargs)


def test_numpy_scalars_are_accepted():
    a = solve_waypoint_nlp(W2, accel_max=np.array(A_PAPER), gravity=np.array(G), speed_cap=np.float32(3.0))
    b = solve_waypoint_nlp(W2, accel_max=A_PAPER, gravity=G, speed_cap=3.0)
    assert a.success and a.total_time == b.total_time


def test_module_does_not_need_the_native_core():
    # tofly.nlp must work before (and without) the compiled tofly._core.
    import ast

    import tofly.nlp

    tree = ast.parse(Path(tofly.nlp.__file__).read_text())
    imported = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    imported += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert not [name for name in imported if "_core" in name]


def test_invalid_input_error_is_a_value_error():
    with pytest.raises(ValueError):
        solve_waypoint_nlp(W2, accel_max=-1.0)


# --------------------------------------------------------------------------------------------------
# Slow: the public tracks and a seeded random harness


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PMM_TRACKS))
def test_pmm_tracks_are_flown_no_slower_than_pmm(name):
    path = PMM_TRACK_DIR / f"{name}.yaml"
    if not path.exists():
        pytest.skip(f"{path} not found")
    w = load_pmm_track(path)
    g = (0.0, 0.0, -9.8066)
    res = solve_waypoint_nlp(w, accel_max=34.32, gravity=g)
    assert_valid_plan(res, w, 34.32, g=g)
    # pmm's per-axis bang-bang is a feasible plan under the same norm bound, not an optimum; with one
    # switch per segment the NLP beat it by 2-5 % on every track. 1e-3 guards against a worse local
    # optimum, not against rounding.
    assert res.total_time <= PMM_TRACKS[name] * (1 + 1e-3)


@pytest.mark.slow
def test_hundred_waypoint_survey():
    w = zigzag(10, 10, 20.0, 20.0, 10.0)
    res = solve_waypoint_nlp(w, accel_max=A_PAPER, gravity=G)
    assert_valid_plan(res, w, A_PAPER, use_ivp=True)


def random_case(rng: np.random.Generator, case: int) -> dict:
    """One random problem. Degenerate regimes are drawn on purpose, by the case number.

    Scales from mm to km; gravity from 0 to 0.9 of the thrust in any direction, or exactly zero; paths in
    3D, planar, collinear (with exact reversals), or doubling back on themselves; moving starts and
    ends; speed caps, with stops (cap 0) and a start exactly at its cap; K from 1 to 4.
    """
    n = int(rng.integers(2, 25))
    scale = 10 ** rng.uniform(-3, 3)
    kind = case % 5
    if kind == 2:  # collinear, in both directions along the line
        w = np.outer(rng.normal(size=n).cumsum(), rng.normal(size=3))
    elif kind == 3:  # there and back again: A, B, A, B, ...
        a, b = rng.normal(size=3), rng.normal(size=3)
        w = np.array([a if i % 2 == 0 else b for i in range(n)])
    else:
        w = rng.normal(size=(n, 3))
        if kind == 1:
            w[:, 2] = 0.0  # planar
    w = w * scale
    amax = 10 ** rng.uniform(-1, 2)
    if case % 7 == 0:
        g = np.zeros(3)
    else:
        g = rng.normal(size=3)
        g *= amax * rng.uniform(0.0, 0.9) / np.linalg.norm(g)
    v_nat = math.sqrt(scale * amax)  # the natural speed of a unit segment
    v0 = rng.normal(size=3) * v_nat if case % 3 == 0 else np.zeros(3)
    vf = rng.normal(size=3) * v_nat if case % 4 == 0 else np.zeros(3)
    caps = None
    if case % 6 == 0:
        caps = np.where(rng.random(n) < 0.5, rng.uniform(0.1, 2.0, n) * v_nat, np.inf)
        caps[rng.random(n) < 0.15] = 0.0
        caps[0] = float(np.linalg.norm(v0))  # the start sits exactly at its cap
        caps[-1] = max(caps[-1], float(np.linalg.norm(vf)))
    return {
        "waypoints": w,
        "accel_max": amax,
        "gravity": g,
        "start_velocity": v0,
        "end_velocity": vf,
        "speed_cap": caps,
        "settings": NlpSettings(switching_points=int(rng.integers(1, 5))),
    }


def run_harness(seed: int, cases: int) -> None:
    rng = np.random.default_rng(seed)
    failures = []
    for case in range(cases):
        kw = random_case(rng, case)
        res = solve_waypoint_nlp(kw["waypoints"], **{k: v for k, v in kw.items() if k != "waypoints"})
        try:
            assert_valid_plan(
                res,
                kw["waypoints"],
                kw["accel_max"],
                g=tuple(kw["gravity"]),
                v_start=tuple(kw["start_velocity"]),
                v_end=tuple(kw["end_velocity"]),
                caps=kw["speed_cap"],
            )
        except AssertionError as exc:
            with np.printoptions(precision=17):
                failures.append(f"seed {seed} case {case}: {exc}\n  input: {kw!r}")
    assert not failures, "\n".join(failures)


def test_random_harness_quick():
    run_harness(seed=7, cases=30)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(1000, 1004))
def test_random_harness(seed):
    run_harness(seed=seed, cases=75)
