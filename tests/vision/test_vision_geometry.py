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


def test_ground_range_centres_each_segment_on_its_step_row() -> None:
    # The simulator's "steps" cut: segment k spans (k - 1/2) to (k + 1/2)
    # steps ahead, so the cut between its halves (edge 2k - 1, 1-based k) is
    # the row that sees k steps ahead. The camera of docs/simulator.md.
    rows, step_m = 480, 0.225
    cam = CameraGeometry(height_m=0.7, pitch_deg=49.5, vfov_deg=49.0)
    edges = half_segment_edges(
        rows, 5, segmentation="equal-ground", camera=cam, ground_range_m=(0.1125, 1.2375)
    )
    y = np.arange(rows + 1, dtype=float)
    slope = np.max(np.abs(np.diff(ground_distance_m(y, rows, cam))))
    middles = ground_distance_m(edges[1::2].astype(float), rows, cam)
    assert np.allclose(middles, step_m * np.arange(1, 6), atol=slope)
    # 0.1125 m is below the picture's nearest row (0.20 m): clipped to the bottom edge;
    # 1.2375 m is short of its farthest (1.50 m): the rows above count in no segment.
    assert edges[0] == rows
    assert 0 < edges[-1] < rows // 4
    assert float(ground_distance_m(float(edges[-1]), rows, cam)) == pytest.approx(
        1.2375, abs=slope
    )
    assert np.all(np.diff(edges) <= 0)


def test_ground_range_beyond_the_picture_leaves_segments_empty() -> None:
    cam = CameraGeometry(height_m=0.7, pitch_deg=49.5, vfov_deg=49.0)
    edges = half_segment_edges(
        480, 5, segmentation="equal-ground", camera=cam, ground_range_m=(1.0, 30.0)
    )
    assert edges[0] < 480
    assert edges[-1] == 0
    assert np.count_nonzero(np.diff(edges) == 0) >= 1  # far halves squeezed to no rows


@pytest.mark.parametrize(
    "value", [(0.0, 1.0), (1.0, 0.5), (0.2,), "near", (0.1, float("inf")), (True, 2.0)]
)
def test_bad_ground_range(value: object) -> None:
    cam = CameraGeometry(height_m=0.7, pitch_deg=49.5, vfov_deg=49.0)
    with pytest.raises(ConfigError, match="ground_range_m"):
        half_segment_edges(
            480,
            5,
            segmentation="equal-ground",
            camera=cam,
            ground_range_m=value,  # type: ignore[arg-type]
        )


def test_ground_range_needs_equal_ground() -> None:
    with pytest.raises(ConfigError, match=r"ground_range_m.*equal-ground"):
        half_segment_edges(480, 5, ground_range_m=(0.1, 1.0))


def test_step_segments_cut_in_the_plane_of_the_pipe_axis() -> None:
    # docs/simulator.md: the camera of the simulator, an 8 cm pipe, 22.5 cm steps
    from pipetrack.vision import SegmentCut, step_segments

    cam = CameraGeometry(height_m=0.7, pitch_deg=49.5, vfov_deg=49.0)
    cut = step_segments(cam, step_m=0.225, pipe_diameter_m=0.08)
    assert isinstance(cut, SegmentCut)
    assert cut.segmentation == "equal-ground"
    assert cut.camera is not None
    assert cut.camera.height_m == pytest.approx(0.66)
    assert (cut.camera.pitch_deg, cut.camera.vfov_deg) == (49.5, 49.0)
    assert cut.ground_range_m == pytest.approx((0.1125, 1.2375))
    edges = half_segment_edges(480, 5, **cut._asdict())
    # the middle of segment k sees the centreline plane k steps ahead
    middles = ground_distance_m(edges[1::2].astype(float), 480, cut.camera)
    np.testing.assert_allclose(middles, 0.225 * np.arange(1, 6), atol=0.01)
    flat = step_segments(cam, step_m=0.225, n_segments=3)
    assert flat.camera == cam
    assert flat.ground_range_m == pytest.approx((0.1125, 0.7875))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"step_m": 0.0}, "step_m"),
        ({"step_m": float("nan")}, "step_m"),
        ({"step_m": 0.2, "pipe_diameter_m": 1.4}, "pipe_diameter_m"),
        ({"step_m": 0.2, "pipe_diameter_m": -0.1}, "pipe_diameter_m"),
        ({"step_m": 0.2, "n_segments": 0}, "n_segments"),
    ],
)
def test_bad_step_segments(kwargs: dict[str, object], name: str) -> None:
    from pipetrack.vision import step_segments

    cam = CameraGeometry(height_m=0.7, pitch_deg=49.5, vfov_deg=49.0)
    with pytest.raises(ConfigError, match=name):
        step_segments(cam, **kwargs)  # type: ignore[arg-type]
