"""Segment cuts at equal image height (the paper) or equal ground distance (issue 4, point 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.vision import CameraGeometry, half_segment_edges
from pipetrack.vision.geometry import ground_distance_m


def test_equal_height_is_the_paper() -> None:
    # Paper, Section 2.1: 5 horizontal segments, bottom to top, each halved.
    assert half_segment_edges(480, 5).tolist() == [480 - 48 * j for j in range(11)]
    edges = half_segment_edges(37, 5)
    assert edges[0] == 37
    assert edges[-1] == 0
    assert np.all(np.diff(edges) <= 0)


def test_ground_distance_of_a_known_ray() -> None:
    # The centre row looks along the optical axis: d = h / tan(pitch).
    cam = CameraGeometry(height_m=2.0, pitch_deg=30.0, vfov_deg=40.0)
    assert float(ground_distance_m(240.0, 480, cam)) == pytest.approx(
        2.0 / math.tan(math.radians(30.0))
    )
    # The bottom edge looks pitch + vfov/2 down.
    assert float(ground_distance_m(480.0, 480, cam)) == pytest.approx(
        2.0 / math.tan(math.radians(50.0))
    )


@pytest.mark.parametrize(("pitch", "vfov"), [(45.0, 40.0), (30.0, 50.0), (80.0, 30.0)])
def test_equal_ground_cuts_are_equally_spaced_on_the_ground(pitch: float, vfov: float) -> None:
    rows = 480
    cam = CameraGeometry(height_m=1.5, pitch_deg=pitch, vfov_deg=vfov)
    edges = half_segment_edges(rows, 5, segmentation="equal-ground", camera=cam)
    d = ground_distance_m(edges.astype(float), rows, cam)
    steps = np.diff(d)
    # Rounding an edge to a whole row moves it by <= 0.5 px, i.e. by at most
    # |dd/dy| * 0.5 on the ground (largest at the top).
    y = np.arange(rows + 1, dtype=float)
    slope = np.max(np.abs(np.diff(ground_distance_m(y, rows, cam))))
    assert np.all(np.abs(steps - steps.mean()) <= slope + 1e-9)
    assert np.all(steps > 0)  # farther up the image


def test_a_camera_looking_straight_down_cuts_nearly_equal_heights() -> None:
    cam = CameraGeometry(height_m=1.0, pitch_deg=90.0, vfov_deg=10.0)
    ground = half_segment_edges(480, 5, segmentation="equal-ground", camera=cam)
    # d = h cot(theta) is almost linear in the row over +-5 degrees.
    assert np.max(np.abs(ground - half_segment_edges(480, 5))) <= 2


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"height_m": 0.0, "pitch_deg": 45.0, "vfov_deg": 40.0}, "height_m"),
        ({"height_m": 1.0, "pitch_deg": 15.0, "vfov_deg": 40.0}, "pitch_deg"),
        ({"height_m": 1.0, "pitch_deg": 170.0, "vfov_deg": 40.0}, "pitch_deg"),
        ({"height_m": 1.0, "pitch_deg": 45.0, "vfov_deg": 0.0}, "vfov_deg"),
        ({"height_m": float("nan"), "pitch_deg": 45.0, "vfov_deg": 40.0}, "height_m"),
        ({"height_m": "1", "pitch_deg": 45.0, "vfov_deg": 40.0}, "height_m"),
    ],
)
def test_bad_camera(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        CameraGeometry(**kwargs)  # type: ignore[arg-type]


def test_bad_segmentation() -> None:
    with pytest.raises(ConfigError, match="segmentation"):
        half_segment_edges(100, 5, segmentation="equal-angle")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="camera"):
        half_segment_edges(100, 5, segmentation="equal-ground")
