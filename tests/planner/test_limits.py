"""tofly.Limits: steer and plan within speed, climb, descent, tilt, thrust-rate and hover-end limits.

Checked against things the direct method does not use:

- closed forms: a vertical rest-to-rest climb with a speed limit (accelerate at ``A − g``, cruise,
  brake at ``A + g`` with the ball, or coast at ``g`` with a 90° tilt), and a horizontal move in zero
  gravity (accelerate and brake at ``A``): 1D problems whose optimum is textbook;
- an ODE integration (DOP853, tests/reference.py) of the returned thrust, which must reach the goal;
- dense samples of the returned trajectory against every limit (not the Bézier argument the method
  relies on);
- the exact solve, which must be returned untouched when the limits are inactive.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import tofly
from reference import integrate_thrust
from tofly import direct
from tofly.errors import InvalidInputError

G = np.array([0.0, 0.0, -9.81])
A = 15.0
ORIGIN = np.zeros(3)


def accelerate_cruise_brake(distance: float, speed: float, a_up: float, a_down: float) -> float:
    """Textbook 1D minimum time at rest at both ends with a speed limit that is reached."""
    d1, d3 = speed**2 / (2 * a_up), speed**2 / (2 * a_down)
    assert d1 + d3 < distance, "the case must reach the speed limit"
    return speed / a_up + speed / a_down + (distance - d1 - d3) / speed


def dense_limits(traj: tofly.Trajectory, lim: tofly.Limits, gravity: np.ndarray, n: int = 20001) -> dict:
    """The largest speed, climb, descent and tilt and the thrust norm on ``n`` samples."""
    s = traj.sample(np.linspace(0.0, traj.duration, n))
    up = -gravity / np.linalg.norm(gravity) if np.any(gravity) else np.array([0.0, 0.0, 1.0])
    u = s.thrust
    un = np.linalg.norm(u, axis=1)
    cos_tilt = np.divide(u @ up, un, out=np.ones_like(un), where=un > 0)
    return {
        "speed": float(np.max(np.linalg.norm(s.velocity, axis=1))),
        "climb": float(np.max(s.velocity @ up)),
        "descent": float(-np.min(s.velocity @ up)),
        "tilt": math.degrees(math.acos(float(np.clip(np.min(cos_tilt), -1, 1)))),
        "thrust": float(np.max(un)),
    }


def check_dense(traj: tofly.Trajectory, lim: tofly.Limits, gravity: np.ndarray) -> None:
    """Every limit on dense samples, with the verifier's own relative slack of 1e-7 (LIMIT_RTOL)."""
    got = dense_limits(traj, lim, gravity)
    tol = 1 + 1e-7
    assert got["thrust"] <= lim.accel_max * tol
    if lim.max_speed is not None:
        assert got["speed"] <= lim.max_speed * tol
    if lim.max_climb is not None:
        assert got["climb"] <= lim.max_climb * tol
    if lim.max_descent is not None:
        assert got["descent"] <= lim.max_descent * tol
    if lim.max_tilt is not None:
        # The cone as the verifier reads it: u·e ≥ ‖u‖ (cos θ − 1e-7) − 1e-7 A. The absolute part lets
        # a coasting node's rounding-size thrust point anywhere (its angle means nothing), and the
        # ramps next to it then start at that direction with a thrust of the same tiny size.
        s = traj.sample(np.linspace(0.0, traj.duration, 20001))
        up = -gravity / np.linalg.norm(gravity)
        u = s.thrust
        short = u @ up - np.linalg.norm(u, axis=1) * (math.cos(math.radians(lim.max_tilt)) - 1e-7)
        assert np.min(short) >= -1e-7 * lim.accel_max * (1 + 1e-9)
        # Above a tenth of A the slack turns the thrust by at most 1e-6/sin θ rad (5e-5° at 30°).
        big = np.linalg.norm(u, axis=1) > 0.1 * lim.accel_max
        cos_big = (u[big] @ up) / np.linalg.norm(u[big], axis=1)
        assert math.degrees(math.acos(min(1.0, float(np.min(cos_big))))) <= lim.max_tilt + 1e-3
    if lim.max_thrust_rate is not None and isinstance(traj, tofly.RampThrustTrajectory):
        assert np.max(np.linalg.norm(traj.piece_jerk, axis=1)) <= lim.max_thrust_rate * tol


