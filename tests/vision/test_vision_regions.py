"""Letterbox bars, 8-connected labelling, the kept region and shape checks (issue 4, point 2)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.vision import perceive, render_scene
from pipetrack.vision.regions import (
    LABEL_DOWNSCALES,
    find_picture,
    select_region,
    upsample_binary,
    validate_label_downscale,
)
from pipetrack.vision.scenes import SCENE_PRESETS, scene_preset


def _blobs() -> np.ndarray:
    mask = np.zeros((120, 160), np.uint8)
    mask[10:20, 10:30] = 255  # 200 px
    mask[40:100, 100:110] = 255  # 600 px, the largest, elongated
    mask[60:80, 20:40] = 255  # 400 px
    return mask


@pytest.mark.parametrize("factor", LABEL_DOWNSCALES)
def test_largest_region_is_kept(factor: int) -> None:
    kept, stats = select_region(_blobs(), label_downscale=factor, shape_checks=False)
    expected = np.zeros((120, 160), np.uint8)
    expected[40:100, 100:110] = 1
    assert np.array_equal(kept, expected)  # the blobs are > 2 x factor apart
    assert stats.n_regions == 3
    assert stats.kept_area_px == 600
    assert stats.bbox == (40, 100, 100, 110)
    # counted in whole cells of the pooled mask: 400 px rounds up to at most
    # 3 x 3 cells of 8 x 8 px
    assert 400 / (120 * 160) <= stats.second_area_frac <= 576 / (120 * 160)
    # A 60 x 10 box has axis ratio 6; measured on cells of `factor` pixels the
    # 10 px width rounds up to whole cells (12 px at 4, 16 px at 8).
    expected_elong = {1: 6.0, 2: 6.0, 4: 5.0, 8: 4.0}[factor]
    assert stats.elongation == pytest.approx(expected_elong, rel=0.02)


def test_eight_connectivity_joins_diagonal_neighbours() -> None:
    # Paper, Section 2.1: regions are labelled by 8-connectivity.
    mask = np.zeros((40, 40), np.uint8)
    mask[5:15, 5:15] = 255
    mask[15:25, 15:25] = 255  # touches the first only at a corner
    _, stats = select_region(mask, label_downscale=1, shape_checks=False)
    assert stats.n_regions == 1
    assert stats.kept_area_px == 200


def test_shape_checks_prefer_a_pipe_over_a_bigger_blob() -> None:
    mask = np.zeros((200, 200), np.uint8)
    cv2.circle(mask, (60, 60), 40, 255, -1)  # ~5000 px, round
    mask[:, 160:175] = 255  # 3000 px, a pipe-like band
    kept, stats = select_region(mask, label_downscale=1)
    assert kept[:, 160:175].all()
    assert not kept[60, 60]
    assert any("elongation" in r for r in stats.rejected)
    kept_any, _ = select_region(mask, label_downscale=1, shape_checks=False)
    assert kept_any[60, 60] == 1  # the paper's rule keeps the largest


def test_shape_checks_reject_small_regions() -> None:
    mask = np.zeros((200, 200), np.uint8)
    mask[10:14, 10:60] = 255  # 200 px = 0.5 % of the picture
    kept, stats = select_region(mask, label_downscale=1, min_area_frac=0.01)
    assert not kept.any()
    assert stats.bbox is None
    assert "min_area_frac" in stats.rejected[0]


def test_empty_mask() -> None:
    kept, stats = select_region(np.zeros((64, 64), np.uint8))
    assert not kept.any()
    assert stats.n_regions == 0
    assert stats.bbox is None
    assert stats.rejected == ("no region",)


@pytest.mark.parametrize("factor", LABEL_DOWNSCALES)
def test_upsample_binary_equals_kron(factor: int) -> None:
    cells = (np.random.default_rng(factor).random((7, 9)) > 0.5).astype(np.uint8)
    assert np.array_equal(
        upsample_binary(cells, factor), np.kron(cells, np.ones((factor, factor), np.uint8))
    )


@pytest.mark.parametrize("value", [0, 3, 16, True, 2.0, "4"])
def test_bad_label_downscale(value: object) -> None:
    with pytest.raises(ConfigError, match="label_downscale"):
        validate_label_downscale(value)


@pytest.mark.parametrize(
    ("top", "bottom", "left", "right"),
    [(60, 60, 0, 0), (0, 0, 80, 80), (40, 30, 20, 0), (0, 0, 0, 0)],
)
def test_bars_are_found_exactly(top: int, bottom: int, left: int, right: int) -> None:
    gray = cv2.cvtColor(render_scene(SCENE_PRESETS["staged"]).image, cv2.COLOR_BGR2GRAY)
    rows, cols = gray.shape
    gray[:top] = 0
    gray[rows - bottom :] = 16  # video black
    gray[:, :left] = 3
    gray[:, cols - right :] = 0
    pic = find_picture(gray)
    assert (pic.row0, pic.row1, pic.col0, pic.col1) == (top, rows - bottom, left, cols - right)


def test_a_subtitle_on_the_bar_does_not_break_it() -> None:
    gray = np.full((240, 320), 120, np.uint8)
    gray[:40] = 0
    cv2.putText(gray, "1 2 3", (100, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.6, 255, 1)
    assert find_picture(gray).row0 == 40


def test_a_black_frame_has_no_bars() -> None:
    pic = find_picture(np.zeros((100, 100), np.uint8))
    assert (pic.row0, pic.row1, pic.col0, pic.col1) == (0, 100, 0, 100)


def test_letterbox_bars_never_become_the_pipeline() -> None:
    # A dark pipe in letterboxed footage: the bars are the darkest thing in
    # the frame. With bar detection off and a band that takes black, the bars
    # are kept (so this test can fail); with it on they never are.
    scene = render_scene(scene_preset("weedy", letterbox_px=50))
    result = perceive(scene.image)
    assert result.picture == (50, 430, 0, 640)
    assert not result.mask[:50].any()
    assert not result.mask[430:].any()
    assert result.polarity == "dark"
    inter = np.logical_and(result.mask, scene.truth_mask).sum()
    assert inter / np.logical_or(result.mask, scene.truth_mask).sum() > 0.9
    naive = perceive(scene.image, band=(-1, 30), letterbox=False, shape_checks=False)
    assert naive.mask[:50].all() or naive.mask[430:].all()


def test_text_overlay_is_not_the_pipeline() -> None:
    # Bold white text at the top left and a faint pipe on the right.
    scene = render_scene(
        scene_preset("haze", offset_frac=0.5, angle_deg=0.0, text="DIVE 14  DEPTH 31.2 M  HDG 274")
    )
    result = perceive(scene.image)
    assert result.status != "lost"
    _r0, c0, _r1, _c1 = result.components.bbox  # type: ignore[misc]
    assert c0 > 320  # the kept region is the pipe, right of the centre
    assert not result.mask[:45, :320].any()


def _broken_pipe() -> np.ndarray:
    """A vertical pipe 12 px wide broken by a 16-row gap (a weed-covered stretch)."""
    mask = np.zeros((240, 320), np.uint8)
    mask[130:240, 150:162] = 255  # the near part, 1320 px (kept)
    mask[20:114, 152:164] = 255  # the far part beyond the gap, 1128 px, in line
    return mask


@pytest.mark.parametrize("factor", [1, 4])
def test_a_pipe_broken_by_a_gap_is_joined(factor: int) -> None:
    mask = _broken_pipe()
    kept, stats = select_region(mask, label_downscale=factor)
    assert stats.joined == 1
    assert np.array_equal(kept, (mask > 0).astype(np.uint8))
    assert stats.bbox == (20, 150, 240, 164)
    assert stats.kept_area_px == 1320 + 1128
    assert stats.second_area_frac == 0.0
    # the paper's rule (one region): only the near part
    alone, one = select_region(mask, label_downscale=factor, join_collinear=False)
    assert one.joined == 0
    assert alone.sum() == 1320


def test_join_keeps_out_what_is_beside_round_or_across() -> None:
    mask = _broken_pipe()
    mask[140:200, 200:212] = 255  # a parallel bar beside the pipe (a shadow, a cable)
    cv2.circle(mask, (158, 10), 8, 255, -1)  # a round blob beyond and in line (a stone)
    mask[60:72, 200:300] = 255  # a bar across, beyond the kept part
    kept, stats = select_region(mask, label_downscale=1)
    assert stats.joined == 1  # only the far part of the pipe
    assert kept[140:200, 200:212].sum() == 0
    assert kept[60:72, 200:300].sum() == 0
    assert kept[2:18, 150:166].sum() == 0
    assert kept[20:114, 152:164].all()


def _gap_at_the_top(stub_rows: slice, stub_cols: slice) -> np.ndarray:
    """The near part of a 12 px pipe and, beyond a buried gap, a short stub of it."""
    mask = np.zeros((240, 320), np.uint8)
    mask[130:240, 150:162] = 255  # the near part (kept)
    mask[stub_rows, stub_cols] = 255
    return mask


@pytest.mark.parametrize("factor", [1, 4])
def test_a_far_stretch_cut_by_the_picture_edge_is_joined(factor: int) -> None:
    # Only the last 12 rows of the pipe beyond the gap are in the picture:
    # 12 x 12 px, elongation 1, too short to pass JOIN_MIN_ELONGATION, but it
    # leaves the picture at the top, on the kept part's axis and as wide.
    mask = _gap_at_the_top(slice(0, 12), slice(151, 163))
    kept, stats = select_region(mask, label_downscale=factor)
    assert stats.joined == 1
    assert np.array_equal(kept, (mask > 0).astype(np.uint8))
    assert stats.second_area_frac == 0.0
    # the same stub inside the picture is a blob beyond the pipe (a stone)
    inside = _gap_at_the_top(slice(8, 20), slice(151, 163))
    kept, stats = select_region(inside, label_downscale=factor)
    assert stats.joined == 0
    assert kept[8:20].sum() == 0


@pytest.mark.parametrize(
    ("rows", "cols", "why"),
    [
        (slice(0, 12), slice(176, 188), "off the axis by 2 widths"),
        (slice(0, 24), slice(144, 168), "twice as wide as the pipe"),
    ],
)
def test_a_blob_at_the_picture_edge_is_joined_only_on_the_axis(
    rows: slice, cols: slice, why: str
) -> None:
    kept, stats = select_region(_gap_at_the_top(rows, cols), label_downscale=1)
    assert stats.joined == 0, why
    assert kept[rows, cols].sum() == 0, why


def test_perceive_sees_the_stub_beyond_a_gap_at_the_top() -> None:
    image = np.full((240, 320, 3), 90, np.uint8)
    image[_gap_at_the_top(slice(0, 12), slice(151, 163)) > 0] = 200
    joined = perceive(image)
    assert joined.components.joined == 1
    assert joined.visible[-1]  # the top segment holds the stub
    alone = perceive(image, join_collinear=False)
    assert not alone.visible[-1]


def test_perceive_sees_the_far_part_of_a_broken_pipe() -> None:
    # Segment features: with the join, the far segments hold pipe; without, they do not.
    image = np.full((240, 320, 3), 90, np.uint8)
    image[_broken_pipe() > 0] = 200
    joined = perceive(image)
    alone = perceive(image, join_collinear=False)
    assert joined.components.joined == 1
    assert joined.visible.all()
    assert not alone.visible[-1]
    with pytest.raises(ConfigError, match="join_collinear"):
        perceive(image, join_collinear="yes")  # type: ignore[arg-type]
