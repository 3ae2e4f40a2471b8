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

By default the equal-ground segments share out the whole stretch of seabed the
picture sees. ``ground_range_m=(near_m, far_m)`` makes them share out that
stretch instead: with ``(step_m / 2, (n + 1/2) step_m)`` segment ``k`` (1 =
bottom) spans ``(k - 1/2) step_m`` to ``(k + 1/2) step_m`` ahead, so the cut
between its halves is exactly on the row of step ``k`` and the mean of its two
positions ``x5, x6`` is, to second order, where the pipe crosses that row
(the simulator's ``segmentation = "steps"``). Cuts beyond the picture are
clipped to its edge (a segment wholly outside it holds no pipe); rows outside
the range count in no segment.

A row at edge coordinate ``y`` (0 = top edge, ``H`` = bottom edge) sees the
seabed along a ray ``theta(y) = pitch + atan((y - H/2) / f)`` below the
horizontal, with ``f = (H/2) / tan(vfov/2)``, at ground distance
``d(y) = height / tan(theta(y))`` ahead of the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal, NamedTuple

import numpy as np

from pipetrack.errors import ConfigError

__all__ = [
    "CameraGeometry",
    "SegmentCut",
    "Segmentation",
    "ground_distance_m",
    "half_segment_edges",
    "step_segments",
    "validate_ground_range",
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


def validate_ground_range(value: object) -> tuple[float, float]:
    """Check ``ground_range_m`` and return it as two floats.

    Parameters
    ----------
    value
        ``(near_m, far_m)``: two finite numbers with ``0 < near_m < far_m``.

    Returns
    -------
    tuple of float
        ``(near_m, far_m)``.

    Raises
    ------
    ConfigError
        If ``value`` is not such a pair.
    """
    if isinstance(value, tuple | list) and len(value) == 2:
        items: list[object] = list(value)
        if all(
            isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)
            for v in items
        ):
            near, far = (float(v) for v in items)  # type: ignore[arg-type]
            if math.isfinite(near) and math.isfinite(far) and 0 < near < far:
                return near, far
    raise ConfigError(
        f"ground_range_m: expected (near_m, far_m) with 0 < near_m < far_m, got {value!r}"
    )


@lru_cache(maxsize=64)
def half_segment_edges(
    rows: int,
    n_segments: int,
    *,
    segmentation: Segmentation = "equal-height",
    camera: CameraGeometry | None = None,
    ground_range_m: tuple[float, float] | None = None,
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
    ground_range_m
        ``(near_m, far_m)``, ``0 < near_m < far_m``: the stretch of seabed ahead
        of the camera that ``"equal-ground"`` segments share out; ``None``
        (default) = all the picture sees.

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
        If ``segmentation`` is unknown, ``"equal-ground"`` comes without a
        camera, or ``ground_range_m`` is invalid or given with
        ``"equal-height"``.
    """
    if ground_range_m is not None:
        ground_range_m = validate_ground_range(ground_range_m)
        if segmentation != "equal-ground":
            raise ConfigError(
                f"ground_range_m: only with segmentation='equal-ground', got {segmentation!r}"
            )
    steps = np.arange(2 * n_segments + 1, dtype=np.float64) / (2 * n_segments)
    if segmentation == "equal-height":
        edges = rows * (1.0 - steps)
    elif segmentation == "equal-ground":
        if camera is None:
            raise ConfigError(
                "camera: segmentation='equal-ground' needs camera=CameraGeometry(height_m, "
                "pitch_deg, vfov_deg); got None"
            )
        if ground_range_m is None:
            near, far = ground_distance_m(np.array([float(rows), 0.0]), rows, camera)
        else:
            near, far = ground_range_m
        distance = near + (far - near) * steps
        angle = np.arctan2(camera.height_m, distance) - math.radians(camera.pitch_deg)
        edges = rows / 2.0 + camera.focal_px(rows) * np.tan(angle)
    else:
        raise ConfigError(
            f"segmentation: expected 'equal-height' or 'equal-ground', got {segmentation!r}"
        )
    out = np.clip(np.rint(edges), 0, rows).astype(np.int64)
    if ground_range_m is None:
        out[0], out[-1] = rows, 0
    out.setflags(write=False)  # cached: shared between calls
    return out


class SegmentCut(NamedTuple):
    """Where the segments are cut, as :func:`~pipetrack.vision.perceive` options.

    ``perceive(image, **cut._asdict())`` (or ``Tracker(**cut._asdict())``).

    Attributes
    ----------
    segmentation, camera, ground_range_m
        The options of the same names (:class:`~pipetrack.vision.SegmentOptions`).
    """

    segmentation: Segmentation
    camera: CameraGeometry | None
    ground_range_m: tuple[float, float] | None


def step_segments(
    camera: CameraGeometry,
    *,
    step_m: float,
    n_segments: int = 5,
    pipe_diameter_m: float = 0.0,
) -> SegmentCut:
    """Segments centred on the rows the vehicle's steps land on.

    Segment ``k`` (1 = bottom) spans ``(k - 1/2)`` to ``(k + 1/2)`` steps
    ahead of the camera, so the cut between its halves is on the row of
    step ``k`` and the mean of its positions ``x5, x6`` is where the pipe
    crosses that row. The cut is made in the plane of the pipe's centreline,
    ``pipe_diameter_m / 2`` above the seabed (the tube's top is seen farther
    away than the seabed under it). This is the simulator's
    ``perception.segmentation = "steps"``, which ``paper_tuned.fis`` was
    tuned with.

    Parameters
    ----------
    camera
        The camera above the seabed.
    step_m
        The vehicle's step (the paper: 0.225 m), > 0.
    n_segments
        Segments, one per step.
    pipe_diameter_m
        The pipe's diameter, >= 0 and less than twice the camera height.

    Returns
    -------
    SegmentCut
        ``("equal-ground", camera at the centreline's height,
        (step_m / 2, (n_segments + 1/2) step_m))``.

    Raises
    ------
    ConfigError
        If a value is out of range.
    """
    if not isinstance(camera, CameraGeometry):
        raise ConfigError(f"camera: expected a CameraGeometry, got {camera!r}")
    for name, value in (("step_m", step_m), ("pipe_diameter_m", pipe_diameter_m)):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ConfigError(f"{name}: expected a finite number, got {value!r}")
    if not step_m > 0:
        raise ConfigError(f"step_m: expected > 0 m, got {step_m}")
    if not 0 <= pipe_diameter_m < 2 * camera.height_m:
        raise ConfigError(
            f"pipe_diameter_m: expected 0 <= d < 2 x the camera height ({camera.height_m} m), "
            f"got {pipe_diameter_m}"
        )
    if isinstance(n_segments, bool) or not isinstance(n_segments, int) or n_segments < 1:
        raise ConfigError(f"n_segments: expected an integer >= 1, got {n_segments!r}")
    axis = CameraGeometry(
        height_m=camera.height_m - 0.5 * pipe_diameter_m,
        pitch_deg=camera.pitch_deg,
        vfov_deg=camera.vfov_deg,
    )
    return SegmentCut("equal-ground", axis, (0.5 * step_m, (n_segments + 0.5) * step_m))
