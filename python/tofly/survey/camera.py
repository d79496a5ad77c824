"""Survey camera geometry with QGroundControl ``CameraCalc`` semantics.

Units follow QGC: sensor size and focal length in mm, image size in px, distances in m, ground
sampling distance (GSD) in cm/px, overlaps in percent.

The *side* axis of the image is the one across the transects and the *frontal* axis the one along
them. A landscape camera has its image width across the transects; a portrait camera has its image
height across them. With ``D`` the distance to the surface::

    GSD      = D · sensor_side · 100 / (image_side · focal)      [cm/px]
    D        = image_side · GSD · focal / (sensor_side · 100)    [m]
    side     = image_side · GSD / 100,  frontal = image_frontal · GSD / 100   [m]
    lane spacing     = side    · (100 − side_overlap) / 100
    trigger distance = frontal · (100 − frontal_overlap) / 100

For a landscape camera ``sensor_side``/``image_side`` are the sensor and image widths, which is QGC's
formula; for a portrait camera they are the heights (the same GSD for square pixels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import non_negative_float, number, positive_float, show
from ..errors import InvalidInputError

__all__ = ["CAMERAS", "Camera", "blur_speed_cap", "trigger_speed_cap"]


def _overlap(name: str, value: float) -> float:
    v = number(name, value)
    if not math.isfinite(v) or not 0.0 <= v < 100.0:
        raise InvalidInputError(
            f"{name} must be in [0, 100) percent, got {show(value)} (QGC's UI allows 0-85; 100 % would "
            "mean zero spacing)"
        )
    return v


@dataclass(frozen=True)
class Camera:
    """A survey camera (pinhole model), as in QGC's camera settings.

    Parameters
    ----------
    sensor_width_mm, sensor_height_mm : float
        Sensor size, mm (> 0).
    image_width_px, image_height_px : int
        Image size, px (positive integers).
    focal_length_mm : float
        Focal length, mm (> 0).
    landscape : bool, default True
        True: image width across the transects (QGC ``Landscape``); False: portrait.
    min_trigger_interval_s : float, default 0.0
        Shortest time between two shots, s (QGC ``MinTriggerInterval``); 0 means no limit.
    name : str, default ""
        Free-form camera name (QGC ``CameraName``).

    Raises
    ------
    InvalidInputError
        If a size is not positive and finite, an image size is not a positive integer, or the
        trigger interval is negative or not finite.
    """

    sensor_width_mm: float
    sensor_height_mm: float
    image_width_px: int
    image_height_px: int
    focal_length_mm: float
    landscape: bool = True
    min_trigger_interval_s: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        for field_name in ("sensor_width_mm", "sensor_height_mm", "focal_length_mm"):
            object.__setattr__(self, field_name, positive_float(field_name, getattr(self, field_name)))
        for field_name in ("image_width_px", "image_height_px"):
            value = getattr(self, field_name)
            try:
                ok = not isinstance(value, bool) and float(value) > 0 and int(value) == value
            except (TypeError, ValueError, OverflowError):
                ok = False
            if not ok:
                raise InvalidInputError(f"{field_name} must be a positive integer, got {show(value)}")
            object.__setattr__(self, field_name, int(value))
        interval = non_negative_float("min_trigger_interval_s", self.min_trigger_interval_s)
        object.__setattr__(self, "min_trigger_interval_s", interval)
        if not isinstance(self.landscape, (bool, np.bool_)):
            raise InvalidInputError(f"landscape must be True or False, got {show(self.landscape)}")
        object.__setattr__(self, "landscape", bool(self.landscape))

    # The image axes across (side) and along (frontal) the transects.
    @property
    def _side(self) -> tuple[float, int]:
        if self.landscape:
            return self.sensor_width_mm, self.image_width_px
        return self.sensor_height_mm, self.image_height_px

    @property
    def _frontal_px(self) -> int:
        return self.image_height_px if self.landscape else self.image_width_px

    def gsd_cm_per_px(self, distance_m: float) -> float:
        """Ground sampling distance at ``distance_m`` from the surface, cm/px.

        Always from the sensor and image *widths*, in either orientation, as QGC computes it;
        portrait swaps only the footprint.

        Raises
        ------
        InvalidInputError
            If ``distance_m`` is not positive and finite.
        """
        d = positive_float("distance_m", distance_m)
        return d * self.sensor_width_mm * 100.0 / (self.image_width_px * self.focal_length_mm)

    def distance_for_gsd(self, gsd_cm_per_px: float) -> float:
        """Distance to the surface that gives ``gsd_cm_per_px``, m (QGC ``DistanceToSurface``).

        Raises
        ------
        InvalidInputError
            If ``gsd_cm_per_px`` is not positive and finite.
        """
        g = positive_float("gsd_cm_per_px", gsd_cm_per_px)
        return self.image_width_px * g * self.focal_length_mm / (self.sensor_width_mm * 100.0)

    def footprint(self, distance_m: float) -> tuple[float, float]:
        """Ground footprint ``(side, frontal)`` of one image at ``distance_m``, m.

        ``side`` is across the transects, ``frontal`` along them.
        """
        gsd = self.gsd_cm_per_px(distance_m)
        return self._side[1] * gsd / 100.0, self._frontal_px * gsd / 100.0

    def lane_spacing(self, distance_m: float, side_overlap_pct: float) -> float:
        """Distance between transects, m: ``side · (100 − side_overlap) / 100``.

        Raises
        ------
        InvalidInputError
            If the overlap is outside [0, 100) or the distance is not positive.
        """
        overlap = _overlap("side_overlap_pct", side_overlap_pct)
        return self.footprint(distance_m)[0] * (100.0 - overlap) / 100.0

    def trigger_distance(self, distance_m: float, frontal_overlap_pct: float) -> float:
        """Distance between shots along a transect, m: ``frontal · (100 − frontal_overlap) / 100``.

        Raises
        ------
        InvalidInputError
            If the overlap is outside [0, 100) or the distance is not positive.
        """
        overlap = _overlap("frontal_overlap_pct", frontal_overlap_pct)
        return self.footprint(distance_m)[1] * (100.0 - overlap) / 100.0

    def trigger_speed_cap(self, trigger_distance_m: float) -> float:
        """Speed cap from this camera's ``min_trigger_interval_s``, m/s (see :func:`trigger_speed_cap`)."""
        return trigger_speed_cap(trigger_distance_m, self.min_trigger_interval_s)


