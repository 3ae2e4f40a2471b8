"""Pipeline geometry: arc length, projections, the x at a row, gaps."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ScenarioError
from pipetrack.sim import make_path, project_points, x_at_y
from pipetrack.sim.pipeline import point_at

PAPER_POINTS = [
    [1.030, 0.000],
    [0.919, 0.225],
    [0.808, 0.450],
    [0.696, 0.675],
    [0.585, 0.900],
    [0.475, 1.125],
    [0.0433, 2.000],
]


def test_polyline_keeps_every_vertex_and_length() -> None:
    path = make_path([[0, 0], [0, 1], [1, 1]], spacing_m=0.07)
    for v in ([0, 0], [0, 1], [1, 1]):
        assert np.min(np.hypot(*(path.points_m - v).T)) == 0.0
    assert path.length_m == pytest.approx(2.0, abs=1e-12)


def test_x_at_y_on_the_paper_pipe_is_exact_at_the_table_rows() -> None:
    # Tables 1-2 of the paper: pipeline x at the 5 step rows.
    path = make_path(PAPER_POINTS)
    for y, x in ((0.225, 0.919), (0.45, 0.808), (0.675, 0.696), (0.9, 0.585), (1.125, 0.475)):
        assert x_at_y(path, y, near_x_m=0.75) == pytest.approx(x, abs=1e-12)


def test_x_at_y_outside_the_pipe_is_nan_and_nearest_crossing_wins() -> None:
    path = make_path([[0, 0], [0, 1]])
    assert np.isnan(x_at_y(path, 1.5, near_x_m=0.0))
    u_turn = make_path([[0, 0], [0, 1], [1, 1], [1, 0]])
    assert x_at_y(u_turn, 0.5, near_x_m=0.9) == pytest.approx(1.0)
    assert x_at_y(u_turn, 0.5, near_x_m=0.1) == pytest.approx(0.0)


def test_cross_track_sign_right_of_direction_is_positive() -> None:
    path = make_path([[0, 0], [0, 2]])  # heading +y: right is +x
    s, d = project_points(path, np.array([[0.1, 1.0], [-0.2, 0.5]]))
    np.testing.assert_allclose(s, [1.0, 0.5])
    np.testing.assert_allclose(d, [0.1, -0.2])


def test_smooth_curve_passes_through_its_points() -> None:
    pts = np.array([[0, 0], [0.3, 1.0], [0.0, 2.0], [0.5, 3.0]])
    path = make_path(pts, shape="smooth", spacing_m=0.01)
    for p in pts:
        assert np.min(np.hypot(*(path.points_m - p).T)) < 1e-9
    # smooth: no kink larger than a few degrees between samples
    d = np.diff(path.points_m, axis=0)
    ang = np.degrees(np.abs(np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))))
    assert ang.max() < 5.0


def test_gaps() -> None:
    path = make_path([[0, 0], [0, 3]], gaps_m=[[1.0, 1.5]])
    assert path.is_buried(np.array([0.5, 1.2, 2.0])).tolist() == [False, True, False]
    with pytest.raises(ScenarioError, match=r"gaps_m\[0\]"):
        make_path([[0, 0], [0, 3]], gaps_m=[[2.0, 1.0]])
    with pytest.raises(ScenarioError, match="outside the pipe"):
        make_path([[0, 0], [0, 3]], gaps_m=[[4.0, 5.0]])


def test_bad_points() -> None:
    with pytest.raises(ScenarioError, match="at least 2 points"):
        make_path([[0, 0]])
    with pytest.raises(ScenarioError, match=r"points_m\[1\]: expected a point distinct"):
        make_path([[0, 0], [0, 0], [1, 1]])
    with pytest.raises(ScenarioError, match=r"points_m\[1\]: expected finite coordinates"):
        make_path([[0, 0], [0, float("inf")]])


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-2, 2), st.floats(-2, 2)), min_size=2, max_size=6, unique=True
    ).filter(lambda p: all(np.hypot(a[0] - b[0], a[1] - b[1]) > 0.05 for a, b in pairwise(p))),
    st.floats(-3, 3),
    st.floats(-3, 3),
)
def test_projection_is_the_nearest_point(
    pts: list[tuple[float, float]], qx: float, qy: float
) -> None:
    path = make_path(pts)
    s, d = project_points(path, np.array([qx, qy]))
    foot, _ = point_at(path, float(s))
    dist = float(np.hypot(qx - foot[0], qy - foot[1]))
    assert abs(float(d)) == pytest.approx(dist, abs=1e-9)
    # no sample of the centreline is nearer than the projection
    assert dist <= float(np.min(np.hypot(*(path.points_m - [qx, qy]).T))) + 1e-9


def test_long_paths_give_the_nearest_points_and_crossings_of_every_segment() -> None:
    # a path of many segments (a spiral, 1 cm samples) is searched block by
    # block; the answers must be those of measuring every segment
    turn = np.linspace(0.0, 6 * np.pi, 80)
    radius = 1.0 + 0.3 * turn
    path = make_path(np.column_stack([radius * np.cos(turn), radius * np.sin(turn)]))
    assert len(path.points_m) > 5_000  # well past where the search goes by blocks
    a, b = path.points_m[:-1], path.points_m[1:]
    d = b - a
    rng = np.random.default_rng(18)
    for q in rng.uniform(-7.0, 7.0, (60, 2)):
        t = np.clip(np.einsum("ij,ij->i", q - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        dist = np.hypot(*(a + t[:, None] * d - q).T)
        k = int(np.argmin(dist))
        s, cross = project_points(path, q)
        assert abs(float(cross)) == pytest.approx(dist[k], abs=1e-12)
        assert float(s) == pytest.approx(path.s_m[k] + t[k] * np.hypot(*d[k]), abs=1e-9)
    for y, near in zip(rng.uniform(-7.0, 7.0, 60), rng.uniform(-7.0, 7.0, 60), strict=True):
        lo, hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
        hit = np.flatnonzero((lo <= y) & (y <= hi) & (hi > lo))
        xs = a[hit, 0] + (y - a[hit, 1]) / d[hit, 1] * d[hit, 0]
        want = float(xs[np.argmin(np.abs(xs - near))]) if hit.size else float("nan")
        assert x_at_y(path, float(y), near_x_m=float(near)) == pytest.approx(want, nan_ok=True)
