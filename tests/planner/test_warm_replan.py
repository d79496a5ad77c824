"""Warm replanning: ``plan(..., hint=previous)`` from the vehicle's state now.

The independent check is Bellman's principle of optimality, not the optimiser's own output. The rest
of a plan, flown from its state at time ``t``, is a feasible flight through the remaining waypoints.
So the replan's optimum is at most ``previous.duration − t``. And if the previous plan was optimal,
it is exactly that, which a cold plan can also be compared against.
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from cases import PMM_TRACK_DIR, PMM_TRACKS, load_pmm_track
from tofly.survey import zigzag

PMM = {"accel_max": 34.32, "gravity": (0.0, 0.0, -9.8066)}
# Relative tolerance on the remaining time. The new start state is the previous plan sampled at t,
# exact to ~1e-13 relative, and every segment is solved to ~1e-12 relative of its data's scale.
# 1e-9 is the bound ("the same total to 1e-9") and leaves three orders of margin.
REL = 1e-9


def _replan_problem(prev: tofly.Trajectory, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The waypoints ahead of time ``t`` with the state at ``t`` in front, and that state's velocity."""
    s = prev.sample(t)
    k = int(np.searchsorted(prev.waypoint_times, t, side="right"))  # the next waypoint
    return np.vstack([s.position, prev.waypoints[k:]]), s.velocity[0]


def _track(name: str) -> np.ndarray:
    path = PMM_TRACK_DIR / f"{name}.yaml"
    if not path.exists():
        pytest.skip(f"{path} not found")
    return load_pmm_track(path)


@pytest.mark.parametrize("name", sorted(PMM_TRACKS))
@pytest.mark.parametrize("fraction", [0.0005, 0.3, 0.7])
def test_a_warm_replan_flies_the_rest_of_the_optimal_plan(name, fraction):
    prev = tofly.plan(_track(name), **PMM)
    assert prev.optimizer.converged
    t = fraction * prev.duration
    wp, v = _replan_problem(prev, t)
    warm = tofly.plan(wp, start_velocity=v, hint=prev, **PMM)
    cold = tofly.plan(wp, start_velocity=v, **PMM)
    remaining = prev.duration - t
    assert warm.optimizer.init == "hint" and warm.optimizer.converged
    assert warm.duration == pytest.approx(remaining, rel=REL)
    # Never worse than a cold plan. A cold plan from a flying start can converge to a slower
    # stationary point (eight at 0.7: 4.10 s against 2.61 s), which the hint avoids.
    assert warm.duration <= cold.duration * (1 + 1e-12)


def test_a_hint_that_does_not_help_still_gives_at_least_the_cold_plan():
    # A plan for a weaker drone as the hint: its velocities are only a guess for this one.
    wp = zigzag(4, 3)
    weak = tofly.plan(wp, accel_max=12.0, gravity=(0.0, 0.0, -9.8))
    new = tofly.plan(wp, accel_max=20.0, gravity=(0.0, 0.0, -9.8), hint=weak)
    cold = tofly.plan(wp, accel_max=20.0, gravity=(0.0, 0.0, -9.8))
    assert new.duration <= cold.duration * (1 + 1e-12)
    assert new.optimizer.converged


def test_hint_errors_name_the_problem():
    wp = zigzag(3, 2)
    prev = tofly.plan(wp, accel_max=10.5, gravity=(0.0, 0.0, -9.8))
    nlp = tofly.plan(wp, accel_max=10.5, gravity=(0.0, 0.0, -9.8), method="nlp")
    with pytest.raises(tofly.InvalidInputError, match="does not end with these waypoints"):
        tofly.plan(wp[::-1], accel_max=10.5, hint=prev)
    with pytest.raises(tofly.InvalidInputError, match="ExactTrajectory"):
        tofly.plan(wp, accel_max=10.5, hint=nlp)
    with pytest.raises(tofly.InvalidInputError, match="ExactTrajectory"):
        tofly.plan(wp, accel_max=10.5, hint=[1, 2, 3])
    with pytest.raises(tofly.InvalidInputError, match="method='optimal'"):
        tofly.plan(wp, accel_max=10.5, hint=prev, method="pmp")


def test_hint_segments_of_the_wrong_count_or_without_init_are_refused():
    from tofly import _core

    wp = zigzag(3, 2)
    prev = tofly.plan(wp, accel_max=10.5, gravity=(0.0, 0.0, -9.8))
    kw = {"accel_max": 10.5, "gravity": (0.0, 0.0, -9.8), "speed_caps": np.full(len(wp), np.inf)}
    segs = list(prev.segments)
    with pytest.raises(tofly.InvalidInputError, match="needs 5 segments"):
        _core.optimize_velocities(
            wp, (0, 0, 0), (0, 0, 0), init=prev.waypoint_velocities, hint_segments=segs[1:], **kw
        )
    with pytest.raises(tofly.InvalidInputError, match="need init"):
        _core.optimize_velocities(wp, (0, 0, 0), (0, 0, 0), hint_segments=segs, **kw)
    # The previous plan's own segments for its own problem: every one is reused, and the plan is the
    # same, bit for bit, with no iteration.
    same = _core.optimize_velocities(
        wp, (0, 0, 0), (0, 0, 0), init=prev.waypoint_velocities, hint_segments=segs, **kw
    )
    assert [s.duration for s in same.segments] == [s.duration for s in segs] and same.iterations == 0
