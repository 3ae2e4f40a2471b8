"""The classical line method (``method="lines"``) and ``method="hybrid"`` on drawn frames.

The behaviour pinned here is the one the module states (pipetrack.vision.lines,
after the classical trackers of Ortiz et al. and Balasuriya and Ura): the
mask is the band between the pipe's two long straight edges, converging
edges give the band below their meeting point, one edge with the other out
of the frame gives its pipe side, a thin ridge gives a thin band, a field of
short weak lines (sand ripples) is ``"lost"``, and mirroring the frame
mirrors the answer. Images are drawn here; no real footage.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.vision import Tracker, VisionOptions, perceive, perceive_with, score_mask
from pipetrack.vision.lines import (
    LineOptions,
    band_mask,
    detect_edges,
    find_band,
    find_lines,
)
from pipetrack.vision.perceive import METHODS

ROWS, COLS = 480, 640


def _seabed(seed: int, shape: tuple[int, int] = (ROWS, COLS)) -> np.ndarray:
    """A sand-coloured frame with fine blurred grain (BGR uint8)."""
    rng = np.random.default_rng(seed)
    grain = cv2.GaussianBlur(rng.normal(0, 10, shape).astype(np.float32), (0, 0), 1.5)
    base = np.array([120, 135, 110], np.float32)
    return np.clip(base + grain[..., None], 0, 255).astype(np.uint8)


def _draw(
    image: np.ndarray, polygon: list[tuple[int, int]], bgr: tuple[int, int, int]
) -> np.ndarray:
    """``image`` with ``polygon`` filled in ``bgr`` plus grain; and the polygon's bool mask."""
    truth = np.zeros(image.shape[:2], np.uint8)
    cv2.fillPoly(truth, [np.array(polygon, np.int32)], 255)
    out = image.copy()
    rng = np.random.default_rng(1)
    grain = rng.normal(0, 6, image.shape[:2])[..., None]
    pipe = np.clip(np.array(bgr, np.float64) + grain, 0, 255).astype(np.uint8)
    out[truth > 0] = pipe[truth > 0]
    return out, truth > 0


def _band_frame() -> tuple[np.ndarray, np.ndarray]:
    """A light oblique pipe with two straight parallel edges across the frame."""
    return _draw(_seabed(0), [(200, 479), (330, 479), (470, 0), (340, 0)], (200, 205, 200))


def _converging_frame() -> tuple[np.ndarray, np.ndarray]:
    """A pipe in perspective: wide at the bottom, its edges converging to a point near
    row 120 (its far end at row 130)."""
    return _draw(_seabed(2), [(230, 479), (410, 479), (324, 130), (316, 130)], (190, 200, 195))


def _one_edge_frame() -> tuple[np.ndarray, np.ndarray]:
    """A large close pipe: its upper edge in view, the lower one below the frame; a dark
    camera housing along the left border."""
    image, truth = _draw(_seabed(3), [(0, 200), (639, 60), (639, 479), (0, 479)], (185, 190, 200))
    housing = np.zeros((ROWS, COLS), np.uint8)
    cv2.fillPoly(housing, [np.array([(0, 0), (40, 0), (70, 479), (0, 479)], np.int32)], 255)
    image[housing > 0] = (25, 30, 28)
    return image, truth & (housing == 0)


def _ripples(seed: int) -> np.ndarray:
    """Sand ripples: soft, broad, sinuous, broken dark crests across the frame, like the
    SubPipe bare-seabed frames (a hard negative: long and roughly parallel, but
    neither straight nor continuous)."""
    rng = np.random.default_rng(seed)
    image = _seabed(seed).astype(np.float32)
    shade = np.zeros((ROWS, COLS), np.float32)
    for row0 in np.arange(-40, ROWS + 40, 70) + rng.uniform(0, 30):
        x = rng.uniform(-80, 0)
        while x < COLS:
            length, gap = rng.uniform(80, 200), rng.uniform(20, 60)
            xs = np.arange(x, x + length, 4.0)
            heading = np.cumsum(rng.normal(0, 0.12, xs.size)) + np.radians(rng.normal(10, 6))
            ys = row0 + np.cumsum(np.tan(np.clip(heading, -1.0, 1.0)) * 4.0)
            pts = np.stack([xs, ys], axis=1).round().astype(np.int32)
            cv2.polylines(
                shade, [pts], False, float(rng.uniform(15, 25)), int(rng.integers(16, 26))
            )
            x += length + gap
    shade = cv2.GaussianBlur(shade, (0, 0), 8.0)
    return np.clip(image - shade[..., None], 0, 255).astype(np.uint8)


