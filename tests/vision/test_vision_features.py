"""The 5 x 6 features, visibility, end points and direction (issue 4, point 3).

Reference values are analytic (a band of known width and position) or come
from an independent, loop-based implementation of the paper's definitions
applied to the drawn ground-truth polygon.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipetrack.vision import UNIVERSE, half_segment_edges, perceive, render_scene
from pipetrack.vision.features import fit_axis, row_profiles, segment_features
from pipetrack.vision.scenes import SceneSpec


def _features(mask: np.ndarray, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    kept = mask.astype(np.uint8)
    left, right, moment = row_profiles(kept)
    return segment_features(
        left, right, moment, half_segment_edges(mask.shape[0], n), mask.shape[1]
    )


def reference_features(mask: np.ndarray, n: int = 5) -> np.ndarray:
    """Paper Section 2.1 and paper-notes.md, written out plainly, for even sizes."""
    rows, cols = mask.shape
    seg = rows // n
    out = np.zeros((n, 6))
    for k in range(n):
        bottom = rows - k * seg
        top, middle = bottom - seg, bottom - seg // 2
        upper, lower = mask[top:middle], mask[middle:bottom]
        quads = (
            upper[:, : cols // 2],
            upper[:, cols // 2 :],
            lower[:, : cols // 2],
            lower[:, cols // 2 :],
        )
        for i, q in enumerate(quads):
            out[k, i] = q.sum() / q.size
        for i, half in ((4, upper), (5, lower)):
            c = np.nonzero(half)[1]
            out[k, i] = (c.mean() + 0.5) / cols if c.size else np.nan
        if np.isnan(out[k, 4]):
            out[k, 4] = out[k, 5]
        if np.isnan(out[k, 5]):
            out[k, 5] = out[k, 4]
        if np.isnan(out[k, 4]):
            out[k, 4:] = 0.5
    return np.clip(out, 0.0, 1.0)


def test_centred_vertical_band_is_analytic() -> None:
    mask = np.zeros((480, 640), bool)
    mask[:, 320 - 60 : 320 + 60] = True  # 120 px wide, centred
    feats, visible = _features(mask)
    # area fraction of each quarter: 60 px of its 320 px width
    np.testing.assert_allclose(feats[:, :4], 60 / 320)
    np.testing.assert_allclose(feats[:, 4:], 0.5)
    assert visible.all()
    assert feats.dtype == np.float64
    assert feats.shape == (5, 6)


def test_band_in_the_left_quarter() -> None:
    mask = np.zeros((480, 640), bool)
    mask[:, 100:200] = True
    feats, _ = _features(mask)
    np.testing.assert_allclose(feats[:, [0, 2]], 100 / 320)
    np.testing.assert_allclose(feats[:, [1, 3]], 0.0)  # not clipped to UNIVERSE[0]
    assert UNIVERSE == (0.1, 1.0)  # the paper's universe: each fuzzy system clips into it
    np.testing.assert_allclose(feats[:, 4:], 150 / 640)  # mean of col + 0.5 over 100..199


def test_missing_half_and_empty_segment_rules() -> None:
    mask = np.zeros((480, 640), bool)
    # Segment 0 (rows 384..479): pipe only in its lower half (432..479).
    mask[440:480, 500:540] = True
    feats, visible = _features(mask)
    assert feats[0, 4] == feats[0, 5] == pytest.approx(520 / 640)
    # Segments 1..4 are empty: positions 0.5, areas 0.
    np.testing.assert_allclose(feats[1:, 4:], 0.5)
    np.testing.assert_allclose(feats[1:, :4], 0.0)
    assert visible.tolist() == [True, False, False, False, False]


def test_full_mask_saturates_at_one() -> None:
    feats, _ = _features(np.ones((100, 200), bool))
    np.testing.assert_allclose(feats[:, :4], 1.0)
    np.testing.assert_allclose(feats[:, 4:], 0.5)


@pytest.mark.parametrize("cols", [63, 64, 101])
def test_mirror_is_exact_on_masks(cols: int) -> None:
    rng = np.random.default_rng(cols)
    mask = rng.random((50, cols)) > 0.7
    f, _ = _features(mask)
    g, _ = _features(mask[:, ::-1])
    np.testing.assert_allclose(g[:, [1, 0, 3, 2]], f[:, :4], atol=1e-12)
    np.testing.assert_allclose(g[:, 4:], 1 - f[:, 4:], atol=1e-12)


@pytest.mark.parametrize(
    ("angle", "offset", "far"),
    [
        (0.0, 0.0, 0.0),
        (-20.0, 0.3, 0.0),
        (15.0, -0.25, 0.0),
        (30.0, -0.5, 0.0),
        (-10.0, 0.1, 0.45),
        (8.0, 0.0, 0.25),
    ],
)
@pytest.mark.parametrize("polarity", ["light", "dark"])
def test_features_and_end_points_match_the_geometry(
    angle: float, offset: float, far: float, polarity: str
) -> None:
    pipe, floor = ((200, 200, 190), (90, 110, 100))
    spec = SceneSpec(
        angle_deg=angle,
        offset_frac=offset,
        far_row_frac=far,
        pipe_bgr=pipe if polarity == "light" else floor,
        seabed_bgr=floor if polarity == "light" else pipe,
        noise_sigma=6.0,
        blur_px=1.5,
        light="gradient",
        light_strength=0.3,
        seed=int(abs(angle * 10 + 100 * offset)),
    )
    scene = render_scene(spec)
    result = perceive(scene.image)
    assert result.status != "lost"
    assert result.polarity == polarity
    ref = reference_features(scene.truth_mask)
    # Tolerances: the mask differs from the polygon by about one pixel along
    # its edges (blur + noise), i.e. by ~2 px / 120 px of a quarter's area.
    assert np.max(np.abs(result.features - ref)) < 0.03
    assert np.mean(np.abs(result.features - ref)) < 0.01
    assert result.end_points is not None
    assert result.direction_deg is not None
    near, far_pt = result.end_points
    # The row-centre line of a tapering polygon is within a pixel or two of
    # its axis; the far end of a pipe ending in the picture is its drawn end
    # (the end cap is cut square, so the last row lies within ~1 px).
    assert near[0] == pytest.approx(scene.near_rc[0], abs=1.0)
    assert near[1] == pytest.approx(scene.near_rc[1], abs=4.0)
    assert far_pt[0] == pytest.approx(scene.far_rc[0], abs=4.0)
    assert far_pt[1] == pytest.approx(scene.far_rc[1], abs=4.0)
    assert result.direction_deg == pytest.approx(angle, abs=1.0)
    # The far end lies inside a segment (not on a cut), so the pipe is seen in
    # ceil(5 (1 - far)) segments.
    assert int(result.visible.sum()) == math.ceil(5 * (1 - far))


def test_direction_of_a_nearly_horizontal_pipe() -> None:
    # Wider than tall: the axis is fitted through column centres.
    scene = render_scene(
        SceneSpec(angle_deg=70.0, offset_frac=-0.8, width_near_px=40, width_far_px=30)
    )
    result = perceive(scene.image)
    assert result.direction_deg == pytest.approx(70.0, abs=3.0)
    near, far = result.end_points  # type: ignore[misc]
    assert near[0] > far[0]


def test_axis_of_a_single_row() -> None:
    kept = np.zeros((40, 60), np.uint8)
    kept[20, 10:50] = 1
    left, right, moment = row_profiles(kept)
    axis = fit_axis(kept, left + right, moment)
    assert axis is not None
    assert abs(axis.direction_deg) == pytest.approx(90.0)
    assert fit_axis(np.zeros((40, 60), np.uint8), np.zeros(40), np.zeros(40)) is None
