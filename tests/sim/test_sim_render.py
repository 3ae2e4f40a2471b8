"""Rendering sanity: perspective, occlusion, the water model, determinism, mirror."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from sim_helpers import small

from pipetrack.sim import (
    World,
    builtin_scenario,
    loads_scenario,
    project,
    render_frame,
    world_to_camera,
)

ACROSS = """
name = "across"
seed = 3
[envelope]
width_m = 1.5
length_m = 2.0
[pipeline]
points_m = [[-1.0, {near_y}], [2.5, {near_y}]]
diameter_m = {near_d}
appearance = "dark"
[seabed]
rocks_per_m2 = 0.0
weeds_per_m2 = 0.0
ripple_amplitude = 0.0
{far}
[light]
lamp = 0.0
vignetting = 0.0
[camera]
width_px = 320
height_px = 240
exposure = 1.0
marine_snow = 0
"""
FAR = """
[[distractors]]
points_m = [[-1.0, 0.8], [2.5, 0.8]]
diameter_m = 0.05
albedo_rgb = [0.0, 1.0, 0.0]
"""


def test_frame_shape_dtype_and_determinism() -> None:
    w = World.from_scenario(small(builtin_scenario("paper"), 200, 150))
    a = render_frame(w, (0.75, 0.0, 0.0), frame_index=3)
    assert a.shape == (150, 200, 3)
    assert a.dtype == np.uint8
    np.testing.assert_array_equal(a, render_frame(w, (0.75, 0.0, 0.0), frame_index=3))
    assert not np.array_equal(a, render_frame(w, (0.75, 0.0, 0.0), frame_index=4))
    clean = render_frame(w, (0.75, 0.0, 0.0), frame_index=3, noise=False)
    np.testing.assert_array_equal(
        clean, render_frame(w, (0.75, 0.0, 0.0), frame_index=9, noise=False)
    )
    # same scenario and seed -> same world -> same image
    w2 = World.from_scenario(small(builtin_scenario("paper"), 200, 150))
    np.testing.assert_array_equal(a, render_frame(w2, (0.75, 0.0, 0.0), frame_index=3))


def test_pipe_nearer_looks_wider_as_the_pinhole_predicts() -> None:
    # a pure red pipe: its pixels have almost no green, the sand (and the
    # pipe's contact shadow, at most 25 % darker) keeps most of its green
    sc = small(builtin_scenario("straight"), 320, 240).updated(
        {"pipeline.albedo_rgb": [1.0, 0.0, 0.0], "light.lamp": 0.0, "camera.marine_snow": 0}
    )
    bare = sc.updated({"pipeline.gaps_m": [[0.0, 5.5]], "pipeline.mound": False})
    pose = (0.75, 0.0, 0.0)
    with_pipe = render_frame(World.from_scenario(sc), pose, noise=False).astype(float)
    without = render_frame(World.from_scenario(bare), pose, noise=False).astype(float)
    mask = with_pipe[..., 1] < 0.5 * without[..., 1]
    widths = mask.sum(axis=1)
    cam = World.from_scenario(sc).camera
    for row in (225, 150, 60):
        # the row's ray meets the pipe's axis height (r = 4 cm) here:
        y_axis = float(cam.ground_distance_of_row(row)) * (0.7 - 0.04) / 0.7
        z_cam = world_to_camera(
            np.array([0.75, y_axis, 0.04]), x_m=0.75, y_m=0.0, heading_deg=0.0, camera=cam
        )[2]
        predicted = cam.fx * sc.pipeline.diameter_m / z_cam
        assert widths[row] == pytest.approx(predicted, rel=0.15, abs=2)
    assert widths[225] > widths[150] > widths[60] > 0


def test_projected_centreline_lies_on_the_rendered_pipe() -> None:
    sc = small(builtin_scenario("paper"), 320, 240).updated({"camera.marine_snow": 0})
    w = World.from_scenario(sc)
    bare = World.from_scenario(
        sc.updated({"pipeline.gaps_m": [[0.0, 2.3]], "pipeline.mound": False})
    )
    img = render_frame(w, (0.75, 0.0, 0.0), noise=False).astype(int)
    ref = render_frame(bare, (0.75, 0.0, 0.0), noise=False).astype(int)
    mask = (img - ref).sum(axis=2) > 60
    top = np.column_stack([w.path.points_m, np.full(len(w.path.points_m), 0.08)])
    cam_pts = world_to_camera(top, x_m=0.75, y_m=0.0, heading_deg=0.0, camera=w.camera)
    uv = project(cam_pts[cam_pts[:, 2] > 0.1], w.camera)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < 319) & (uv[:, 1] >= 0) & (uv[:, 1] < 239)
    cols, rows = np.round(uv[inside]).astype(int).T
    assert inside.sum() > 50
    assert mask[rows, cols].mean() > 0.97


def test_near_pipe_occludes_the_far_pipe() -> None:
    # camera 0.7 m up at y = 0; the sight line over the top of a 0.3 m pipe at
    # y = 0.55 meets the seabed at 0.55 * 0.7 / 0.4 = 0.96 m, beyond the thin
    # pipe at 0.8 m: the thin pure-green pipe must be completely hidden.
    both = loads_scenario(ACROSS.format(near_y=0.55, near_d=0.3, far=FAR))
    far_only = loads_scenario(ACROSS.format(near_y=-0.9, near_d=0.3, far=FAR))
    pose = (0.75, 0.0, 0.0)
    a = render_frame(World.from_scenario(both), pose, noise=False)
    b = render_frame(World.from_scenario(far_only), pose, noise=False)

    def green(img: np.ndarray) -> int:
        f = img.astype(float)
        return int((f[..., 1] > 2.5 * f[..., 2] + 5).sum())

    assert green(b) > 500
    assert green(a) == 0


def _ambient_only(jerlov: str) -> World:
    sc = small(builtin_scenario("straight"), 160, 240).updated(
        {
            "water.jerlov": jerlov,
            "light.lamp": 0.0,
            "light.vignetting": 0.0,
            "camera.exposure": 1.0,
            "camera.marine_snow": 0,
            "camera.pitch_deg": 30.0,
            "pipeline.gaps_m": [[0.0, 5.5]],
            "seabed.rocks_per_m2": 0.0,
            "seabed.weeds_per_m2": 0.0,
        }
    )
    return World.from_scenario(sc)


def test_water_blues_with_range_in_clear_water() -> None:
    # Jerlov I: red survives 0.805 per metre, blue 0.982 (domain-facts.md):
    # the blue/red ratio of the seabed grows with range.
    w = _ambient_only("I")
    img = render_frame(w, (0.75, 0.0, 0.0), noise=False).astype(float)
    near, far = img[200:240].mean(axis=(0, 1)), img[0:40].mean(axis=(0, 1))
    assert far[0] / far[2] > 1.2 * (near[0] / near[2])


def test_turbid_water_fades_to_the_veiling_light_with_range() -> None:
    for jerlov in ("I", "9C"):
        w = _ambient_only(jerlov)
        img = render_frame(w, (0.75, 0.0, 0.0), noise=False).astype(float)
        veil = 255.0 * w.exposure_gain * w.veiling_bgr
        gap = np.abs(img.mean(axis=1) - veil).mean(axis=1)  # per row, far rows first
        assert gap[-20:].mean() > gap[:20].mean()
    # the fading is much stronger in 9C than in I over the same ranges
    c_i = render_frame(_ambient_only("I"), (0.75, 0.0, 0.0), noise=False).astype(float)
    c_9 = render_frame(_ambient_only("9C"), (0.75, 0.0, 0.0), noise=False).astype(float)
    assert c_9[:40].std() < 0.6 * c_i[:40].std()


def test_auto_exposure_reaches_its_target() -> None:
    sc = small(builtin_scenario("gap"), 160, 120).updated({"camera.marine_snow": 0})
    w = World.from_scenario(sc)
    img = render_frame(w, (0.95, 0.0, 0.0), noise=False)
    assert img.mean() == pytest.approx(255 * sc.camera.target_level, rel=0.2)


def test_mirrored_scenario_renders_the_mirror_image_exactly() -> None:
    sc = small(builtin_scenario("bend"), 160, 120)
    w, wm = World.from_scenario(sc), World.from_scenario(sc.mirrored())
    a = render_frame(w, (0.9, 0.4, 12.0), frame_index=2)
    b = render_frame(wm, (sc.envelope.width_m - 0.9, 0.4, -12.0), frame_index=2)
    np.testing.assert_array_equal(b, cv2.flip(a, 1))


def test_seabed_seed() -> None:
    sc = small(builtin_scenario("s-curve"), 160, 120)
    a = World.from_scenario(sc).texture.image
    b = World.from_scenario(sc).texture.image
    c = World.from_scenario(sc, seed=99).texture.image
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_render_from_a_scenario_and_bad_pose() -> None:
    sc = small(builtin_scenario("paper"), 96, 72)
    img = render_frame(sc, (0.75, 0.0, 0.0))
    assert img.shape == (72, 96, 3)
    with pytest.raises(ValueError, match="pose"):
        render_frame(sc, (0.75, 0.0))  # type: ignore[arg-type]