def _hit_and_false(mask: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    score = score_mask(mask, truth)
    return score.hit_rows, score.false_rows


def test_the_method_is_offered_and_its_options_are_checked() -> None:
    assert "lines" in METHODS
    assert "hybrid" in METHODS
    assert VisionOptions(method="lines").method == "lines"
    with pytest.raises(ConfigError, match="method"):
        VisionOptions(method="line")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="median_px"):
        LineOptions(median_px=4)
    with pytest.raises(ConfigError, match="min_side_frac"):
        LineOptions(min_side_frac=0.9, max_side_frac=0.5)
    with pytest.raises(ConfigError, match="strip_px"):
        LineOptions(strip_px=(9, 2))


def test_a_band_between_two_straight_edges_is_found() -> None:
    image, truth = _band_frame()
    p = perceive(image, method="lines")
    assert p.status == "found"
    assert p.method == "lines"
    score = score_mask(p.mask, truth)
    assert score.iou > 0.8
    assert score.hit_rows > 0.9
    assert score.false_rows == 0.0
    # The paper's features come from the band: every segment sees the pipe.
    assert p.features.shape == (5, 6)
    assert p.visible.all()
    assert p.end_points is not None
    assert p.direction_deg is not None
    assert p.direction_deg > 0  # the band leans to the right at the top


@settings(max_examples=20, deadline=None)
@given(
    lean_deg=st.floats(-30, 30),
    centre_px=st.floats(-120, 120),
    width_px=st.floats(50, 180),
    light=st.booleans(),
)
def test_any_straight_band_is_found_on_it(
    lean_deg: float, centre_px: float, width_px: float, light: bool
) -> None:
    # A straight band crossing the frame from bottom to top, leaning up to 30 degrees,
    # lighter or darker than the seabed: the mask lies on it (issue 19's hit-row rule).
    t = np.tan(np.radians(lean_deg))
    mid = COLS / 2 + centre_px
    half = width_px / 2 / np.cos(np.radians(lean_deg))
    bottom, top = mid - t * ROWS / 2, mid + t * ROWS / 2
    polygon = [
        (bottom - half, ROWS - 1),
        (bottom + half, ROWS - 1),
        (top + half, 0),
        (top - half, 0),
    ]
    bgr = (200, 205, 200) if light else (55, 60, 58)
    image, truth = _draw(_seabed(5), [(round(x), y) for x, y in polygon], bgr)
    p = perceive(image, method="lines")
    assert p.status == "found"
    hit, false = _hit_and_false(p.mask, truth)
    assert hit >= 0.9
    assert false == 0.0


def test_converging_edges_give_the_band_between_them_not_the_wedge_beyond() -> None:
    image, truth = _converging_frame()
    p = perceive(image, method="lines")
    assert p.status == "found"
    score = score_mask(p.mask, truth)
    assert score.iou > 0.75
    assert score.hit_rows > 0.9
    # Nothing beyond the point where the two edges meet (the other wedges).
    assert not p.mask[:110].any()


def test_one_edge_with_the_other_out_of_frame_gives_its_pipe_side_without_the_housing() -> None:
    image, truth = _one_edge_frame()
    choice, _shape = find_band(image)
    assert choice.kind == "edge"
    p = perceive(image, method="lines")
    assert p.status == "low_confidence"  # acted on, flagged: one edge only
    assert "one edge" in p.reason
    hit, false = _hit_and_false(p.mask, truth)
    assert hit > 0.8
    assert false < 0.1
    # The dark housing strip at the left border is not part of the pipe.
    assert p.mask[:, :30].sum() < 0.02 * p.mask.sum()


def test_a_thin_cable_is_a_thin_band_on_it() -> None:
    image = _seabed(4)
    truth = np.zeros((ROWS, COLS), np.uint8)
    cv2.line(truth, (260, 479), (420, 0), 255, 5)
    image[truth > 0] = (60, 140, 230)  # an orange cable
    p = perceive(image, method="lines")
    assert p.status == "found"
    hit, false = _hit_and_false(p.mask, truth > 0)
    assert hit > 0.9
    assert false == 0.0
    assert p.mask.sum() < 6 * (truth > 0).sum()  # thin: a few widths of the cable


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_sand_ripples_are_lost(seed: int) -> None:
    image = _ripples(seed)
    # The ripples do give long straight Hough lines, but weak ones.
    assert find_lines(detect_edges(cv2.resize(image, (320, 240)), LineOptions()), LineOptions())
    p = perceive(image, method="lines")
    assert p.status == "lost"
    assert not p.mask.any()
    assert p.end_points is None
    assert "no strong straight edge" in p.reason or "no edge pair" in p.reason


