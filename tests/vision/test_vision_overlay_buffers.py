"""Drawing a video's overlays without a new frame per frame (issue 24, point 1).

``Perception.mask_box`` gives the mask's bounding box and the mask inside it
from the working mask, without the full-size mask; ``draw_overlay(out=...)``
draws in a caller's buffer as NumPy's ``out`` does. Neither may change a
pixel: the references are ``Perception.mask`` itself and a drawing on a new
array.
"""

from __future__ import annotations

import copy

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipetrack.errors import ImageError
from pipetrack.vision import Perception, perceive, render_scene
from pipetrack.vision.image import checked_out
from pipetrack.vision.overlay import draw_overlay
from pipetrack.vision.scenes import SCENE_PRESETS


def _box_of(mask: np.ndarray) -> tuple[slice, slice] | None:
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return None
    return slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1)


def _check_box(p: Perception) -> None:
    fresh = copy.copy(p)  # nothing cached yet: the box comes from the working mask
    fresh.__dict__.pop("mask", None)
    fresh.__dict__.pop("mask_box", None)
    found = fresh.mask_box
    want = _box_of(p.mask)
    if want is None:
        assert found is None
        return
    assert found is not None
    box, crop = found
    assert box == want
    assert crop.dtype == bool
    assert not crop.flags.writeable
    assert np.array_equal(crop, p.mask[box])


@pytest.mark.parametrize("size", [(480, 640), (540, 960), (1080, 1920), (481, 643), (240, 320)])
def test_the_mask_box_is_the_full_masks_box(size: tuple[int, int]) -> None:
    # exact shrink factors 1, 2 and 4 and an odd size that is resized instead
    for name in ("staged", "haze", "weedy", "letterbox", "parallel"):
        scene = render_scene(SCENE_PRESETS[name])
        image = cv2.resize(scene.image, size[::-1], interpolation=cv2.INTER_AREA)
        _check_box(perceive(image))
    _check_box(perceive(np.full((*size, 3), 60, np.uint8)))  # bare: no box


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from([(120, 160), (360, 640), (97, 131)]))
def test_the_mask_box_of_any_frame(seed: int, size: tuple[int, int]) -> None:
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 90, (*size, 3), dtype=np.uint8)
    r0, c0 = rng.integers(0, size[0] // 2), rng.integers(0, size[1] // 2)
    image[r0 : r0 + size[0] // 2, c0 : c0 + rng.integers(4, size[1] // 3)] = 200
    _check_box(perceive(image))


def test_drawing_in_a_buffer_gives_the_same_pixels() -> None:
    out = np.full((480, 640, 3), 77, np.uint8)  # stale pixels must not show through
    for name in ("staged", "haze", "weedy"):
        scene = render_scene(SCENE_PRESETS[name])
        p = perceive(scene.image)
        for image in (scene.image, scene.image[:, :, 1], None):
            want = draw_overlay(p, image, set_points=[90.0, 60.0, 120.0, 0.0, 180.0])
            got = draw_overlay(p, image, set_points=[90.0, 60.0, 120.0, 0.0, 180.0], out=out)
            assert got is out
            assert np.array_equal(got, want)
        assert np.array_equal(p.overlay(scene.image, out=out), p.overlay(scene.image))


def test_rgb_input_drawn_in_a_buffer() -> None:
    scene = render_scene(SCENE_PRESETS["staged"])
    rgb = np.ascontiguousarray(scene.image[:, :, ::-1])
    p = perceive(rgb, color_order="rgb")
    out = np.empty((480, 640, 3), np.uint8)
    assert np.array_equal(draw_overlay(p, rgb, out=out), draw_overlay(p, rgb))


@pytest.mark.parametrize(
    ("out", "says"),
    [
        (np.empty((480, 640, 3), np.float32), "float32 array of shape (480, 640, 3)"),
        (np.empty((240, 320, 3), np.uint8), "uint8 array of shape (240, 320, 3)"),
        (np.empty((480, 640), np.uint8), "uint8 array of shape (480, 640)"),
        (np.empty((480, 1280, 3), np.uint8)[:, ::2], "read-only or non-contiguous"),
        ([[0]], "got list"),
    ],
)
def test_a_bad_buffer_is_refused(out: object, says: str) -> None:
    p = perceive(render_scene(SCENE_PRESETS["staged"]).image)
    with pytest.raises(ImageError, match=r"^out: expected a writable C-contiguous") as info:
        draw_overlay(p, None, out=out)  # type: ignore[arg-type]
    assert says in str(info.value)


def test_a_read_only_buffer_is_refused() -> None:
    out = np.empty((4, 5, 3), np.uint8)
    out.flags.writeable = False
    with pytest.raises(ImageError, match="read-only or non-contiguous"):
        checked_out(out, (4, 5))
    assert checked_out(np.empty((4, 5, 3), np.uint8), (4, 5)).shape == (4, 5, 3)
