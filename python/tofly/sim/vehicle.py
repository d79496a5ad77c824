"""What a vehicle can do: :class:`Vehicle`, its mass and thrust, and the rotorpy model that flies it.

A vehicle is given by

- its mass and the largest total thrust of its rotors (:meth:`Vehicle.from_thrust`);
- its mass and rotor constants: ``num_rotors × k_eta × rotor_speed_max²`` of thrust
  (:meth:`Vehicle.from_rotors`);
- a rotorpy preset name, such as ``"crazyflie"`` (:meth:`Vehicle.preset`, :data:`PRESETS`), or a rotorpy
  ``quad_params`` dictionary (:meth:`Vehicle.from_rotorpy_params`). Only these two carry the full rigid-body
  model (inertia, rotor positions, motor lag, drag) that :func:`tofly.sim.track` needs to fly it.

The planner sees the vehicle through ``accel_max = margin × max_thrust / mass`` (:meth:`Vehicle.accel_max`),
the specific thrust it may use, and the gravity. rotorpy's world frame is z up with gravity
``(0, 0, −9.81)`` (``Multirotor.weight``, ``SE3Control.g``), the same as tofly's default ENU frame
(:data:`tofly.defaults.GRAVITY`), so no frame conversion is needed.

The preset table holds the four numbers that give the thrust, copied from rotorpy 3.0.0's
``rotorpy/vehicles/*_params.py``, so that :meth:`Vehicle.preset` and
:func:`tofly.sim.recommended_limits` work without rotorpy installed; ``tests/sim`` checks them against
rotorpy's own modules.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from .._validate import finite_array, positive_float, show
from ..defaults import GRAVITY
from ..errors import InvalidInputError

__all__ = ["PRESETS", "Preset", "Vehicle", "as_vehicle"]


@dataclass(frozen=True)
class Preset:
    """A rotorpy vehicle: the module of its ``quad_params`` and the constants that give its thrust."""

    module: str
    mass: float  # kg
    k_eta: float  # N/(rad/s)², thrust per rotor = k_eta ω²
    rotor_speed_max: float  # rad/s
    num_rotors: int
    description: str


#: rotorpy 3.0.0's vehicles, by name. Thrust to weight (with g = 9.81): crazyflie 1.95, crazyfliebrushless
#: 3.61, hummingbird 10.2, px4_sihsim_quadx 2.04.
PRESETS: Mapping[str, Preset] = MappingProxyType(
    {
        "crazyflie": Preset(
            "rotorpy.vehicles.crazyflie_params",
            0.03,
            2.3e-08,
            2500.0,
            4,
            "Crazyflie 2.0 (30 g, Forster 2015)",
        ),
        "crazyfliebrushless": Preset(
            "rotorpy.vehicles.crazyfliebrushless_params",
            0.044,
            4.052e-08,
            3100.0,
            4,
            "Crazyflie Brushless with guards (44 g)",
        ),
        "hummingbird": Preset(
            "rotorpy.vehicles.hummingbird_params", 0.5, 5.57e-06, 1500.0, 4, "AscTec Hummingbird (500 g)"
        ),
        "px4_sihsim_quadx": Preset(
            "rotorpy.vehicles.px4_sihsim_quadx_params", 1.0, 5e-06, 1000.0, 4, "PX4 SIH quad-X (1 kg)"
        ),
    }
)


def _rotor_thrust(k_eta: float, rotor_speed_max: float, num_rotors: int) -> float:
    """``num_rotors × k_eta × rotor_speed_max²``, N."""
    if isinstance(num_rotors, bool) or not isinstance(num_rotors, int) or num_rotors < 1:
        raise InvalidInputError(f"num_rotors must be a positive integer, got {show(num_rotors)}")
    k = positive_float("k_eta", k_eta)
    w = positive_float("rotor_speed_max", rotor_speed_max)
    return num_rotors * k * w * w


@dataclass(frozen=True, eq=False)
class Vehicle:
    """A multirotor as the planner and the simulator see it. Build one with a class method.

    Attributes
    ----------
    name : str
    mass : float
        kg.
    max_thrust : float
        The largest total thrust, N (every rotor at its top speed).
    gravity : tuple of 3 floats
        m/s², the frame's gravity: ``(0, 0, −9.81)``, rotorpy's.
    rotorpy_preset : str or None
        The rotorpy preset name, if the vehicle is one.
    params : mapping or None
        rotorpy's ``quad_params`` (read-only), when known: a preset's are loaded by
        :func:`tofly.sim.track` from rotorpy itself.
    """

    name: str
    mass: float
    max_thrust: float
    gravity: tuple[float, float, float] = GRAVITY
    rotorpy_preset: str | None = None
    params: Mapping[str, Any] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError(f"vehicle name must be a non-empty string, got {show(self.name)}")
        object.__setattr__(self, "mass", positive_float("vehicle mass", self.mass))
        object.__setattr__(self, "max_thrust", positive_float("vehicle max_thrust", self.max_thrust))
        g = finite_array(self.gravity, "vehicle gravity", (3,))
        object.__setattr__(self, "gravity", (float(g[0]), float(g[1]), float(g[2])))

    # ---------------------------------------------------------------------------- constructors
    @classmethod
    def from_thrust(
        cls,
        mass: float,
        max_thrust: float,
        *,
        name: str = "custom",
        gravity: tuple[float, float, float] = GRAVITY,
    ) -> Vehicle:
        """A vehicle of ``mass`` (kg) whose rotors give at most ``max_thrust`` (N) together."""
        return cls(name, mass, max_thrust, gravity)

    @classmethod
    def from_rotors(
        cls,
        mass: float,
        *,
        k_eta: float,
        rotor_speed_max: float,
        num_rotors: int = 4,
        name: str = "custom",
        gravity: tuple[float, float, float] = GRAVITY,
    ) -> Vehicle:
        """A vehicle of ``mass`` (kg) with ``num_rotors`` rotors of thrust ``k_eta ω²`` (N, ω in rad/s) up to
        ``rotor_speed_max`` (rad/s), rotorpy's rotor model."""
        return cls(name, mass, _rotor_thrust(k_eta, rotor_speed_max, num_rotors), gravity)

    @classmethod
    def preset(cls, name: str) -> Vehicle:
        """rotorpy's vehicle ``name`` (:data:`PRESETS`: ``crazyflie``, ``crazyfliebrushless``,
        ``hummingbird``, ``px4_sihsim_quadx``)."""
        if not isinstance(name, str) or name not in PRESETS:
            raise InvalidInputError(f"unknown vehicle {show(name)}: use one of {', '.join(PRESETS)}")
        p = PRESETS[name]
        return cls(name, p.mass, _rotor_thrust(p.k_eta, p.rotor_speed_max, p.num_rotors), rotorpy_preset=name)

    @classmethod
    def from_rotorpy_params(cls, params: Mapping[str, Any], *, name: str = "custom") -> Vehicle:
        """A vehicle from a rotorpy ``quad_params`` dictionary (a copy is kept for the simulator)."""
        if not isinstance(params, Mapping):
            raise InvalidInputError(f"params must be a rotorpy quad_params dict, got {type(params).__name__}")
        missing = [k for k in ("mass", "k_eta", "rotor_speed_max", "num_rotors") if k not in params]
        if missing:
            raise InvalidInputError(f"rotorpy quad_params lack {', '.join(missing)}")
        thrust = _rotor_thrust(params["k_eta"], params["rotor_speed_max"], params["num_rotors"])
        return cls(name, params["mass"], thrust, params=MappingProxyType(dict(params)))

    # ---------------------------------------------------------------------------- what it can do
    @property
    def g(self) -> float:
        """``‖gravity‖``, m/s²."""
        return math.sqrt(sum(x * x for x in self.gravity))

    @property
    def full_thrust_accel(self) -> float:
        """``max_thrust / mass``, m/s²: the specific thrust with every rotor at its top speed."""
        return self.max_thrust / self.mass

    @property
    def thrust_to_weight(self) -> float:
        """``max_thrust / (mass ‖g‖)``."""
        return self.full_thrust_accel / self.g

    @property
    def hover_margin(self) -> float:
        """``‖g‖ / (max_thrust / mass)``: the margin at which the vehicle can only hover. A plan needs a
        margin above it."""
        return self.g / self.full_thrust_accel

    def accel_max(self, margin: float = 1.0) -> float:
        """``margin × max_thrust / mass``, m/s²: the thrust bound to plan with, leaving ``1 − margin`` of
        the thrust to the controller. ``margin`` in (``hover_margin``, 1]; a plan with ``margin > 1`` asks
        for more thrust than the rotors have."""
        m = positive_float("margin", margin)
        if m <= self.hover_margin:
            raise InvalidInputError(
                f"margin {show(m)} leaves {show(m * self.full_thrust_accel)} m/s² of thrust, not more than "
                f"gravity's {show(self.g)}: {self.name} needs a margin above {show(self.hover_margin)}"
            )
        return m * self.full_thrust_accel

    def plan_kwargs(self, margin: float = 1.0) -> dict[str, Any]:
        """``accel_max`` and ``gravity`` for :func:`tofly.plan` / :func:`tofly.steer`:
        ``tofly.plan(wp, **vehicle.plan_kwargs(0.6))``."""
        return {"accel_max": self.accel_max(margin), "gravity": self.gravity}

    def describe(self) -> str:
        """One line: name, mass, thrust and thrust to weight."""
        return (
            f"{self.name}: {self.mass * 1e3:.4g} g, {self.max_thrust:.4g} N of thrust "
            f"({self.full_thrust_accel:.4g} m/s², thrust/weight {self.thrust_to_weight:.3g})"
        )


def as_vehicle(vehicle: Vehicle | str) -> Vehicle:
    """A :class:`Vehicle`, or a preset name as one."""
    if isinstance(vehicle, Vehicle):
        return vehicle
    if isinstance(vehicle, str):
        return Vehicle.preset(vehicle)
    raise InvalidInputError(
        f"vehicle must be a tofly.sim.Vehicle or a preset name, got {type(vehicle).__name__}"
    )
