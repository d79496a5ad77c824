"""Sampled trajectories as files: CSV with the ``pmm_uav_planner`` columns, and JSON, read back as a
:class:`tofly.Flight`.

Numbers are written so that they read back exactly (``%.17g`` in CSV, ``repr`` in JSON), and every file
is written atomically (:func:`tofly.io.files.write_atomic`): a bad input leaves no file behind.

``trajectory.json``
-------------------
One JSON object, in tofly's local ENU frame (x east, y north, z up), SI units:

- ``t``: the N sample times, s, from 0 (the start) to the flight's duration, strictly increasing;
- ``position``, ``velocity``, ``acceleration``, ``thrust``: N ``[x, y, z]`` rows (m, m/s, m/s², m/s²;
  the acceleration is thrust + gravity);
- optional, written when known (by :func:`write_trajectory_json` given ``flight`` or ``origin``):
  ``frame`` (``"ENU"``), ``waypoints`` (W ``[x, y, z]`` rows), ``segment_durations`` (W − 1 flight
  times, s, summing to the duration) and ``origin`` (``{"lat": deg, "lon": deg, "alt_amsl": m}``, the
  geodetic origin of the ENU frame, as in :mod:`tofly.io.geodesy`).

Files without the optional keys (all that tofly wrote before them) read as before:
:func:`read_trajectory_json` then takes the first and last positions for the waypoints.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._core import Sample
from .._validate import finite_rows, json_object, parse_json, positive_float, show
from ..defaults import MAX_SAMPLES
from ..errors import InvalidInputError
from ..trajectory import Flight, sample_times
from .files import PathLike, read_text, write_atomic
from .geodesy import check_origin

__all__ = [
    "SampledTrajectory",
    "grid_times",
    "read_trajectory_json",
    "write_trajectory_csv",
    "write_trajectory_json",
]

#: Two times closer than this, s, are one: a grid point within it of the end is dropped for the end
#: itself (:func:`grid_times`). A nanosecond is far below any sample period and far above the rounding
#: of ``k / rate`` at any flight length (1e-16 relative: 1e-11 s after 28 hours).
TIME_EPS = 1e-9
#: Relative tolerance of ``sum(segment_durations)`` against the last sample time in a trajectory file:
#: the two are one number summed in different orders (rounding ~1e-16 per segment), far below 1e-9.
DURATION_RTOL = 1e-9


def _sample_arrays(sample: Any, thrust: bool) -> dict[str, np.ndarray]:
    names = ["time", "position", "velocity", "acceleration"] + (["thrust"] if thrust else [])
    out: dict[str, np.ndarray] = {}
    for name in names:
        if not hasattr(sample, name):
            raise InvalidInputError(f"sample has no attribute {name!r}")
        shape: tuple[int | None, ...] = (None,) if name == "time" else (None, 3)
        out[name] = finite_rows(getattr(sample, name), f"sample.{name}", shape)
    n = len(out["time"])
    for name, arr in out.items():
        if len(arr) != n:
            raise InvalidInputError(f"sample.{name} has {len(arr)} rows but sample.time has {n}")
    return out


def write_trajectory_csv(path: PathLike, sample: Any, *, thrust: bool = False) -> None:
    """Write a sampled trajectory as CSV with the ``pmm_uav_planner`` columns.

    The header is ``t,px,py,pz,vx,vy,vz,ax,ay,az`` (then ``ux,uy,uz`` if ``thrust``); one row per
    sample, numbers formatted ``%.17g`` so they read back exactly. Written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output file.
    sample : Sample-like, or an iterable of them
        An object with ``time`` (N,) and ``position``, ``velocity``, ``acceleration`` (and, if
        ``thrust``, ``thrust``) (N, 3) arrays, such as :class:`tofly.Sample`; or consecutive slices of
        one, made and written one at a time so that a long series never sits in memory whole.
    thrust : bool, default False
        Also write the specific thrust columns ``ux,uy,uz``.

    Raises
    ------
    InvalidInputError
        On missing attributes, wrong shapes, mismatched lengths or NaN/inf. No file is left then.
    """
    cols = ["t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"]
    if thrust:
        cols += ["ux", "uy", "uz"]
    # Slices are checked as they are written; a bad one removes the temporary file (_write_atomic).
    slices = sample if isinstance(sample, (list, tuple, Iterator)) else [sample]

    def pieces() -> Iterator[str]:
        yield ",".join(cols) + "\n"
        for part in slices:
            arrays = _sample_arrays(part, thrust)
            table = np.column_stack([arrays["time"]] + [arrays[k] for k in list(arrays)[1:]])
            yield "".join(",".join(f"{v:.17g}" for v in row) + "\n" for row in table.tolist())

    write_atomic(path, pieces())


def write_trajectory_json(
    path: PathLike, sample: Any, *, flight: Flight | None = None, origin: ArrayLike | None = None
) -> None:
    """Write a sampled trajectory as JSON (``trajectory.json``, the module's docstring has the format).

    The object has keys ``t`` (list of N floats) and ``position``, ``velocity``, ``acceleration``,
    ``thrust`` (lists of N ``[x, y, z]`` lists); with ``flight`` also ``waypoints`` and
    ``segment_durations``, with ``origin`` also ``origin``, and with either ``frame: "ENU"``. Floats are
    written with ``repr`` precision, so they read back exactly. Written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output file.
    sample : Sample-like
        An object with ``time`` (N,) and ``position``, ``velocity``, ``acceleration``, ``thrust``
        (N, 3) arrays, such as :class:`tofly.Sample`.
    flight : Flight, optional
        The trajectory sampled: its waypoints and segment durations are written too.
    origin : (lat, lon, alt_amsl), optional
        The geodetic origin of the ENU frame, degrees and metres AMSL.

    Raises
    ------
    InvalidInputError
        On missing attributes, wrong shapes, mismatched lengths or NaN/inf. No file is left then.
    """
    arrays = _sample_arrays(sample, thrust=True)
    obj: dict[str, Any] = {
        "t": arrays["time"].tolist(),
        "position": arrays["position"].tolist(),
        "velocity": arrays["velocity"].tolist(),
        "acceleration": arrays["acceleration"].tolist(),
        "thrust": arrays["thrust"].tolist(),
    }
    if flight is not None or origin is not None:
        obj["frame"] = "ENU"
    if flight is not None:
        wp = finite_rows(flight.waypoints, "flight.waypoints", (None, 3), min_rows=2)
        durations = finite_rows(flight.segment_durations, "flight.segment_durations", (len(wp) - 1,))
        obj["waypoints"] = wp.tolist()
        obj["segment_durations"] = durations.tolist()
    if origin is not None:
        lat, lon, alt = check_origin(origin)
        obj["origin"] = {"lat": lat, "lon": lon, "alt_amsl": alt}
    write_atomic(path, json.dumps(obj, allow_nan=False) + "\n")


def grid_times(duration: float, rate_hz: float) -> np.ndarray:
    """The times ``k / rate_hz`` before ``duration``, then ``duration`` itself.

    That is ``floor(duration · rate) + 1`` times ``k / rate`` (k = 0, 1, ...), and one more, the end,
    when ``duration`` is not a multiple of the period; a grid point within :data:`TIME_EPS` of the end
    counts as the end. The last time is always ``duration``: a stream or a bag ends in the final state.
    Each time is ``k / rate`` computed afresh, never a running sum, so no rounding accumulates.

    Raises
    ------
    InvalidInputError
        ``rate_hz`` is not a positive finite number, or the grid has more than
        :data:`~tofly.defaults.MAX_SAMPLES` times.
    """
    rate = positive_float("rate", rate_hz)
    duration = float(duration)
    k_max = math.ceil((duration - TIME_EPS) * rate)  # the number of grid points before the end
    count = max(k_max, 0) + 1
    if count > MAX_SAMPLES:
        raise InvalidInputError(
            f"a rate of {show(rate)} Hz over {show(duration)} s gives {count} samples, more than the limit "
            f"of {MAX_SAMPLES}: use a rate of at most {show((MAX_SAMPLES - 2) / duration)} Hz"
        )
    k = np.arange(max(k_max, 0), dtype=float)
    t = np.append(k / rate, duration)
    # ceil on (duration - eps) * rate can include a point within eps of the end by rounding: drop it.
    if len(t) >= 2 and t[-1] - t[-2] < TIME_EPS:
        t = np.delete(t, -2)
    return t


class SampledTrajectory:
    """A :class:`tofly.Flight` given by its samples, as :func:`read_trajectory_json` returns it.

    ``sample(times)`` interpolates between the two samples around each time ``τ`` (``h`` apart):

    - position: the cubic Hermite interpolant of the positions and velocities at both ends, and the
      velocity its derivative. Both are exact at the samples, and exact everywhere on an interval where
      the acceleration is constant (the position is then a quadratic, which the cubic reproduces): the
      NLP's piecewise-constant thrust between switches, and any hover;
    - acceleration and thrust: linear between the samples (exact at them, and where they are constant).

    On a smooth flight the errors are those of the interpolants: at most ``h⁴/384 · max‖p⁗‖`` for the
    position, ``√3/216 · h³ · max‖p⁗‖`` for the velocity and ``h²/8 · max‖a″‖`` for the acceleration,
    with ``p⁗ = a″`` the second derivative of the thrust. ``tests/io/test_trajectory_json.py`` measures
    them against the plan a file was written from (at ``tofly survey``'s 50 Hz: micrometres).

    Attributes
    ----------
    samples : Sample
        The stored samples.
    origin : (lat, lon, alt_amsl) or None
        The geodetic origin of the ENU frame, when the file gives it.
    """

    def __init__(
        self,
        samples: Any,
        *,
        waypoints: ArrayLike | None = None,
        segment_durations: ArrayLike | None = None,
        origin: ArrayLike | None = None,
    ) -> None:
        arrays = _sample_arrays(samples, thrust=True)
        t = arrays["time"]
        if len(t) < 2:
            raise InvalidInputError(f"a sampled trajectory needs at least 2 samples, got {len(t)}")
        if len(t) > MAX_SAMPLES:
            raise InvalidInputError(f"{len(t)} samples, more than the limit of {MAX_SAMPLES}")
        if t[0] != 0.0:
            raise InvalidInputError(f"the sample times must start at 0, got {show(t[0])}")
        steps = np.diff(t)
        if not np.all(steps > 0.0):
            k = int(np.argmax(~(steps > 0.0)))
            raise InvalidInputError(
                f"the sample times must increase strictly: t[{k + 1}] = {show(t[k + 1])} after t[{k}] = "
                f"{show(t[k])}"
            )
        duration = float(t[-1])
        if (waypoints is None) != (segment_durations is None):
            raise InvalidInputError("give both waypoints and segment_durations, or neither")
        if waypoints is None:
            wp = np.array([arrays["position"][0], arrays["position"][-1]])
            durations = np.array([duration])
        else:
            wp = finite_rows(waypoints, "waypoints", (None, 3), min_rows=2)
            durations = finite_rows(segment_durations, "segment_durations", (len(wp) - 1,))
            if np.any(durations < 0.0):
                raise InvalidInputError(f"segment_durations must be >= 0, got {show(durations.min())}")
            total = float(np.sum(durations))
            if abs(total - duration) > DURATION_RTOL * duration:
                raise InvalidInputError(
                    f"segment_durations sum to {show(total)} s, but the samples end at {show(duration)} s"
                )
        self.samples = Sample(t, arrays["position"], arrays["velocity"], arrays["acceleration"],
                              arrays["thrust"])
        self._t = t
        self._p, self._v, self._a, self._u = (arrays[k] for k in ("position", "velocity", "acceleration",
                                                                   "thrust"))
        self._waypoints = wp
        self._durations = durations
        self.origin = None if origin is None else check_origin(origin)

    @property
    def waypoints(self) -> np.ndarray:
        """(N, 3) waypoints, m: the file's, or the first and last positions."""
        return self._waypoints.copy()

    @property
    def segment_durations(self) -> np.ndarray:
        """(N-1,) flight time of each segment, s: the file's, or the whole duration."""
        return self._durations.copy()

    @property
    def duration(self) -> float:
        """Total flight time, s: the last sample time."""
        return float(self._t[-1])

    @property
    def waypoint_times(self) -> np.ndarray:
        """(N,) time at which each waypoint is passed, s."""
        return np.concatenate([[0.0], np.cumsum(self._durations)])

    @property
    def times(self) -> np.ndarray:
        """(M,) the sample times, s."""
        return self._t.copy()

    def sample(self, times: ArrayLike) -> Sample:
        """Position, velocity, acceleration and thrust at ``times`` in ``[0, duration]`` (class docstring)."""
        tau = sample_times(times, self.duration)
        t = self._t
        i = np.clip(np.searchsorted(t, tau, side="right") - 1, 0, len(t) - 2)
        h = (t[i + 1] - t[i])[:, None]
        s = ((tau - t[i]) / (t[i + 1] - t[i]))[:, None]
        s2, s3 = s * s, s * s * s
        p0, p1, v0, v1 = self._p[i], self._p[i + 1], self._v[i], self._v[i + 1]
        pos = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * v0 + (3 * s2 - 2 * s3) * p1 \
            + (s3 - s2) * h * v1
        vel = (6 * s2 - 6 * s) * (p0 - p1) / h + (3 * s2 - 4 * s + 1) * v0 + (3 * s2 - 2 * s) * v1
        acc = (1 - s) * self._a[i] + s * self._a[i + 1]
        thrust = (1 - s) * self._u[i] + s * self._u[i + 1]
        return Sample(tau, pos, vel, acc, thrust)


def read_trajectory_json(source: PathLike) -> SampledTrajectory:
    """Read a ``trajectory.json`` (the module's docstring has the format) as a :class:`SampledTrajectory`.

    Every file that :func:`write_trajectory_json` writes reads back, with or without the optional keys.

    Raises
    ------
    InvalidInputError
        The file cannot be read, is not JSON, lacks a key, has rows of the wrong shape or length, NaN,
        times that do not start at 0 and increase, or an inconsistent waypoint table.
    """
    what = "trajectory JSON"
    obj = json_object(parse_json(read_text(source, "trajectory"), what), what)
    missing = [k for k in ("t", "position", "velocity", "acceleration", "thrust") if k not in obj]
    if missing:
        raise InvalidInputError(f"{what} has no {', '.join(repr(k) for k in missing)}")
    t = finite_rows(obj["t"], f"{what} 't'", (None,))
    rows = {k: finite_rows(obj[k], f"{what} {k!r}", (None, 3))
            for k in ("position", "velocity", "acceleration", "thrust")}
    for k, a in rows.items():
        if len(a) != len(t):
            raise InvalidInputError(f"{what} {k!r} has {len(a)} rows but 't' has {len(t)}")
    frame = obj.get("frame", "ENU")
    if frame != "ENU":
        raise InvalidInputError(f"{what} 'frame' must be \"ENU\", got {show(frame)}")
    origin = obj.get("origin")
    if origin is not None:
        if not isinstance(origin, dict) or set(origin) != {"lat", "lon", "alt_amsl"}:
            raise InvalidInputError(f"{what} 'origin' must be an object with lat, lon and alt_amsl")
        origin = [origin["lat"], origin["lon"], origin["alt_amsl"]]
    if ("waypoints" in obj) != ("segment_durations" in obj):
        raise InvalidInputError(f"{what} must have both 'waypoints' and 'segment_durations', or neither")
    try:
        return SampledTrajectory(
            Sample(t, rows["position"], rows["velocity"], rows["acceleration"], rows["thrust"]),
            waypoints=obj.get("waypoints"), segment_durations=obj.get("segment_durations"), origin=origin,
        )
    except InvalidInputError as exc:
        raise InvalidInputError(f"{what}: {exc}") from None
