"""Limits.tracking and Limits.max_tracking_error (issue 16): validation and what they switch on."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import tofly
from test_tracking import CF
from tofly.errors import InvalidInputError
from tofly.tracking import CHECK_ATOL, CHECK_RTOL


def test_both_or_neither() -> None:
    with pytest.raises(InvalidInputError, match="go together"):
        tofly.Limits(accel_max=12.0, tracking=CF)
    with pytest.raises(InvalidInputError, match="go together"):
        tofly.Limits(accel_max=12.0, max_tracking_error=0.4)


@pytest.mark.parametrize("bound", [0.0, -0.1, float("nan"), float("inf"), "0.4", True])
def test_bound_is_positive(bound: object) -> None:
    with pytest.raises(InvalidInputError, match="max_tracking_error"):
        tofly.Limits(accel_max=12.0, max_thrust_rate=15.0, tracking=CF, max_tracking_error=bound)  # type: ignore[arg-type]


def test_needs_a_thrust_rate() -> None:
    with pytest.raises(InvalidInputError, match="needs max_thrust_rate"):
        tofly.Limits(accel_max=12.0, tracking=CF, max_tracking_error=0.4)


def test_model_type() -> None:
    with pytest.raises(InvalidInputError, match="TrackingModel"):
        tofly.Limits(
            accel_max=12.0, max_thrust_rate=15.0, tracking=dataclasses.asdict(CF), max_tracking_error=0.4
        )  # type: ignore[arg-type]


def test_not_a_ball_and_described() -> None:
    lim = tofly.Limits(accel_max=12.0, max_thrust_rate=15.0, tracking=CF, max_tracking_error=0.4)
    assert not lim.is_ball and not lim.state_limited
    assert (
        lim.describe()
        == "accel_max 12 m/s², max_thrust_rate 15 m/s³, max_tracking_error 0.4 m (tracking model)"
    )
    assert tofly.Limits(accel_max=12.0).is_ball
    assert hash(lim) == hash(
        tofly.Limits(accel_max=12.0, max_thrust_rate=15.0, tracking=CF, max_tracking_error=0.4)
    )


def test_steer_with_tracking_a_flying_start() -> None:
    """A flying start (3 m/s east to rest 4 m north): the states, the other limits and the bound hold.

    The predicted error is rechecked here with the trajectory's own thrust (the ODE, not the programme's
    frozen model), at CHECK_RTOL (2 %) as tofly.steer itself allows; the states to 1e-6 (the
    polish of ramp_trajectory meets them to ~1e-9)."""
    g = np.array([0.0, 0.0, -9.81])
    base = tofly.Limits(accel_max=16.3, max_tilt=50.0, max_thrust_rate=15.0, hover_ends=True)
    lim = dataclasses.replace(base, tracking=CF, max_tracking_error=0.15)
    r0, v0, rf = np.zeros(3), np.array([3.0, 0.0, 0.0]), np.array([0.0, 4.0, 0.0])
    without = tofly.steer(r0, v0, rf, np.zeros(3), limits=base, gravity=g)
    assert CF.largest_error(without) > 0.15  # the bound binds
    traj = tofly.steer(r0, v0, rf, np.zeros(3), limits=lim, gravity=g)
    assert traj.limits == lim and traj.duration > without.duration
    assert CF.largest_error(traj) <= 0.15 * (1 + CHECK_RTOL) + CHECK_ATOL
    end = traj.sample(np.array([0.0, traj.duration]))
    np.testing.assert_allclose(end.position, [r0, rf], atol=1e-6)
    np.testing.assert_allclose(end.velocity, [v0, np.zeros(3)], atol=1e-6)


def test_as_dict_is_json_and_rebuilds_the_limits() -> None:
    import json

    lim = tofly.Limits(accel_max=12.0, max_thrust_rate=15.0, tracking=CF, max_tracking_error=0.4)
    d = lim.as_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["tracking"]["kp"] == list(CF.kp) and d["max_tracking_error"] == 0.4
    again = tofly.Limits(**{**d, "tracking": tofly.TrackingModel(**d["tracking"])})
    assert again == lim
    assert tofly.Limits(accel_max=3.0).as_dict()["tracking"] is None
