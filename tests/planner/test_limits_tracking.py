"""Limits.tracking and Limits.max_tracking_error (issue 16): validation and what they switch on."""

from __future__ import annotations

import dataclasses

import pytest
import tofly
from test_tracking import CF
from tofly.errors import InvalidInputError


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


def test_steer_refuses_tracking() -> None:
    lim = tofly.Limits(accel_max=12.0, max_thrust_rate=15.0, tracking=CF, max_tracking_error=0.4)
    with pytest.raises(InvalidInputError, match="tofly.plan only"):
        tofly.steer([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0], limits=lim)