def check_reaches(traj: tofly.Trajectory, goal: np.ndarray, goal_velocity: np.ndarray) -> None:
    """DOP853 on the sampled thrust from the start state reaches the goal. Tolerance 1e-6 of the
    trajectory's length scale: the integrator's rtol is 1e-12, and the ramps' kinks are given to it as
    breakpoints, so its error is far smaller; 1e-6 leaves room for nothing but a wrong trajectory."""
    start = traj.sample(0.0)
    breaks = traj.node_times if isinstance(traj, tofly.RampThrustTrajectory) else ()
    r, v = integrate_thrust(
        lambda t: traj.sample(min(t, traj.duration)).thrust[0],
        start.position[0],
        start.velocity[0],
        traj.gravity,
        traj.duration,
        breakpoints=breaks,
    )
    scale = float(np.linalg.norm(goal - start.position[0])) + 1.0
    assert np.linalg.norm(r - goal) <= 1e-6 * scale
    assert np.linalg.norm(v - goal_velocity) <= 1e-6 * (np.linalg.norm(goal_velocity) + A * traj.duration)


VERTICAL = [
    # (limits, braking deceleration): the ball lets the thrust point down while braking (A + g);
    # a 90° tilt forbids it, so the brake is a coast in free fall (g).
    (tofly.Limits(accel_max=A, max_speed=6.0), 9.81 + A),
    (tofly.Limits(accel_max=A, max_speed=6.0, max_tilt=90.0), 9.81),
    (tofly.Limits(accel_max=A, max_climb=6.0, max_tilt=90.0), 9.81),
]


@pytest.mark.parametrize(("lim", "brake"), VERTICAL, ids=["speed", "speed+tilt90", "climb+tilt90"])
def test_vertical_climb_matches_the_closed_form(lim: tofly.Limits, brake: float) -> None:
    """96 ramps stay within 1e-3 of the textbook time (measured 2.8e-4 to 6.3e-4: the ramps round the
    thrust's two jumps at the cruise's ends) and never below it: the ramps are a restriction of the
    true control set, so a time below the closed form would mean a broken limit. The relaxation's
    proof must sit below the true optimum too, or it would have proved a feasible time infeasible."""
    goal = np.array([0.0, 0.0, 40.0])
    traj = tofly.steer(ORIGIN, ORIGIN, goal, ORIGIN, limits=lim, gravity=G)
    exact = accelerate_cruise_brake(40.0, 6.0, A - 9.81, brake)
    assert traj.method == "direct"
    assert exact * (1 - 1e-9) <= traj.duration <= exact * (1 + 1e-3)
    cert = traj.certificate
    assert cert.lower_bound <= exact
    assert cert.infeasible_at is not None and cert.infeasible_at < exact
    check_dense(traj, lim, G)
    check_reaches(traj, goal, ORIGIN)


def test_horizontal_move_in_zero_gravity_matches_the_closed_form() -> None:
    """Without gravity a straight move accelerates and brakes at A; same bounds as the climb."""
    lim = tofly.Limits(accel_max=A, max_speed=8.0)
    goal = np.array([50.0, 0.0, 0.0])
    traj = tofly.steer(ORIGIN, ORIGIN, goal, ORIGIN, limits=lim, gravity=ORIGIN)
    exact = accelerate_cruise_brake(50.0, 8.0, A, A)
    assert exact * (1 - 1e-9) <= traj.duration <= exact * (1 + 1e-3)
    assert traj.certificate.infeasible_at is not None and traj.certificate.infeasible_at < exact
    check_reaches(traj, goal, ORIGIN)


def test_more_ramps_come_closer_to_the_closed_form() -> None:
    """The restriction converges: 192 ramps are closer to the textbook time than 48."""
    lim = tofly.Limits(accel_max=A, max_speed=6.0)
    goal = np.array([0.0, 0.0, 40.0])
    exact = accelerate_cruise_brake(40.0, 6.0, A - 9.81, A + 9.81)
    gaps = [
        tofly.steer(ORIGIN, ORIGIN, goal, ORIGIN, limits=lim, gravity=G, pieces=k).duration - exact
        for k in (48, 192)
    ]
    assert 0 <= gaps[1] < gaps[0] / 4


