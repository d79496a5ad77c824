"""ENU ↔ NED (``tofly.io.frames``), checked on what the frames mean, not on the formula's code.

ENU is x east, y north, z up (REP 103, tofly); NED is x north, y east, z down (PX4). A yaw is measured
from east counter-clockwise in ENU, from north clockwise in NED. The checks: the unit vectors land on
their namesakes, a heading's direction vector converted as a vector gives the converted yaw, and both
maps undo themselves.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tofly.errors import InvalidInputError
from tofly.io.frames import (
    HOVER_SPEED,
    enu_to_ned,
    ned_to_enu,
    tangent_yaw,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
    yaw_quaternion,
)

#: Angles computed through π/2 − ψ and a wrap carry a few rounding units of π: 1e-12 rad is far below.
ANGLE_TOL = 1e-12


def _same_angle(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * math.pi)) <= ANGLE_TOL


def test_unit_vectors_land_on_their_namesakes():
    east, north, up = np.eye(3)  # ENU
    # NED components: (north, east, down).
    assert np.array_equal(enu_to_ned(east), [0.0, 1.0, 0.0])
    assert np.array_equal(enu_to_ned(north), [1.0, 0.0, 0.0])
    assert np.array_equal(enu_to_ned(up), [0.0, 0.0, -1.0])
    # And back: NED's north, east and down are ENU's y, x and -z.
    n, e, d = np.eye(3)
    assert np.array_equal(ned_to_enu(n), north) and np.array_equal(ned_to_enu(e), east)
    assert np.array_equal(ned_to_enu(d), -up)


def test_vector_conversion_is_its_own_inverse_and_keeps_the_shape():
    rng = np.random.default_rng(18)
    v = rng.normal(size=(7, 5, 3)) * 100
    w = enu_to_ned(v)
    assert w.shape == v.shape
    assert np.array_equal(ned_to_enu(w), v)  # a permutation and a sign: exact
    # Lengths are kept, and so are dot products (a reflection, determinant −1).
    assert np.allclose(np.linalg.norm(w, axis=-1), np.linalg.norm(v, axis=-1), rtol=1e-15)


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((4, 2)), [[math.nan, 0.0, 0.0]], "east"])
def test_vector_conversion_refuses_what_is_not_vectors(bad):
    with pytest.raises(InvalidInputError):
        enu_to_ned(bad)


@pytest.mark.parametrize(
    ("enu", "ned", "name"),
    [(0.0, math.pi / 2, "east"), (math.pi / 2, 0.0, "north"), (math.pi, -math.pi / 2, "west"),
     (-math.pi / 2, -math.pi, "south"), (math.pi / 4, math.pi / 4, "north-east")],
)
def test_yaw_of_the_compass_points(enu, ned, name):
    got = float(yaw_enu_to_ned(enu))
    assert _same_angle(got, ned), name
    assert -math.pi <= got < math.pi  # wrapped to [-π, π)
    assert _same_angle(float(yaw_ned_to_enu(ned)), enu), name


def test_yaw_agrees_with_the_vector_conversion_of_its_direction():
    """A heading ψ points along (cos ψ, sin ψ) in ENU; as an NED vector (n, e) its yaw is atan2(e, n)."""
    psi = np.linspace(-3 * math.pi, 3 * math.pi, 1001)
    direction = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=1)
    ned = enu_to_ned(direction)
    want = np.arctan2(ned[:, 1], ned[:, 0])
    got = yaw_enu_to_ned(psi)
    assert np.all(np.abs(np.remainder(got - want + math.pi, 2 * math.pi) - math.pi) <= 1e-12)
    assert np.all((got >= -math.pi) & (got < math.pi))
    # Round trip, up to the wrap.
    back = yaw_ned_to_enu(got)
    assert np.all(np.abs(np.remainder(back - psi + math.pi, 2 * math.pi) - math.pi) <= 1e-12)


def test_tangent_yaw_follows_the_horizontal_velocity_and_holds_in_a_hover():
    v = np.array([
        [0.0, 0.0, 1.0],    # climbing at rest horizontally: before any motion
        [0.0, 2.0, 0.0],    # north
        [0.05, 0.0, 0.0],   # slower than HOVER_SPEED: held (north)
        [-3.0, 0.0, 0.0],   # west
        [0.0, 0.0, 0.0],    # hover: held (west)
        [1.0, -1.0, -5.0],  # south-east, descending
    ])
    assert 0.05 < HOVER_SPEED < 1.0
    yaw = tangent_yaw(v)
    want = [math.pi / 2, math.pi / 2, math.pi / 2, math.pi, math.pi, -math.pi / 4]
    assert all(_same_angle(a, b) for a, b in zip(yaw, want, strict=True)), yaw
    # An explicit start heading is kept until the drone first moves.
    assert _same_angle(tangent_yaw(v, initial=1.0)[0], 1.0) and _same_angle(tangent_yaw(v, initial=1.0)[1],
                                                                               math.pi / 2)
    # Never moving horizontally: east (0), or the given start.
    assert np.array_equal(tangent_yaw(np.zeros((3, 3))), np.zeros(3))
    assert np.array_equal(tangent_yaw(np.zeros((3, 3)), initial=0.5), np.full(3, 0.5))


def test_yaw_quaternion_turns_east_onto_the_heading():
    psi = np.array([0.0, 0.3, math.pi / 2, -2.5])
    q = yaw_quaternion(psi)
    assert q.shape == (4, 4) and np.allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=1e-15)
    for (x, y, z, w), p in zip(q, psi, strict=True):
        # Rotation matrix of (x, y, z, w) applied to east (1, 0, 0): its first column.
        col = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)])
        assert np.allclose(col, [math.cos(p), math.sin(p), 0.0], rtol=0, atol=1e-15)
