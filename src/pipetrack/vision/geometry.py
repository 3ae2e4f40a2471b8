"""Where the segments are cut: equal image height (the paper) or equal ground distance.

The paper cuts the image, bottom to top, into 5 segments of equal height, one
per vehicle step. A forward-looking camera sees the seabed in perspective, so
equal image heights are unequal ground distances (the top segment covers far
more ground). ``segmentation="equal-ground"`` cuts instead at equal ground
distance along the seabed, given a pinhole camera at ``height_m`` above a flat
seabed, pitched down by ``pitch_deg`` (the optical axis below the horizontal),
with vertical field of view ``vfov_deg`` spanning the picture's height and the
principal point at its centre. The halves of each segment (sub-segments 5 and
6) are cut at the segment's ground midpoint, so all ``2 n`` cuts are equally
spaced on the ground.

A row at edge coordinate ``y`` (0 = top edge, ``H`` = bottom edge) sees the
seabed along a ray ``theta(y) = pitch + atan((y - H/2) / f)`` below the
horizontal, with ``f = (H/2) / tan(vfov/2)``, at ground distance
``d(y) = height / tan(theta(y))`` ahead of the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from pipetrack.errors import ConfigError

__all__ = [
    "CameraGeometry",
    "Segmentation",
    "ground_distance_m",
    "half_segment_edges",
]

Segmentation = Literal["equal-height", "equal-ground"]


@dataclass(frozen=True)
class CameraGeometry:
    """A forward-looking pinhole camera above a flat seabed.

    Parameters
    ----------
    height_m
        Height of the camera above the seabed, metres (> 0).
    pitch_deg
        Angle of the optical axis below the horizontal, degrees. The whole
        picture must see the seabed: ``pitch_deg - vfov_deg / 2 > 0`` and
        ``pitch_deg + vfov_deg / 2 < 180``.
    vfov_deg
        Vertical field of view of the picture, degrees, in (0, 180).

    Raises
    ------
    ConfigError
        If a value is out of range (the message names it).
    """

    height_m: float
    pitch_deg: float
    vfov_deg: float

    def __post_init__(self) -> None:
        for name in ("height_m", "pitch_deg", "vfov_deg"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"CameraGeometry.{name}: expected a number, got {value!r}")
            if not math.isfinite(value):
                raise ConfigError(f"CameraGeometry.{name}: expected a finite number, got {value}")
        if self.height_m <= 0:
            raise ConfigError(f"CameraGeometry.height_m: expected > 0 m, got {self.height_m}")
        if not 0 < self.vfov_deg < 180:
            raise ConfigError(
                f"CameraGeometry.vfov_deg: expected a value in (0, 180), got {self.vfov_deg}"
            )
        top = self.pitch_deg - self.vfov_deg / 2
        bottom = self.pitch_deg + self.vfov_deg / 2
        if top <= 0 or bottom >= 180:
            raise ConfigError(
                f"CameraGeometry.pitch_deg: {self.pitch_deg} with vfov_deg {self.vfov_deg} puts "
                f"the top ray {top:g} deg below the horizontal; the whole picture must see the "
                "seabed (pitch_deg - vfov_deg/2 > 0 and pitch_deg + vfov_deg/2 < 180)"
            )

    def focal_px(self, rows: int) -> float:
        """Focal length in pixels for a picture of ``rows`` rows."""
        return (rows / 2.0) / math.tan(math.radians(self.vfov_deg) / 2.0)


def ground_distance_m(y_edge: np.ndarray | float, rows: int, camera: CameraGeometry) -> np.ndarray:
    """Ground distance ahead of the camera seen at image row edge ``y_edge``.

    Parameters
    ----------
    y_edge
        Row edge coordinate(s): 0 is the top edge, ``rows`` the bottom edge.
    rows
        Picture height in pixels.
    camera
        The camera.

    Returns
    -------
    numpy.ndarray
        Distances in metres (float64, same shape as ``y_edge``).
    """
    y = np.asarray(y_edge, dtype=np.float64)
    theta = math.radians(camera.pitch_deg) + np.arctan((y - rows / 2.0) / camera.focal_px(rows))
    return np.asarray(camera.height_m / np.tan(theta))


@lru_cache(maxsize=64)
def half_segment_edges(
    rows: int,
    n_segments: int,
    *,
    segmentation: Segmentation = "equal-height",
    camera: CameraGeometry | None = None,
) -> np.ndarray:
    """Row edges of the ``2 n`` half segments, bottom first.

    Parameters
    ----------
    rows
        Picture height in pixels.
    n_segments
        Number of segments ``n``.
    segmentation
        ``"equal-height"`` (the paper) or ``"equal-ground"`` (needs ``camera``).
    camera
        The camera, for ``"equal-ground"``.

    Returns
    -------
    numpy.ndarray
        Read-only int64 array (cached) of ``2 n + 1`` edges, from ``rows`` (the
        bottom edge) down to
        0 (the top edge); segment ``k`` (0 = bottom) has its lower half in rows
        ``[e[2k+1], e[2k])`` and its upper half in ``[e[2k+2], e[2k+1])``.

    Raises
    ------
    ConfigError
        If ``segmentation`` is unknown, or ``"equal-ground"`` without a camera.
    """
    steps = np.arange(2 * n_segments + 1, dtype=np.float64) / (2 * n_segments)
    if segmentation == "equal-height":
        edges = rows * (1.0 - steps)
    elif segmentation == "equal-ground":
        if camera is None:
            raise ConfigError(
                "camera: segmentation='equal-ground' needs camera=CameraGeometry(height_m, "
                "pitch_deg, vfov_deg); got None"
            )
        near, far = ground_distance_m(np.array([float(rows), 0.0]), rows, camera)
        distance = near + (far - near) * steps
        angle = np.arctan2(camera.height_m, distance) - math.radians(camera.pitch_deg)
        edges = rows / 2.0 + camera.focal_px(rows) * np.tan(angle)
    else:
        raise ConfigError(
            f"segmentation: expected 'equal-height' or 'equal-ground', got {segmentation!r}"
        )
    out = np.clip(np.rint(edges), 0, rows).astype(np.int64)
    out[0], out[-1] = rows, 0
    out.setflags(write=False)  # cached: shared between calls
    return out