def test_inactive_limits_return_the_exact_solve() -> None:
    """Limits that the exact trajectory meets change nothing: the same duration, bit for bit."""
    r1, v1 = np.array([30.0, -10.0, 5.0]), np.array([2.0, 0.0, 0.0])
    seg = tofly.steer(ORIGIN, ORIGIN, r1, v1, accel_max=A, gravity=G)
    top = float(np.max(np.linalg.norm(seg.sample(np.linspace(0, seg.duration, 2001)).velocity, axis=1)))
    lim = tofly.Limits(accel_max=A, max_speed=2 * top, max_climb=100.0, max_descent=100.0)
    traj = tofly.steer(ORIGIN, ORIGIN, r1, v1, limits=lim, gravity=G)
    assert traj.method == "exact"
    assert traj.duration == seg.duration
    assert traj.certificate.lower_bound == seg.duration


ALL = tofly.Limits(
    accel_max=A,
    max_speed=8.0,
    max_climb=2.0,
    max_descent=1.5,
    max_tilt=40.0,
    max_thrust_rate=50.0,
    hover_ends=True,
)
EACH = [
    tofly.Limits(accel_max=A, max_speed=8.0),
    tofly.Limits(accel_max=A, max_climb=2.0),
    tofly.Limits(accel_max=A, max_descent=1.5),
    tofly.Limits(accel_max=A, max_tilt=30.0),
    tofly.Limits(accel_max=A, max_thrust_rate=40.0),
    tofly.Limits(accel_max=A, max_thrust_rate=40.0, hover_ends=True),
    ALL,
]
MOVES = [
    (ORIGIN, ORIGIN, np.array([40.0, 10.0, 6.0]), ORIGIN),  # rest to rest, climbing
    (ORIGIN, np.array([6.0, 0.0, 0.0]), np.array([20.0, 25.0, -5.0]), np.array([0.0, 3.0, 0.0])),  # flying
]


@pytest.mark.parametrize("lim", EACH, ids=["speed", "climb", "descent", "tilt", "rate", "rate+hover", "all"])
@pytest.mark.parametrize("move", range(len(MOVES)), ids=["rest", "flying"])
def test_each_limit_is_met_and_costs_time(lim: tofly.Limits, move: int) -> None:
    """Each limit alone and all together: the goal is reached (ODE), every limit holds on dense
    samples, the time is at least the exact minimum (the lower bound) and the relaxation's proof lies
    below the answer."""
    r0, v0, r1, v1 = MOVES[move]
    seg = tofly.steer(r0, v0, r1, v1, accel_max=A, gravity=G)
    traj = tofly.steer(r0, v0, r1, v1, limits=lim, gravity=G)
    assert traj.duration >= seg.duration * (1 - 1e-12)
    cert = traj.certificate
    # The proven bound: the exact time, or the distance over the top speed, or the drop over the
    # descent rate, whichever is larger (each computed here from the move itself).
    drop = -(r1 - r0)[2]
    bounds = [seg.duration]
    if lim.max_speed is not None:
        bounds.append(float(np.linalg.norm(r1 - r0)) / lim.max_speed)
    if lim.max_descent is not None:
        bounds.append(drop / lim.max_descent)
    if lim.max_climb is not None:
        bounds.append(-drop / lim.max_climb)
    assert cert.lower_bound == pytest.approx(max(bounds), rel=1e-12)
    assert cert.lower_bound <= traj.duration
    if traj.method == "direct" and cert.infeasible_at is not None:
        assert cert.infeasible_at < traj.duration
    check_dense(traj, lim, G)
    check_reaches(traj, r1, v1)


def test_tighter_limits_take_longer() -> None:
    """Halving a bound never shortens the flight (a smaller feasible set); the margin 1e-6 is the
    search's own (the time at which m ≤ 1 − 1e-6, found to 1e-7)."""
    r1 = np.array([40.0, 10.0, 6.0])
    for name, loose in (
        ("max_speed", 10.0),
        ("max_climb", 3.0),
        ("max_tilt", 40.0),
        ("max_thrust_rate", 60.0),
    ):
        t = [
            tofly.steer(
                ORIGIN, ORIGIN, r1, ORIGIN, limits=tofly.Limits(accel_max=A, **{name: b}), gravity=G
            ).duration
            for b in (loose, loose / 2)
        ]
        assert t[1] >= t[0] * (1 - 1e-6), name


