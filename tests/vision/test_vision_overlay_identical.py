"""The overlay blends the pipe's tint inside the mask's bounding box only (issue 24, point 1).

Every pixel must stay what the drawing before issue 24 gave: the reference
is that drawing itself, kept verbatim in ``overlay_reference.py`` (from
commit 22a11a0, where the tint was blended over the whole frame).
"""

from __future__ import annotations

import copy

import cv2
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from overlay_reference import reference_draw_overlay

from pipetrack.vision import Perception, perceive, render_scene
from pipetrack.vision.overlay import draw_overlay
from pipetrack.vision.scenes import SCENE_PRESETS


def _with_mask(perception: Perception, mask: np.ndarray) -> Perception:
    """A copy of ``perception`` whose (cached) ``mask`` is ``mask``."""
    other = copy.copy(perception)
    other.__dict__["mask"] = mask  # functools.cached_property keeps its value in __dict__
    return other


def _same(perception: Perception, image: np.ndarray | None, points: list[float] | None) -> None:
    got = draw_overlay(perception, image, set_points=points)
    want = reference_draw_overlay(perception, image, set_points=points)
    assert got.dtype == want.dtype
    assert got.shape == want.shape
    differ = np.count_nonzero(np.any(got != want, axis=2))
    assert differ == 0, f"{differ} pixels differ"


def test_every_scene_is_drawn_pixel_for_pixel_as_before() -> None:
    for name, preset in SCENE_PRESETS.items():
        scene = render_scene(preset)
        p = perceive(scene.image)
        for image in (scene.image, scene.image[:, :, 1], None):
            _same(p, image, None)
        _same(p, scene.image, [90.0, 60.0, 120.0, 0.0, 180.0])
        assert name  # every preset was drawn


def test_a_full_hd_frame_is_drawn_as_before() -> None:
    scene = render_scene(SCENE_PRESETS["staged"])
    big = cv2.resize(scene.image, (1920, 1080), interpolation=cv2.INTER_LINEAR)
    p = perceive(big)
    assert p.mask.any()
    assert not p.mask.all()
    _same(p, big, [80.0, 85.0, 90.0, 95.0, 100.0])


@st.composite
def frames_and_masks(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    rows = draw(st.integers(24, 160))
    cols = draw(st.integers(24, 200))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (rows, cols, 3), dtype=np.uint8)
    mask = np.zeros((rows, cols), np.uint8)
    for _ in range(draw(st.integers(0, 3))):  # 0 blobs: an empty mask
        r0, r1 = sorted(draw(st.integers(0, rows)) for _ in range(2))
        c0, c1 = sorted(draw(st.integers(0, cols)) for _ in range(2))
        mask[r0:r1, c0:c1] = 1
        if draw(st.booleans()):  # holes and ragged edges inside the box
            mask &= (rng.random((rows, cols)) < 0.7).astype(np.uint8)
    return image, mask.astype(bool)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frames_and_masks(), st.booleans())
def test_any_mask_is_tinted_as_before(case: tuple[np.ndarray, np.ndarray], on_mask: bool) -> None:
    image, mask = case
    p = _with_mask(perceive(image), mask)
    _same(p, None if on_mask else image, None)
