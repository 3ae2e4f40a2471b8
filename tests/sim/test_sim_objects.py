"""Objects above the seabed (issue 19): divers, fish and ropes in the simulator's world.

Pinned: scenarios without objects render bit-identically with the renderer
before objects (``render_reference.py``, a verbatim copy); objects come
from TOML with one-line errors; they are seen through the same pinhole
camera (nearer is larger: the pinhole's ``u = fx x / z``) and the same water
model (a black object fades towards the veiling light with range, the
``B_inf (1 - exp(-beta_b d))`` term of Jaffe-McGlamery's model that the
seabed and the pipes use); they hide the pipe behind them; they are
reproducible from the seed; and the mirrored scenario renders the mirror
image. The ``diver`` scenario shows its diver in the frames its geometry
puts it in.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from render_reference import reference_render_frame
from sim_helpers import small

from pipetrack.errors import ScenarioError
from pipetrack.sim import (
    BUILTIN_SCENARIOS,
    HARD_SCENARIOS,
    World,
    builtin_scenario,
    loads_scenario,
    render_frame,
)
from pipetrack.sim.objects import object_polygons
from pipetrack.sim.scenario import LIMITS

BARE = """
name = "bare"
seed = 5
[envelope]
width_m = 2.0
length_m = 4.0
[pipeline]
points_m = [[1.0, -0.3], [1.0, 4.0]]
diameter_m = 0.2
[seabed]
rocks_per_m2 = 0.0
weeds_per_m2 = 0.0
[water]
jerlov = "{jerlov}"
[light]
vignetting = 0.0
[camera]
width_px = 160
height_px = 120
height_m = 1.5
pitch_deg = 60.0
exposure = 1.0
{objects}
"""

#: One fish 30 cm long, across the view, 1.5 m ahead of y = 0 and 0.3 m up.
ONE_FISH = """
[[objects]]
kind = "fish"
position_m = [1.0, 1.5]
altitude_m = 0.3
length_m = 0.3
spread_m = 0.0
heading_deg = 90.0
"""


def _scene(objects: str = "", jerlov: str = "I") -> World:
    return World.from_scenario(loads_scenario(BARE.format(objects=objects, jerlov=jerlov)))


def _changed(
    world: World, bare: World, pose: tuple[float, float, float], index: int = 0
) -> np.ndarray:
    """Pixels the objects changed (noise off)."""
    a = render_frame(world, pose, frame_index=index, noise=False).astype(int)
    b = render_frame(bare, pose, frame_index=index, noise=False).astype(int)
    return np.any(a != b, axis=2)


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS + HARD_SCENARIOS)
def test_scenarios_without_objects_render_as_before(name: str) -> None:
    sc = small(builtin_scenario(name))
    sc = sc.model_copy(update={"objects": ()})
    world = World.from_scenario(sc)
    assert world.objects is None
    x0, y0 = sc.vehicle.start_m
    for k, (dx, dy, h) in enumerate([(0.0, 0.0, sc.vehicle.heading_deg), (0.05, 0.6, 8.0)]):
        pose = (x0 + dx, y0 + dy, h)
        for noise in (False, True):
            new = render_frame(world, pose, frame_index=k, noise=noise)
            old = reference_render_frame(world, pose, frame_index=k, noise=noise)
            assert np.array_equal(new, old)


def test_an_object_leaves_the_texture_meshes_and_noise_as_they_were() -> None:
    bare = _scene()
    world = _scene('[[objects]]\nkind = "diver"\nposition_m = [1.0, 1.5]')
    assert np.array_equal(world.texture.image, bare.texture.image)
    assert np.array_equal(world.meshes[0].quad_albedo_bgr, bare.meshes[0].quad_albedo_bgr)
    assert world.noise_pos is not None
    assert bare.noise_pos is not None
    assert np.array_equal(world.noise_pos, bare.noise_pos)
    # out of view (behind the camera) it changes no pixel, noise and snow included
    behind = (1.0, 3.5, 0.0)
    assert np.array_equal(render_frame(world, behind), render_frame(bare, behind))


def test_scenarios_without_objects_dump_no_objects_key() -> None:
    """Suite fingerprints (model_dump_json) of scenarios made before objects still hold."""
    sc = builtin_scenario("paper")
    assert "objects" not in sc.model_dump()
    assert "objects" in builtin_scenario("diver").model_dump()


def test_objects_load_from_toml_with_their_defaults() -> None:
    objects = """