def test_the_first_window_of_reachable_times_is_found() -> None:
    """A drone flying at 10 m/s, with a speed limit of 10.5 m/s, must pass a point 5 m ahead at the
    same velocity. It arrives either soon, or only after a detour long enough to turn round and come
    back at speed: the reachable times have a gap, which the relaxation proves (a time in it is
    unreachable). Bisection between the lower bound and a late feasible time would
    converge into the late window; the scan from the lower bound finds the first."""
    lim = tofly.Limits(accel_max=A, max_speed=10.5)
    v = np.array([10.0, 0.0, 0.0])
    r1 = np.array([5.0, 0.0, 0.0])
    traj = tofly.steer(ORIGIN, v, r1, v, limits=lim, gravity=G)
    # Measured on 48 ramps: feasible at 0.5 s, the relaxation's m above 1.2 from 0.7 s to 2 s, feasible
    # again from 3 s. 1.5 s is in the gap, 4 s in the late window.
    gap, late = 1.5, 4.0
    assert direct.relaxed_peak(ORIGIN, v, r1, v, gap, lim, G, 96) > 1 + direct.RELAXED_MARGIN
    assert (
        direct.least_peak(
            direct._two_point_grid(ORIGIN, v, r1, v, late, direct.uniform(96)), lim, G, late
        ).peak
        < 1
    )
    assert traj.duration < gap
    check_reaches(traj, r1, v)
    check_dense(traj, lim, G)


def test_plan_within_limits() -> None:
    """Through waypoints: the direct method's plan passes every waypoint (ODE), meets every limit on
    dense samples, is no faster than the plan without limits and converges."""
    wp = np.array([[0, 0, 0], [20, 5, 2], [40, -5, 0], [60, 0, 3.0]])
    free = tofly.plan(wp, accel_max=A, gravity=G)
    lim = tofly.Limits(accel_max=A, max_speed=8.0, max_tilt=45.0, max_thrust_rate=60.0, hover_ends=True)
    traj = tofly.plan(wp, limits=lim, gravity=G)
    assert traj.method == "direct" and traj.optimizer.converged
    assert traj.duration >= free.duration
    assert traj.certificate.lower_bound <= traj.duration
    check_dense(traj, lim, G)
    # Each waypoint in turn, integrating from the start through every ramp.
    times = traj.waypoint_times
    for i in range(1, len(wp)):
        r, _ = integrate_thrust(
            lambda t: traj.sample(min(t, traj.duration)).thrust[0],
            wp[0],
            ORIGIN,
            G,
            times[i],
            breakpoints=traj.node_times[traj.node_times <= times[i]],
        )
        assert np.linalg.norm(r - wp[i]) <= 1e-6 * 60


def test_plan_with_inactive_limits_is_the_plan() -> None:
    wp = np.array([[0, 0, 0], [20, 5, 2], [40, -5, 0]])
    free = tofly.plan(wp, accel_max=A, gravity=G)
    traj = tofly.plan(wp, limits=tofly.Limits(accel_max=A, max_speed=1e3), gravity=G)
    assert traj.method == "optimal" and traj.duration == free.duration and traj.limits.max_speed == 1e3


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"accel_max": -1.0}, "Limits.accel_max"),
        ({"accel_max": A, "max_speed": float("nan")}, "Limits.max_speed"),
        ({"accel_max": A, "max_tilt": 120.0}, "at most 90"),
        ({"accel_max": A, "max_climb": 0.0}, "Limits.max_climb"),
        ({"accel_max": A, "hover_ends": True}, "needs max_thrust_rate"),
        ({"accel_max": A, "hover_ends": 1}, "True or False"),
        ({"accel_max": A, "max_speed": "fast"}, "Limits.max_speed"),
    ],
)
def test_bad_limits_are_named(kwargs: dict, words: str) -> None:
    with pytest.raises(InvalidInputError, match=words):
        tofly.Limits(**kwargs)


def test_bad_limit_combinations_are_named() -> None:
    lim = tofly.Limits(accel_max=A, max_climb=2.0)
    with pytest.raises(InvalidInputError, match="disagrees"):
        tofly.steer(ORIGIN, ORIGIN, [10, 0, 0], ORIGIN, accel_max=12.0, limits=lim)
    with pytest.raises(InvalidInputError, match="gravity is zero"):
        tofly.steer(ORIGIN, ORIGIN, [10, 0, 10], ORIGIN, limits=lim, gravity=ORIGIN)
    weak = tofly.Limits(accel_max=9.0, max_thrust_rate=10.0, hover_ends=True)
    with pytest.raises((InvalidInputError, tofly.InfeasibleError), match="hover|gravity|reach"):
        tofly.steer(ORIGIN, ORIGIN, [10, 0, 0], ORIGIN, limits=weak, gravity=G)
    with pytest.raises(InvalidInputError, match="method='optimal'"):
        tofly.plan([[0, 0, 0], [10, 0, 0]], limits=lim, method="nlp")
    with pytest.raises(InvalidInputError, match="limits must be"):
        tofly.steer(ORIGIN, ORIGIN, [10, 0, 0], ORIGIN, limits={"accel_max": A})
    with pytest.raises(InvalidInputError, match="accel_max"):
        tofly.steer(ORIGIN, ORIGIN, [10, 0, 0], ORIGIN)


