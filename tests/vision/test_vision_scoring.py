"""Scores of a predicted mask against a true one, and benchmarks/bench_real.py (issue 19, point 1).

The hand-made masks are 100 rows x 200 columns, so the hit tolerance
(0.06 x width) is 12 columns and the false-row tolerance (0.08 x height) is
8 pixels; every expected value below is worked out from the drawn bands.
No realset image is used: the bench is run on a folder of synthetic scenes.
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipetrack.errors import ConfigError, ImageError
from pipetrack.vision import (
    Judgement,
    MaskScore,
    SceneSpec,
    judge,
    render_scene,
    score_mask,
)
from pipetrack.vision.scoring import false_rows, hit_rows, iou

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks" / "bench_real.py"
H, W = 100, 200


def band(col0: int, col1: int, row0: int = 20, row1: int = H) -> np.ndarray:
    """A vertical band: rows [row0, row1), columns [col0, col1)."""
    mask = np.zeros((H, W), bool)
    mask[row0:row1, col0:col1] = True
    return mask


TRUTH = band(80, 100)  # 80 rows (20..99), centre column 89.5


def test_perfect_prediction() -> None:
    s = score_mask(TRUTH, TRUTH)
    assert (s.iou, s.hit_rows, s.false_rows) == (1.0, 1.0, 0.0)
    assert (s.n_rows, s.n_true_rows, s.n_hit_rows, s.n_false_rows, s.n_pred_rows) == (
        100,
        80,
        80,
        0,
        80,
    )
    assert not s.negative
    assert judge(s, "found") == Judgement(True, "")
    assert judge(s, "low_confidence").ok  # the steering acts on it too


@pytest.mark.parametrize(
    ("shift", "expected_hit", "expected_false"),
    [
        (7, 1.0, 0.0),  # centre 7 <= 12 columns off; farthest pixel 7 <= 8 px from the pipe
        (12, 1.0, 0.8),  # centre exactly on the tolerance (inclusive); 12 > 8 px: 80 of 100 rows
        (13, 0.0, 0.8),  # centre 13 > 12 columns off
    ],
)
def test_shifted_band(shift: int, expected_hit: float, expected_false: float) -> None:
    pred = band(80 + shift, 100 + shift)
    s = score_mask(pred, TRUTH)
    assert s.iou == pytest.approx((20 - shift) / (20 + shift))
    assert s.hit_rows == expected_hit
    assert s.false_rows == expected_false
    assert judge(s, "found").ok is (expected_hit >= 0.6 and expected_false <= 0.15)


def test_empty_prediction() -> None:
    s = score_mask(np.zeros((H, W), bool), TRUTH)
    assert (s.iou, s.hit_rows, s.false_rows, s.n_pred_rows) == (0.0, 0.0, 0.0, 0)
    assert judge(s, "lost") == Judgement(False, "lost; hit rows 0.00 < 0.60")


def test_prediction_far_away() -> None:
    pred = band(150, 170, row0=40, row1=70)  # 30 rows, 50 columns right of the pipe
    s = score_mask(pred, TRUTH)
    assert (s.iou, s.hit_rows, s.false_rows) == (0.0, 0.0, 0.3)
    verdict = judge(s, "found")
    assert not verdict.ok
    assert verdict.reason == "hit rows 0.00 < 0.60; false rows 0.30 > 0.15"


def test_prediction_on_part_of_the_pipe() -> None:
    s = score_mask(band(80, 100, row0=60), TRUTH)
    assert s.hit_rows == 0.5  # rows 60..99 of 20..99
    assert s.iou == 0.5
    assert s.false_rows == 0.0
    assert judge(s, "found").reason == "hit rows 0.50 < 0.60"


def test_negatives() -> None:
    empty = np.zeros((H, W), bool)
    s = score_mask(empty, empty)
    assert (s.iou, s.false_rows) == (1.0, 0.0)
    assert math.isnan(s.hit_rows)
    assert s.negative
    assert judge(s, "lost") == Judgement(True, "")
    # a negative must be lost, whatever the mask
    assert judge(s, "found") == Judgement(False, "no pipe in view, but the status is 'found'")
    assert not judge(s, "low_confidence").ok
    # on a negative every predicted pixel is far: false rows = rows holding mask
    seen = score_mask(band(10, 30, row0=0, row1=25), empty)
    assert (seen.iou, seen.false_rows, seen.n_pred_rows) == (0.0, 0.25, 25)
    assert math.isnan(seen.hit_rows)


def test_row_centre_is_the_mean_column() -> None:
    # two blobs placed symmetrically about the true centre (89.5): the row's
    # mean column is on the pipe (hit), but the blobs are 20 px from it (false)
    pred = band(60, 70) | band(110, 120)
    s = score_mask(pred, TRUTH)
    assert s.hit_rows == 1.0
    assert s.false_rows == 0.8
    assert s.iou == 0.0


@pytest.mark.parametrize(
    ("speck", "is_false"),
    [
        ((12, 90), False),  # 8 rows above the pipe's first row: exactly 8 px
        ((11, 90), True),  # 9 px
        ((15, 105), False),  # to (20, 99): sqrt(5^2 + 6^2) = 7.81 px (city-block: 11)
        ((14, 105), True),  # to (20, 99): sqrt(6^2 + 6^2) = 8.49 px (chessboard: 6)
    ],
)
def test_false_rows_use_the_euclidean_distance(speck: tuple[int, int], is_false: bool) -> None:
    pred = TRUTH.copy()
    pred[speck] = True
    assert false_rows(pred, TRUTH) == (0.01 if is_false else 0.0)


def test_judge_bounds_are_inclusive() -> None:
    base = score_mask(TRUTH, TRUTH)
    edge = MaskScore(0.5, 0.6, 0.15, 100, 80, 48, 15, 80)
    assert judge(edge, "found").ok
    assert not judge(MaskScore(0.5, 0.59, 0.15, 100, 80, 47, 15, 80), "found").ok
    assert not judge(MaskScore(0.5, 0.6, 0.16, 100, 80, 48, 16, 80), "found").ok
    assert judge(edge, "found", min_hit_rows=0.7).reason == "hit rows 0.60 < 0.70"
    assert judge(base, "found", min_hit_rows=1.0, max_false_rows=0.0).ok
    assert base.to_dict()["hit_rows"] == 1.0


def test_the_functions_agree_with_score_mask() -> None:
    pred = band(85, 110, row0=5, row1=90)
    s = score_mask(pred, TRUTH, hit_tol_frac=0.02, false_tol_frac=0.05)
    assert s.iou == iou(pred, TRUTH)
    assert s.hit_rows == hit_rows(pred, TRUTH, tol_frac=0.02)
    assert s.false_rows == false_rows(pred, TRUTH, tol_frac=0.05)


@pytest.mark.parametrize(
    ("pred", "truth", "match"),
    [
        (TRUTH.astype(np.uint8) * 255, TRUTH, "pred: expected a bool mask, got dtype uint8"),
        (TRUTH, TRUTH.tolist(), "truth: expected a bool numpy array"),
        (TRUTH[:50], TRUTH, "differs from truth's"),
        (np.zeros((4, 4, 1), bool), np.zeros((4, 4, 1), bool), "2-D"),
        (np.zeros((0, 4), bool), np.zeros((0, 4), bool), "non-empty"),
    ],
)
def test_bad_masks(pred: object, truth: object, match: str) -> None:
    with pytest.raises(ImageError, match=match):
        score_mask(pred, truth)  # type: ignore[arg-type]
    with pytest.raises(ImageError, match=match):
        iou(pred, truth)  # type: ignore[arg-type]


def test_bad_options() -> None:
    with pytest.raises(ConfigError, match=r"tol_frac: expected a number in \[0, 1\], got 1.5"):
        hit_rows(TRUTH, TRUTH, tol_frac=1.5)
    with pytest.raises(ConfigError, match="false_tol_frac"):
        score_mask(TRUTH, TRUTH, false_tol_frac=math.nan)
    with pytest.raises(ConfigError, match="status: expected one of"):
        judge(score_mask(TRUTH, TRUTH), "seen")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="score: expected a MaskScore"):
        judge({"iou": 1.0}, "found")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="min_hit_rows"):
        judge(score_mask(TRUTH, TRUTH), "found", min_hit_rows=True)


# --- invariants, and a loop-based reference on small random masks -----------------------------

masks = st.integers(2, 24).flatmap(
    lambda rows: st.integers(2, 24).flatmap(
        lambda cols: st.tuples(
            arrays(bool, (rows, cols), elements=st.booleans()),
            arrays(bool, (rows, cols), elements=st.booleans()),
        )
    )
)


def _reference(pred: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """Hit rows and false rows, row by row and pixel by pixel, from the definitions."""
    rows, cols = pred.shape
    true_px = np.argwhere(truth)
    n_true = n_hit = n_false = 0
    for r in range(rows):
        t_cols = [c for c in range(cols) if truth[r, c]]
        p_cols = [c for c in range(cols) if pred[r, c]]
        if t_cols:
            n_true += 1
            if (
                p_cols
                and abs(sum(p_cols) / len(p_cols) - sum(t_cols) / len(t_cols)) <= 0.06 * cols
            ):
                n_hit += 1
        far = False
        for c in p_cols:
            if len(true_px) == 0:
                far = True
            else:
                d = float(np.sqrt(((true_px - (r, c)) ** 2).sum(axis=1)).min())
                far = far or d > 0.08 * rows
        n_false += far
    return (n_hit / n_true if n_true else math.nan), n_false / rows


@settings(max_examples=150, deadline=None)
@given(masks)
def test_invariants(pair: tuple[np.ndarray, np.ndarray]) -> None:
    pred, truth = pair
    s = score_mask(pred, truth)
    assert 0.0 <= s.iou <= 1.0
    assert s.iou == iou(truth, pred)  # symmetric
    assert 0.0 <= s.false_rows <= 1.0
    if truth.any():
        assert 0.0 <= s.hit_rows <= 1.0
    else:
        assert math.isnan(s.hit_rows)
    # the same scores on the mirrored and the upside-down image
    for flip in (np.fliplr, np.flipud):
        f = score_mask(flip(pred), flip(truth))
        assert f.iou == s.iou
        assert f.false_rows == s.false_rows
        assert f.hit_rows == s.hit_rows or (math.isnan(f.hit_rows) and math.isnan(s.hit_rows))
    # a perfect prediction is perfect; a prediction inside the truth has no false rows
    same = score_mask(truth, truth)
    assert (same.iou, same.false_rows) == (1.0, 0.0)
    assert same.hit_rows == 1.0 or not truth.any()
    assert false_rows(pred & truth, truth) == 0.0
    # against the definitions, computed pixel by pixel
    ref_hit, ref_false = _reference(pred, truth)
    assert s.false_rows == ref_false
    assert s.hit_rows == pytest.approx(ref_hit, nan_ok=True)


# --- benchmarks/bench_real.py ----------------------------------------------------------------


def _run_bench(realset: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PIPETRACK_REALSET": str(realset)}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, str(BENCH), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )


def test_bench_skips_when_the_realset_is_absent(tmp_path: Path) -> None:
    missing = tmp_path / "no-realset"
    out = tmp_path / "out"
    done = _run_bench(missing, "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"skipped: realset folder not found at {missing}")
    assert not out.exists()


def _write_synthetic_realset(folder: Path) -> None:
    """Synthetic scenes in the realset's layout; the test pipe's mask is on the wrong side."""
    (folder / "images").mkdir(parents=True)
    (folder / "masks").mkdir()
    base = SceneSpec(shape=(120, 160), width_near_px=24.0, width_far_px=12.0, seed=3)
    pipe = render_scene(base)
    seabed = render_scene(SceneSpec(shape=(120, 160), pipe_bgr=base.seabed_bgr, seed=4))
    wrong = np.zeros_like(pipe.truth_mask)
    wrong[:, 10:30] = True  # the pipe is in the middle
    rows = [
        ("pipe_dev", "dev", "pipe", pipe.image, pipe.truth_mask),
        ("pipe_test", "test", "pipe", pipe.image, wrong),
        ("neg_dev", "dev", "negative", seabed.image, np.zeros_like(wrong)),
        ("neg_test", "test", "negative", seabed.image, np.zeros_like(wrong)),
    ]
    with (folder / "manifest.csv").open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["file", "mask_file", "split", "category"])
        for name, split, category, image, mask in rows:
            cv2.imwrite(str(folder / "images" / f"{name}.png"), image)
            cv2.imwrite(str(folder / "masks" / f"{name}_mask.png"), mask.astype(np.uint8) * 255)
            writer.writerow([f"images/{name}.png", f"masks/{name}_mask.png", split, category])


def test_bench_reports_a_miss_and_exits_0_unless_strict(tmp_path: Path) -> None:
    realset, out = tmp_path / "realset", tmp_path / "out"
    _write_synthetic_realset(realset)
    done = _run_bench(realset, "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "choose on dev, report test" in done.stdout
    assert "[MISS (goal of issue 19, not yet met)] pipe in view judged ok" in done.stdout
    assert "[PASS] no pipe in view judged lost: 100% of 1 test images" in done.stdout
    figures = json.loads((out / "real.json").read_text(encoding="utf-8"))
    default = {im["name"]: im for im in figures["methods"]["default"]["images"]}
    assert default["pipe_dev"]["ok"]
    assert default["pipe_dev"]["iou"] > 0.8
    assert not default["pipe_test"]["ok"]
    assert default["pipe_test"]["hit_rows"] == 0.0
    assert default["neg_test"]["status"] == "lost"
    assert default["neg_test"]["hit_rows"] is None
    for name in figures["methods"]:
        sheet = cv2.imread(str(out / f"real_{name}.png"))
        assert sheet is not None
        assert sheet.shape[1] == 5 * 320
    strict = _run_bench(realset, "--out", str(out), "--strict")
    assert strict.returncode == 1
