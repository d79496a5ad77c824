"""rotorpy, imported on first use: :func:`require_rotorpy` and a vehicle's ``quad_params``."""

from __future__ import annotations

import importlib
from typing import Any

from ..errors import InvalidInputError, ToflyError
from .vehicle import PRESETS, Vehicle

__all__ = ["ROTORPY_VERSION", "SimUnavailableError", "load_params", "require_rotorpy"]

#: The rotorpy release tofly.sim is written and measured against (``pip install 'tofly[sim]'`` pins it).
ROTORPY_VERSION = "3.0.0"


class SimUnavailableError(ToflyError, ImportError):
    """rotorpy, which :mod:`tofly.sim` flies trajectories in, is not installed (``pip install 'tofly[sim]'``).

    A :class:`~tofly.ToflyError` (``tofly fly`` exits 2 with one line) and an :class:`ImportError`.
    """


def require_rotorpy() -> None:
    """SimUnavailableError unless rotorpy's simulator can be imported."""
    try:
        importlib.import_module("rotorpy.simulate")
    except ImportError as exc:
        raise SimUnavailableError(
            f"flying in simulation needs rotorpy {ROTORPY_VERSION}: pip install 'tofly[sim]' ({exc})"
        ) from None


def load_params(vehicle: Vehicle) -> dict[str, Any]:
    """rotorpy's ``quad_params`` of ``vehicle`` (a copy): its own, or its preset's module's."""
    if vehicle.params is not None:
        return dict(vehicle.params)
    if vehicle.rotorpy_preset is None:
        raise InvalidInputError(
            f"vehicle {vehicle.name!r} has no rotorpy model (inertia, rotor positions, motor lag): use a "
            f"preset ({', '.join(PRESETS)}) or Vehicle.from_rotorpy_params"
        )
    require_rotorpy()
    module = importlib.import_module(PRESETS[vehicle.rotorpy_preset].module)
    return dict(module.quad_params)