def test_flat_outputs_of_ramps() -> None:
    """The direct method's jerk is each ramp's slope: against central differences of the sampled thrust
    inside the ramps (step 1e-6 s on a linear function: exact up to rounding, ~1e-16 A / 1e-6 = 1e-9),
    and the feasibility report says the limits hold."""
    from tofly import flat

    lim = tofly.Limits(accel_max=A, max_speed=8.0, max_tilt=40.0, max_thrust_rate=50.0, hover_ends=True)
    traj = tofly.steer(ORIGIN, ORIGIN, np.array([40.0, 10.0, 6.0]), ORIGIN, limits=lim, gravity=G)
    mids = (traj.node_times[:-1] + traj.node_times[1:]) / 2
    fo = flat.flat_outputs(traj, mids)
    h = 1e-6
    fd = (traj.sample(mids + h).thrust - traj.sample(mids - h).thrust) / (2 * h)
    np.testing.assert_allclose(fo.jerk, fd, atol=1e-6 * lim.max_thrust_rate)
    report = flat.feasibility(traj)
    assert all(report.within(lim).values())
    # The exact solve breaks them, and the report says which.
    seg = tofly.steer(ORIGIN, ORIGIN, np.array([40.0, 10.0, 6.0]), ORIGIN, accel_max=A, gravity=G)
    verdict = flat.feasibility(seg).within(lim)
    assert not verdict["max_speed"] and not verdict["max_tilt"]


