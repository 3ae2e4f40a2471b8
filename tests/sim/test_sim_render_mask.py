"""The renderer's exact pipe mask: ``render_frame(..., with_mask=True)`` (issue 19)."""

from __future__ import annotations

import numpy as np
import pytest

from pipetrack.sim import (
    World,
    builtin_scenario,
    loads_scenario,
    project,
    random_scenarios,
    render_frame,
    world_to_camera,
)

#: A pipe across the view on a flat, unlit, noise-free seabed; only its albedo varies.
ACROSS = """
name = "across"
seed = 3
[envelope]
width_m = 1.5
length_m = 2.0
[pipeline]
points_m = [[-1.0, 0.5], [2.5, 1.1]]
diameter_m = 0.12
albedo_rgb = {albedo}
gaps_m = {gaps}
[seabed]
rocks_per_m2 = 0.0
weeds_per_m2 = 0.0
ripple_amplitude = 0.0
[light]
lamp = 0.0
vignetting = 0.0
[camera]
width_px = 320
height_px = 240
exposure = 1.0
marine_snow = 0
"""
RED, BLUE = "[0.9, 0.2, 0.1]", "[0.1, 0.3, 0.9]"


def _across(albedo: str, gaps: str = "[]") -> World:
    return World.from_scenario(loads_scenario(ACROSS.format(albedo=albedo, gaps=gaps)))


@pytest.mark.parametrize("pose", [(0.75, 0.0, 0.0), (0.6, 0.2, 20.0), (0.9, 0.4, -35.0)])
def test_the_mask_is_exactly_the_pixels_the_pipe_paints(pose: tuple[float, float, float]) -> None:
    # Only the pipe's colour differs between the two worlds (the seabed, its
    # texture and the light are the same), so the pixels that differ are
    # exactly those the pipe's facets fill: the mask must be that set.
    image, mask = render_frame(_across(RED), pose, noise=False, with_mask=True)
    other = render_frame(_across(BLUE), pose, noise=False)
    painted = np.any(image != other, axis=2)
    assert mask.dtype == np.bool_
    assert mask.shape == image.shape[:2]
    assert painted.sum() > 1000  # the pipe is in view
    assert np.array_equal(mask, painted)


def test_the_mask_pass_changes_nothing_in_the_image() -> None:
    world = World.from_scenario(builtin_scenario("diver"))
    for k, pose in enumerate([(1.0, 0.5, 0.0), (1.0, 2.75, 0.0), (0.8, 4.0, 10.0)]):
        alone = render_frame(world, pose, frame_index=k)
        image, _ = render_frame(world, pose, frame_index=k, with_mask=True)
        assert np.array_equal(alone, image)


def test_the_mask_covers_the_projected_axis() -> None:
    # an independent geometry check: the pipe's axis, projected with the
    # public pinhole model, lies inside the mask
    world = _across(RED)
    pose = (0.6, 0.2, 20.0)
    _, mask = render_frame(world, pose, noise=False, with_mask=True)
    path = world.path
    pts = np.column_stack([path.points_m, np.full(len(path.points_m), path.diameter_m / 2)])
    cam = world.camera
    c = world_to_camera(pts, x_m=pose[0], y_m=pose[1], heading_deg=pose[2], camera=cam)
    uv = project(c[c[:, 2] > 0.1], cam)
    inside = (uv[:, 0] >= 1) & (uv[:, 0] < cam.width_px - 1)
    inside &= (uv[:, 1] >= 1) & (uv[:, 1] < cam.height_px - 1)
    col, row = np.round(uv[inside]).astype(int).T
    assert col.size > 10
    assert mask[row, col].all()


def test_buried_parts_are_absent() -> None:
    # buried 0.9-1.5 m along the pipe: that stretch paints nothing
    pose = (0.75, 0.0, 0.0)
    _, whole = render_frame(_across(RED), pose, noise=False, with_mask=True)
    image, mask = render_frame(_across(RED, "[[0.9, 1.5]]"), pose, noise=False, with_mask=True)
    other = render_frame(_across(BLUE, "[[0.9, 1.5]]"), pose, noise=False)
    assert np.array_equal(mask, np.any(image != other, axis=2))
    assert mask.sum() < whole.sum()
    assert not (mask & ~whole).any()


def test_no_pipe_in_view_gives_an_empty_mask() -> None:
    sc = random_scenarios(1, seed=5, width_m=7.0, length_m=3.0, image_size_px=(160, 120))[0]
    world = World.from_scenario(sc)
    image, mask = render_frame(world, (0.6, 1.0, -90.0), with_mask=True)  # facing away
    assert image.shape[:2] == mask.shape
    assert not mask.any()
    _, ahead = render_frame(world, (3.5, 0.0, 0.0), with_mask=True)  # the start: pipe ahead
    assert ahead.any()


def test_an_object_in_front_removes_pipe_pixels() -> None:
    # the built-in diver swims over the pipe about 3 m along it
    sc = builtin_scenario("diver")
    world = World.from_scenario(sc)
    bare = World.from_scenario(sc.model_copy(update={"objects": ()}))
    pose = (sc.vehicle.start_m[0], 2.75, 0.0)
    _, with_diver = render_frame(world, pose, noise=False, with_mask=True)
    _, without = render_frame(bare, pose, noise=False, with_mask=True)
    assert not (with_diver & ~without).any()  # objects only take pixels away
    assert without.sum() - with_diver.sum() > 500


def test_a_mirrored_scenario_mirrors_the_mask() -> None:
    world = _across(RED)
    mirrored = World.from_scenario(world.scenario.mirrored())
    pose = (0.6, 0.2, 20.0)
    _, mask = render_frame(world, pose, noise=False, with_mask=True)
    image, flipped = render_frame(mirrored, (1.5 - 0.6, 0.2, -20.0), noise=False, with_mask=True)
    assert flipped.shape == image.shape[:2]
    assert np.array_equal(flipped, mask[:, ::-1])