[[objects]]
kind = "diver"
position_m = [0.9, 1.2]
altitude_m = 0.6
rgb = [0.1, 0.1, 0.2]

[[objects]]
kind = "rope"
points_m = [[0.0, 1.0, 0.5], [2.0, 1.2, 0.4]]
"""
    sc = loads_scenario(BARE.format(jerlov="I", objects=objects))
    diver, rope = sc.objects
    assert diver.kind == "diver"
    assert diver.rgb == (0.1, 0.1, 0.2)
    assert diver.position_m == (0.9, 1.2)
    assert diver.altitude_m == 0.6
    assert rope.n_parts == 21  # 2.01 m in parts of at most 10 cm


@pytest.mark.parametrize(
    ("table", "key", "expected"),
    [
        (
            'kind = "rope"\npoints_m = [[0.0, 1.0, 0.5]]',
            "objects[0].points_m",
            "at least 2 points",
        ),
        ('kind = "diver"\ncount = 3', "objects[0].count", "1 for a diver"),
        (
            'kind = "fish"\npoints_m = [[0.0, 1.0, 0.5], [1.0, 1.0, 0.5]]',
            "objects[0].points_m",
            "only a rope",
        ),
        ('kind = "fish"\ntank_rgb = [0.5, 0.5, 0.5]', "objects[0].tank_rgb", "only a diver"),
        (
            'kind = "rope"\npoints_m = [[0.0, 1.0, 0.5], [1.0, 1.0, 0.5]]\nlength_m = 2.0',
            "objects[0].length_m",
            "no length for a rope",
        ),
        (
            'kind = "rope"\npoints_m = [[0.0, 1.0, 0.5], [0.0, 1.0, 0.5]]',
            "objects[0].points_m",
            "point repeated",
        ),
        ('kind = "whale"', "objects[0].kind", "one of"),
        ('kind = "fish"\naltitude_m = -1.0', "objects[0].altitude_m", ">= 0"),
        ('kind = "fish"\nwings = 2', "objects[0]", "unknown key 'wings'"),
    ],
)
def test_bad_objects_are_one_line_errors_naming_the_key(
    table: str, key: str, expected: str
) -> None:
    text = BARE.format(jerlov="I", objects="[[objects]]\n" + table)
    with pytest.raises(ScenarioError) as info:
        loads_scenario(text, source="s.toml")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("s.toml:")
    assert key in msg
    assert expected in msg


def test_object_parts_have_a_limit() -> None:
    n = LIMITS.object_parts // 2
    fish = f'[[objects]]\nkind = "fish"\ncount = {n}\n'
    with pytest.raises(ScenarioError, match="object parts in all"):
        loads_scenario(BARE.format(jerlov="I", objects=fish + fish))


def test_a_nearer_object_looks_larger() -> None:
    """Pinhole: a silhouette's width goes as 1 / z, its area as 1 / z^2."""
    fish = ONE_FISH
    world, bare = _scene(fish), _scene()
    areas = [int(_changed(world, bare, (1.0, y, 0.0)).sum()) for y in (0.0, 0.3, 0.6)]
    assert areas[0] > 0
    assert areas[0] < areas[1] < areas[2]


def test_a_far_black_object_fades_into_the_water() -> None:
    """The backscatter term grows with the range: a black fish reads brighter far away."""
    spec = ONE_FISH + "\nrgb = [0.0, 0.0, 0.0]"
    world, bare = _scene(spec, jerlov="9C"), _scene(jerlov="9C")
    levels = []
    for pose in ((1.0, 0.9, 0.0), (1.0, 0.0, 0.0)):  # 0.6 m, then 1.5 m ahead
        mask = _changed(world, bare, pose)
        assert mask.any()
        levels.append(render_frame(world, pose, noise=False)[mask].mean())
    assert levels[1] > levels[0]


