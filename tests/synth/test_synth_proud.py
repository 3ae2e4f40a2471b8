"""The proud pipe in an oblique side view and fouling speckle (pipetrack.synth)."""

from __future__ import annotations

import numpy as np

from pipetrack.synth import render_sample
from pipetrack.synth.noise import speckle
from pipetrack.synth.proud import PROUD_WIDTH, draw_proud_pipe

SHAPE = (96, 128)


def _seabed() -> tuple[np.ndarray, np.ndarray]:
    image = np.full((*SHAPE, 3), 0.4, np.float32)
    rows = np.linspace(3.0, 1.0, SHAPE[0], dtype=np.float32)[:, None]  # far at the top
    return image, np.ascontiguousarray(np.broadcast_to(rows, SHAPE))


def test_a_proud_pipe_is_large_crosses_the_frame_and_rests_on_the_seabed() -> None:
    in_view = 0
    for seed in range(12):
        rng = np.random.default_rng(seed)
        image, range_rel = _seabed()
        column = range_rel[:, 0].copy()
        cover, axis_xy, params = draw_proud_pipe(rng, image, range_rel)
        assert cover.shape == SHAPE
        assert cover.min() >= 0.0
        assert cover.max() <= 1.0
        assert params["width_near_px"] >= PROUD_WIDTH[0] * SHAPE[0] - 1e-6
        # the pipe's pixels take a range the seabed has (where it rests), no new one
        assert np.isin(range_rel[cover > 0], column).all()
        assert np.isfinite(image).all()
        inside = (
            (axis_xy[:, 0] >= 0)
            & (axis_xy[:, 0] < SHAPE[1])
            & (axis_xy[:, 1] >= 0)
            & (axis_xy[:, 1] < SHAPE[0])
        )
        # its near end is PROUD_WIDTH of the rows across: a large share of the
        # frame, unless a steep axis from the side leaves the frame (then the
        # sample has no pipe in view and render_sample records it as a negative)
        in_view += bool(inside.any() and (cover > 0.5).mean() > 0.05)
    assert in_view >= 8


def test_speckle_is_fine_grained_with_zero_mean_and_unit_deviation() -> None:
    tex = speckle(np.random.default_rng(0), (128, 256), grain_px=1.0)
    assert abs(float(tex.mean())) < 1e-3
    assert abs(float(tex.std()) - 1.0) < 1e-3
    # fine texture: values 16 px apart across the fibres are nearly uncorrelated
    a, b = tex[:-16].ravel(), tex[16:].ravel()
    assert abs(float(np.corrcoef(a, b)[0, 1])) < 0.2


def test_some_samples_are_proud_pipes_and_their_masks_are_large() -> None:
    proud = [
        s
        for s in (render_sample(4, i, shape=SHAPE, negative=False) for i in range(12))
        if s.params["pipe"].get("proud")
    ]
    assert proud  # PROUD[0] of the pipe samples: 4 in 10
    assert max(float(s.mask.mean()) for s in proud) > 0.15