def test_a_featureless_frame_is_lost() -> None:
    p = perceive(np.full((ROWS, COLS, 3), (90, 160, 140), np.uint8), method="lines")
    assert p.status == "lost"


@pytest.mark.parametrize("frame", [_band_frame, _converging_frame, _one_edge_frame])
def test_mirroring_the_frame_mirrors_the_answer(frame: object) -> None:
    image, _ = frame()  # type: ignore[operator]
    p = perceive(image, method="lines")
    q = perceive(np.ascontiguousarray(image[:, ::-1]), method="lines")
    assert p.status == q.status
    mirrored = q.mask[:, ::-1]
    overlap = (p.mask & mirrored).sum() / max((p.mask | mirrored).sum(), 1)
    assert overlap > 0.9
    # Position features mirror: x5, x6 (positions in [0, 1]) become 1 - x.
    seen = p.visible & q.visible
    np.testing.assert_allclose(p.features[seen, 4:], 1 - q.features[seen, 4:], atol=0.03)


def test_band_mask_scales_the_polygons_to_another_size() -> None:
    image, _truth = _band_frame()
    choice, shape = find_band(image)
    small = band_mask(choice, shape, shape)
    full = band_mask(choice, shape, (ROWS, COLS))
    assert small.shape == shape
    assert full.shape == (ROWS, COLS)
    resized = cv2.resize(small, (COLS, ROWS), interpolation=cv2.INTER_NEAREST) > 0
    overlap = (resized & (full > 0)).sum() / ((resized | (full > 0)).sum())
    assert overlap > 0.95


def test_hybrid_keeps_a_found_threshold_result_and_otherwise_asks_the_lines() -> None:
    for image in (_band_frame()[0], _one_edge_frame()[0], _ripples(10)):
        threshold = perceive(image)
        lines = perceive(image, method="lines")
        hybrid = perceive(image, method="hybrid")
        if threshold.status == "found":
            assert hybrid.method == threshold.method
            assert np.array_equal(hybrid.features, threshold.features)
        else:
            assert hybrid.method == "lines"
            assert hybrid.status == lines.status
            assert np.array_equal(hybrid.features, lines.features)
            assert "hybrid: threshold method" in hybrid.reason


def test_perceive_with_prepared_options() -> None:
    image, _ = _band_frame()
    a = perceive_with(image, VisionOptions(method="lines"))
    b = perceive(image, method="lines")
    assert np.array_equal(a.features, b.features)


def test_the_tracker_runs_the_line_method() -> None:
    image, truth = _band_frame()
    tracker = Tracker(VisionOptions(method="lines"))
    for _ in range(3):
        out = tracker.update(image)
    assert out.status == "found"
    assert out.method == "lines"
    assert score_mask(out.mask, truth).hit_rows > 0.9


def test_analyze_method_lines_from_the_cli(tmp_path: Path) -> None:
    image, _ = _band_frame()
    frame = tmp_path / "band.png"
    cv2.imwrite(str(frame), image)
    out = tmp_path / "out.jsonl"
    cmd = [sys.executable, "-m", "pipetrack", "analyze", str(frame), "-q", "--method", "lines"]
    done = subprocess.run([*cmd, "--output", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    record = json.loads(out.read_text().splitlines()[0])
    assert record["status"] == "found"


def test_every_line_option_is_reachable_from_toml_and_keywords(tmp_path: Path) -> None:
    toml = tmp_path / "v.toml"
    toml.write_text('method = "lines"\n[lines]\nmin_support = 0.6\nstrip_px = [2, 8]\n', "utf-8")
    options = VisionOptions.from_toml(toml)
    assert options.method == "lines"
    assert options.lines == LineOptions(min_support=0.6, strip_px=(2, 8))
    toml.write_text("[lines]\nmin_suport = 0.6\n", "utf-8")
    with pytest.raises(ConfigError, match=r"v\.toml: lines\.min_suport: not an option"):
        VisionOptions.from_toml(toml)
    # A flat keyword reaches the method: no stretch can span 1.5 diagonals.
    image, _ = _band_frame()
    assert perceive(image, method="lines").status == "found"
    assert perceive(image, method="lines", min_stretch_frac=1.5).status == "lost"