def test_a_diver_over_the_pipe_hides_it() -> None:
    diver = '[[objects]]\nkind = "diver"\nposition_m = [1.0, 1.4]\naltitude_m = 0.5\n'
    diver += "rgb = [0.05, 0.05, 0.05]"
    world, bare = _scene(diver), _scene()
    pose = (1.0, 0.0, 0.0)
    with_diver = render_frame(world, pose, noise=False).astype(float)
    without = render_frame(bare, pose, noise=False).astype(float)
    changed = np.any(with_diver != without, axis=2)
    # the pale pipe runs up the image's centre column; there the diver is darker than it
    col = with_diver.shape[1] // 2
    rows = np.flatnonzero(changed[:, col])
    assert rows.size > 10
    assert with_diver[rows, col].mean() < 0.5 * without[rows, col].mean()


def test_objects_are_reproducible_from_the_seed_and_vary_with_it() -> None:
    sc = small(builtin_scenario("diver"))
    pose, k = (1.05, 2.25, 0.0), 2
    a = render_frame(World.from_scenario(sc), pose, frame_index=k)
    b = render_frame(World.from_scenario(sc), pose, frame_index=k)
    assert np.array_equal(a, b)
    w0, w1 = World.from_scenario(sc, seed=0), World.from_scenario(sc, seed=1)
    assert w0.objects is not None
    assert w1.objects is not None
    assert not np.allclose(w0.objects.centres_m, w1.objects.centres_m)


def test_the_mirrored_scenario_renders_the_mirror_image_with_objects() -> None:
    sc = small(builtin_scenario("diver"))
    mir = sc.mirrored()
    w = sc.envelope.width_m
    pose, k = (1.05, 2.25, 4.0), 2
    a = render_frame(World.from_scenario(sc), pose, frame_index=k, noise=False)
    b = render_frame(
        World.from_scenario(mir), (w - pose[0], pose[1], -pose[2]), frame_index=k, noise=False
    )
    assert np.array_equal(a, b[:, ::-1])


def test_the_diver_scenario_shows_its_diver_where_expected() -> None:
    """Frame 0: the diver is 3 m ahead, beyond the top of the view at its height; later the
    vehicle (1.125 m an image) has caught up with it (0.7 m an image) and it fills the view."""
    sc = small(builtin_scenario("diver"))
    diver_only = sc.model_copy(update={"objects": sc.objects[:1]})
    world = World.from_scenario(diver_only)
    bare = World.from_scenario(sc.model_copy(update={"objects": ()}))
    shares = []
    for k in range(6):
        y = 1.125 * k
        shares.append(_changed(world, bare, (1.0 + 0.02 * y, y, 0.0), k).mean())
    assert shares[0] < 0.01
    assert max(shares[2:]) > 0.15
    # and it is dark (the suit), darker than the scene it covers
    k = int(np.argmax(shares))
    y = 1.125 * k
    pose = (1.0 + 0.02 * y, y, 0.0)
    img = render_frame(world, pose, frame_index=k, noise=False).mean(axis=2)
    mask = _changed(world, bare, pose, k)
    assert np.median(img[mask]) < np.median(img[~mask])


_HYP_BARE = _scene()


@settings(max_examples=12, deadline=None)
@given(
    kind=st.sampled_from(["diver", "fish"]),
    x=st.floats(0.0, 2.0),
    ahead=st.floats(-0.5, 2.5),
    altitude=st.floats(0.05, 1.2),
    heading=st.floats(-180.0, 180.0),
)
def test_objects_change_only_the_pixels_of_their_silhouettes(
    kind: str, x: float, ahead: float, altitude: float, heading: float
) -> None:
    """No shadow, no halo: every changed pixel lies in a drawn part's polygon."""
    spec = (
        f'[[objects]]\nkind = "{kind}"\nposition_m = [{x}, {ahead}]\n'
        f"altitude_m = {altitude}\nheading_deg = {heading}\n"
    )
    world = _scene(spec)
    pose = (1.0, 0.0, 0.0)
    changed = _changed(world, _HYP_BARE, pose)
    drawn = np.zeros(changed.shape, np.uint8)
    assert world.objects is not None
    cam = world.camera
    view = object_polygons(
        world.objects,
        camera=cam,
        origin_m=np.array([1.0, 0.0, cam.height_m]),
        heading_deg=0.0,
        frame_index=0,
        max_range_m=world.scenario.camera.max_range_m,
    )
    if view is not None:
        for poly in view.polygons:
            cv2.fillConvexPoly(drawn, poly, 1, cv2.LINE_8, 4)
    assert not np.any(changed & (drawn == 0))