def blur_speed_cap(gsd_cm_per_px: float, exposure_s: float, blur_px: float = 1.0) -> float:
    """Highest speed at which motion blur stays within ``blur_px`` pixels, m/s.

    From ``v · t_exposure ≤ blur_px · GSD``: ``v = blur_px · GSD / exposure`` (GSD converted to m).
    ``blur_px`` of 0.5–1 is usual for mapping.

    Parameters
    ----------
    gsd_cm_per_px : float
        Ground sampling distance, cm/px (> 0).
    exposure_s : float
        Exposure time, s (> 0).
    blur_px : float, default 1.0
        Tolerated blur, px (> 0).

    Raises
    ------
    InvalidInputError
        If an argument is not positive and finite.
    """
    g = positive_float("gsd_cm_per_px", gsd_cm_per_px)
    t = positive_float("exposure_s", exposure_s)
    k = positive_float("blur_px", blur_px)
    return k * g / 100.0 / t


def trigger_speed_cap(trigger_distance_m: float, min_trigger_interval_s: float) -> float:
    """Highest speed at which the camera can shoot every ``trigger_distance_m``, m/s.

    ``v = trigger_distance / min_trigger_interval``; ``inf`` when the interval is 0 (no limit).

    Raises
    ------
    InvalidInputError
        If the distance is not positive and finite or the interval is negative or not finite.
    """
    d = positive_float("trigger_distance_m", trigger_distance_m)
    interval = non_negative_float("min_trigger_interval_s", min_trigger_interval_s)
    if interval == 0.0:
        return math.inf
    return d / interval


#: Cameras known by name, as ``tofly survey --camera NAME`` takes them (QGC's figures for the same
#: models).
CAMERAS: dict[str, Camera] = {
    "sony-ilce-qx1": Camera(23.2, 15.4, 5456, 3632, 16.0, name="Sony ILCE-QX1"),
}