def test_steer_many_with_limits_row_by_row() -> None:
    """Each row as steer gives it (the same function per row: the batch adds only the bookkeeping), a
    bad row gets its status and message, the others are unspoilt."""
    lim = tofly.Limits(accel_max=A, max_speed=8.0)
    p0 = np.zeros((3, 3))
    v0 = np.array([[0.0, 0.0, 0.0], [9.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # row 1 starts above max_speed
    p1 = np.array([[30.0, 0.0, 0.0], [30.0, 0.0, 0.0], [0.0, 20.0, 5.0]])
    v1 = np.zeros((3, 3))
    res = tofly.steer_many(p0, v0, p1, v1, limits=lim, gravity=G)
    assert len(res) == 3
    assert list(res.status) == [
        tofly.BatchStatus.SOLVED,
        tofly.BatchStatus.INFEASIBLE,
        tofly.BatchStatus.SOLVED,
    ]
    assert np.isnan(res.duration[1]) and "above the limit of 8 m/s" in res.message(1)
    assert res.segment(1) is None and res.message(0) is None
    for i in (0, 2):
        one = tofly.steer(p0[i], v0[i], p1[i], v1[i], limits=lim, gravity=G)
        assert res.duration[i] == one.duration
        check_dense(res.segment(i), lim, G)
    with pytest.raises(InvalidInputError, match="not both"):
        tofly.steer_many(p0, v0, p1, v1, accel_max=A, limits=lim)


def test_segment_extremes_bound_dense_samples_and_refuse_bad_counts() -> None:
    """Segment.extremes (Rust): the sampled maxima plus the margin bound 200,001 numpy samples of the
    same segment; the tilt cosine from 65 samples is the dense minimum (convexity, to 1e-12)."""
    seg = tofly.steer(
        ORIGIN, np.array([3.0, -2.0, 1.0]), np.array([30.0, 20.0, -5.0]), ORIGIN, accel_max=A, gravity=G
    )
    speed, climb, descent, margin, cos_tilt, _ = seg.extremes(65)
    s = seg.sample(np.linspace(0, seg.duration, 200_001))
    assert np.max(np.linalg.norm(s.velocity, axis=1)) <= speed + margin
    assert np.max(s.velocity[:, 2]) <= climb + margin and np.max(-s.velocity[:, 2]) <= descent + margin
    dense_cos = np.min(s.thrust[:, 2] / np.linalg.norm(s.thrust, axis=1))
    assert abs(dense_cos - cos_tilt) <= 1e-12
    for bad in (1, 0, -5, 10**7, 2.5, "65", None):
        with pytest.raises(InvalidInputError, match="samples"):
            seg.extremes(bad)


PMM_LIMITS = {"accel_max": 34.32, "max_speed": 15.0, "max_tilt": 60.0, "max_thrust_rate": 200.0}


def _pmm_track_within_limits(name: str) -> None:
    from cases import PMM_TRACK_DIR, load_pmm_track

    path = PMM_TRACK_DIR / f"{name}.yaml"
    if not path.exists():
        pytest.skip(f"{path} not found")
    wp = load_pmm_track(path)
    g = np.array([0.0, 0.0, -9.8066])
    free = tofly.plan(wp, accel_max=34.32, gravity=g)
    lim = tofly.Limits(**PMM_LIMITS)
    traj = tofly.plan(wp, limits=lim, gravity=g)
    assert traj.method == "direct" and traj.optimizer.converged
    assert free.duration <= traj.duration and traj.certificate.lower_bound <= traj.duration
    check_dense(traj, lim, g)
    pos = traj.sample(traj.waypoint_times).position
    assert np.max(np.linalg.norm(pos - wp, axis=1)) <= 1e-6 * (1 + np.ptp(wp))


@pytest.mark.parametrize("name", ["cuboid", "eight"])
def test_pmm_tracks_within_limits(name: str) -> None:
    """The public pmm tracks at 15 m/s, 60° of tilt and 200 m/s³: every limit on dense samples, every
    waypoint passed, no faster than the plan without limits (the smaller tracks; all under -m slow)."""
    _pmm_track_within_limits(name)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hypotrochoid", "race", "slalom"])
def test_every_pmm_track_within_limits(name: str) -> None:
    _pmm_track_within_limits(name)


def test_review_regressions() -> None:
    """Cases a review found (each failed before its fix): a speed-capped plan whose thrust jumps at
    the waypoints is not within a thrust-rate limit; long slow cruises (the velocity limit binding for
    100 s) meet it; a plan starting exactly at its top speed converges as fast as one just below; a
    zero speed cap at a waypoint; no flight with hover ends; hover ends without room to hover."""
    wp = [[0, 0, 0], [10, 0, 2], [10, 10, 0], [0, 10, 1]]
    rate = tofly.Limits(accel_max=A, max_thrust_rate=1000.0)
    capped = tofly.plan(wp, limits=rate, gravity=G, speed_cap=2.0)
    assert capped.method == "direct"
    assert np.max(np.linalg.norm(capped.piece_jerk, axis=1)) <= 1000.0 * (1 + 1e-7)
    for lim, goal in (
        (tofly.Limits(accel_max=A, max_speed=1.0), [100.0, 0.0, 0.0]),
        (tofly.Limits(accel_max=A, max_climb=0.5), [0.0, 0.0, 50.0]),
        (tofly.Limits(accel_max=A, max_descent=0.5), [0.0, 0.0, -50.0]),
    ):
        traj = tofly.steer(ORIGIN, ORIGIN, goal, ORIGIN, limits=lim, gravity=G)
        check_dense(traj, lim, G)
        assert traj.duration >= 100.0  # the distance over the rate
    top = tofly.Limits(accel_max=A, max_speed=5.0)
    path = [[0, 0, 0], [20, 0, 0], [20, 10, 0]]
    at = tofly.plan(path, limits=top, gravity=G, start_velocity=[5.0, 0, 0])
    below = tofly.plan(path, limits=top, gravity=G, start_velocity=[4.99999, 0, 0])
    assert at.optimizer.converged and abs(at.duration - below.duration) <= 1e-4 * below.duration
    zero_cap = tofly.plan(path, limits=top, gravity=G, speed_cap=[np.inf, 0.0, np.inf])
    assert zero_cap.optimizer.converged and np.linalg.norm(zero_cap.waypoint_velocities[1]) <= 1e-6
    hover = tofly.Limits(accel_max=A, max_thrust_rate=50.0, hover_ends=True)
    assert tofly.steer(ORIGIN, ORIGIN, ORIGIN, ORIGIN, limits=hover, gravity=G).duration == 0.0
    weak = tofly.Limits(accel_max=9.81 * (1 + 1e-6), max_thrust_rate=50.0, hover_ends=True)
    with pytest.raises(InvalidInputError, match="no room to hover"):
        tofly.steer(ORIGIN, ORIGIN, [5.0, 0, 0], ORIGIN, limits=weak, gravity=G)
