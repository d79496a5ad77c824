"""What a quadrotor can fly: :class:`Limits`, the model's bounds beyond the paper's thrust ball.

The paper's model bounds only the specific thrust, ``‖u‖ ≤ accel_max``. A real vehicle also has a
top speed, climb and descent rates, a largest tilt and a finite rate at which its thrust vector can
turn. :class:`Limits` holds them; every field but ``accel_max`` is optional and ``None`` means "no
limit". With no optional field set, the limits are the paper's model and every solve takes the exact
fast path (:func:`tofly.steer` in microseconds).

"Up" is ``e = −g/‖g‖`` for the gravity the problem is solved in, so the climb, descent and tilt limits
follow the gravity vector given to :func:`tofly.steer` or :func:`tofly.plan`.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

from ._validate import positive_float, show
from .errors import InvalidInputError
from .tracking import TrackingModel

__all__ = ["Limits"]

#: The bounds of :class:`Limits` that may be left unset (None), each checked when set.
_OPTIONAL_BOUNDS = ("max_speed", "max_climb", "max_descent", "max_tilt", "max_thrust_rate")


@dataclass(frozen=True, kw_only=True)
class Limits:
    """Bounds on a point-mass drone's thrust and state; validated on construction.

    Attributes
    ----------
    accel_max : float
        Bound on the specific thrust, ``‖u‖ ≤ accel_max``, m/s² (thrust over mass). Required.
    max_speed : float or None
        ``‖v(t)‖ ≤ max_speed`` along the whole path, m/s. Default: none.
    max_climb, max_descent : float or None
        Bounds on the vertical speed, ``v·e ≤ max_climb`` and ``−v·e ≤ max_descent`` with ``e`` up,
        m/s. Default: none.
    max_tilt : float or None
        Largest angle between the thrust and up, degrees, in (0, 90]: ``u·e ≥ ‖u‖ cos(max_tilt)``.
        A quadrotor cannot point its thrust downwards, so 90 is the loosest physical value.
        Default: none (the thrust may point anywhere, as in the paper's model).
    max_thrust_rate : float or None
        ``‖du/dt‖ ≤ max_thrust_rate``, m/s³. It bounds the body rate, about ``‖u̇⊥‖/‖u‖``, and makes the
        thrust continuous. Default: none (the thrust may jump).
    hover_ends : bool
        The thrust starts and ends at hover, ``u = −g``, so that the plan begins and ends without a
        step in thrust. Needs ``max_thrust_rate`` (without a rate limit the thrust could leave hover
        at once, and the bound would change nothing). Default: False.
    tracking : TrackingModel or None
        A linear model of the controller's tracking error (:class:`tofly.tracking.TrackingModel`, e.g.
        :func:`tofly.sim.tracking_model`): with it, :func:`tofly.plan` keeps the model's predicted error
        within ``max_tracking_error``. Default: none.
    max_tracking_error : float or None
        Bound on the predicted tracking error's norm, m, along the plan and over 1 s of hover after it.
        Set with ``tracking`` (both or neither; they need ``max_thrust_rate``). Default: none.

    Raises
    ------
    InvalidInputError
        A value that is not a positive finite number (``max_tilt`` outside (0, 90]), ``hover_ends``
        or ``tracking`` without ``max_thrust_rate``, or only one of ``tracking`` and ``max_tracking_error``.
    """

    accel_max: float
    max_speed: float | None = None
    max_climb: float | None = None
    max_descent: float | None = None
    max_tilt: float | None = None
    max_thrust_rate: float | None = None
    hover_ends: bool = False
    tracking: TrackingModel | None = None
    max_tracking_error: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "accel_max", positive_float("Limits.accel_max", self.accel_max))
        for name in _OPTIONAL_BOUNDS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, positive_float(f"Limits.{name}", value))
        if self.max_tilt is not None and self.max_tilt > 90:
            raise InvalidInputError(
                f"Limits.max_tilt must be at most 90 degrees (a quadrotor cannot thrust downwards), "
                f"got {show(self.max_tilt)}"
            )
        if not isinstance(self.hover_ends, bool):
            raise InvalidInputError(f"Limits.hover_ends must be True or False, got {self.hover_ends!r}")
        if self.hover_ends and self.max_thrust_rate is None:
            raise InvalidInputError(
                "Limits.hover_ends needs max_thrust_rate: without a rate limit the thrust may leave hover "
                "at once, so starting at hover would constrain nothing"
            )
        if (self.tracking is None) != (self.max_tracking_error is None):
            raise InvalidInputError(
                "Limits.tracking and Limits.max_tracking_error go together: the model predicts the error "
                "and the bound limits it (set both or neither)"
            )
        if self.tracking is not None:
            if not isinstance(self.tracking, TrackingModel):
                raise InvalidInputError(
                    "Limits.tracking must be a tofly.tracking.TrackingModel, "
                    f"got {type(self.tracking).__name__}"
                )
            bound = positive_float("Limits.max_tracking_error", self.max_tracking_error)
            object.__setattr__(self, "max_tracking_error", bound)
            if self.max_thrust_rate is None:
                raise InvalidInputError(
                    "Limits.tracking needs max_thrust_rate: the model is frozen at the thrust's direction "
                    "per ramp, which a thrust free to jump does not keep"
                )

    @functools.cached_property
    def is_ball(self) -> bool:
        """True when only ``accel_max`` is set: the paper's model, solved exactly. (Computed once: the
        limits are frozen, and a plan asks twice, 1 µs each time.)"""
        return (
            not self.hover_ends
            and self.tracking is None
            and all(getattr(self, name) is None for name in _OPTIONAL_BOUNDS)
        )

    @property
    def state_limited(self) -> bool:
        """True when a bound on the velocity (speed, climb or descent) is set."""
        return any(x is not None for x in (self.max_speed, self.max_climb, self.max_descent))

    def as_dict(self) -> dict[str, Any]:
        """The fields as JSON's types (``tracking`` as a dict of its fields, its tuples as lists)."""

        def plain(x: Any) -> Any:
            if isinstance(x, dict):
                return {k: plain(v) for k, v in x.items()}
            return [plain(y) for y in x] if isinstance(x, tuple | list) else x

        return plain(dataclasses.asdict(self))

    def describe(self) -> str:
        """The limits that are set, as one line: ``accel_max 10.5 m/s², max_speed 8 m/s``."""
        units = {
            "accel_max": "m/s²",
            "max_speed": "m/s",
            "max_climb": "m/s",
            "max_descent": "m/s",
            "max_tilt": "°",
            "max_thrust_rate": "m/s³",
        }
        parts = [
            f"{k} {show(getattr(self, k))} {u}" for k, u in units.items() if getattr(self, k) is not None
        ]
        if self.hover_ends:
            parts.append("hover_ends")
        if self.max_tracking_error is not None:
            parts.append(f"max_tracking_error {show(self.max_tracking_error)} m (tracking model)")
        return ", ".join(parts)
