"""The entry point perceive() and its Perception result (issue 4, points 4 and 6)."""

from __future__ import annotations

import dataclasses
import inspect
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.vision import (
    CameraGeometry,
    Perception,
    SceneSpec,
    Tracker,
    VisionOptions,
    perceive,
    perceive_with,
    render_scene,
)
from pipetrack.vision.options import VisionKeywords, flat_names
from pipetrack.vision.scenes import SCENE_PRESETS, scene_preset

STAGED = render_scene(SCENE_PRESETS["staged"])


def test_signature_takes_an_options_tree_and_flat_keywords() -> None:
    params = list(inspect.signature(perceive).parameters.values())
    assert [p.name for p in params] == ["image", "options", "overrides"]
    assert params[0].kind is inspect.Parameter.POSITIONAL_ONLY
    assert params[1].kind is inspect.Parameter.POSITIONAL_ONLY
    assert params[1].default is None
    assert params[2].kind is inspect.Parameter.VAR_KEYWORD
    # The defaults live once, in the option groups; the contract's values
    # (the paper's Eq. (1) band chosen per frame, 5 segments of equal height,
    # docs/vision.md *Options*):
    defaults = VisionOptions().flat()
    assert defaults["method"] == "threshold"
    assert defaults["band"] is None
    assert defaults["polarity"] == "auto"
    assert defaults["n_segments"] == 5
    assert defaults["segmentation"] == "equal-height"
    assert defaults["camera"] is None
    assert defaults["open_px"] == 3
    assert defaults["close_px"] == 3
    assert defaults["max_width_px"] == 480
    assert defaults["shape_checks"] is True
    assert defaults["color_order"] == "bgr"
    # Every flat name is typed for the keywords, and no other.
    assert set(VisionKeywords.__annotations__) == set(flat_names()) == set(defaults)
    # The tracker takes the same tree and the same flat names.
    tracker_params = inspect.signature(Tracker).parameters
    assert next(iter(tracker_params)) == "options"
    assert tracker_params["overrides"].kind is inspect.Parameter.VAR_KEYWORD
    assert Tracker(n_segments=3, method="learned").options == VisionOptions.from_flat(
        n_segments=3, method="learned"
    )
    # perceive's flat keywords equal the tree they name.
    assert perceive(STAGED.image, n_segments=3).options == VisionOptions.from_flat(n_segments=3)
    with pytest.raises(ConfigError, match="n_segmnts: not a vision option"):
        perceive(STAGED.image, n_segmnts=3)  # type: ignore[call-arg]


def test_result_fields_types_and_immutability() -> None:
    p = perceive(STAGED.image)
    assert isinstance(p, Perception)
    assert p.features.shape == (5, 6)
    assert p.features.dtype == np.float64
    assert p.visible.shape == (5,)
    assert p.visible.dtype == bool
    assert p.status == "found"
    assert p.reason == ""
    assert p.mask.shape == (480, 640)
    assert p.mask.dtype == bool
    assert p.image_shape == (480, 640)
    assert p.work_shape == (240, 320)  # halved once: wider than max_width_px = 480
    assert p.scale == 2.0
    assert set(p.timings_ms) == {
        "convert",
        "threshold",
        "morphology",
        "label",
        "retry",
        "features",
        "total",
    }
    assert all(v >= 0 for v in p.timings_ms.values())
    assert p.components.n_regions >= 1
    assert p.components.kept_area_frac > 0.05
    assert p.segment_edges.tolist() == [480, 432, 384, 336, 288, 240, 192, 144, 96, 48, 0]
    for arr in (p.features, p.visible, p.mask, p.segment_edges):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.status = "lost"  # type: ignore[misc]
    assert p.found


def test_band_mode_is_the_paper() -> None:
    p = perceive(STAGED.image, band=(150, 255))
    assert p.method == "band"
    assert p.band == (150, 255)
    assert p.band_on == "gray"
    assert p.polarity == "light"  # measured on the kept region
    assert np.isnan(p.contrast)
    assert p.residual_threshold is None
    iou = (
        np.logical_and(p.mask, STAGED.truth_mask).sum()
        / np.logical_or(p.mask, STAGED.truth_mask).sum()
    )
    assert iou > 0.97
    assert perceive(STAGED.image, band=(150, 255), polarity="dark").polarity == "dark"


def test_uniform_noise_and_seabed_only_frames_are_lost() -> None:
    rng = np.random.default_rng(0)
    frames = [
        np.full((480, 640, 3), 120, np.uint8),
        np.clip(100 + rng.normal(0, 8, (480, 640, 3)), 0, 255).astype(np.uint8),
        render_scene(SceneSpec(pipe_bgr=(90, 110, 100), texture_amp=10.0)).image,
    ]
    for frame in frames:
        p = perceive(frame)
        assert p.status == "lost", p.reason
        assert p.reason
        assert p.end_points is None
        assert p.direction_deg is None
        assert not p.mask.any()
        assert not p.visible.any()
        np.testing.assert_allclose(p.features[:, :4], 0.0)
        np.testing.assert_allclose(p.features[:, 4:], 0.5)


def test_parallel_pipes_are_low_confidence() -> None:
    p = perceive(render_scene(SCENE_PRESETS["parallel"]).image)
    assert p.status == "low_confidence"
    assert "second region" in p.reason


def test_pipe_in_one_segment_is_low_confidence() -> None:
    # A thin stub of pipe ending in the bottom segment (rows 394..479).
    p = perceive(
        render_scene(SceneSpec(far_row_frac=0.82, width_near_px=36, width_far_px=30)).image
    )
    assert p.status == "low_confidence"
    assert "1 of 5 segments" in p.reason


@pytest.mark.parametrize("name", ["weedy", "letterbox"])
def test_big_frames_are_shrunk_and_keep_their_features(name: str) -> None:
    render_scene(scene_preset(name))
    spec = SCENE_PRESETS[name]
    big = render_scene(
        dataclasses.replace(
            spec,
            shape=(1080, 1920),
            width_near_px=spec.width_near_px * 3,
            width_far_px=spec.width_far_px * 3,
            letterbox_px=spec.letterbox_px * 9 // 4,
            noise_sigma=spec.noise_sigma * 2,
            blur_px=spec.blur_px * 3,
        )
    )
    p_big = perceive(big.image)
    assert p_big.work_shape == (270, 480)
    assert p_big.scale == 4.0
    assert p_big.mask.shape == (1080, 1920)
    iou = (
        np.logical_and(p_big.mask, big.truth_mask).sum()
        / np.logical_or(p_big.mask, big.truth_mask).sum()
    )
    assert iou > 0.93
    # end points come back in input pixels
    near, far = p_big.end_points  # type: ignore[misc]
    assert near[1] == pytest.approx(big.near_rc[1], abs=10.0)
    assert far[1] == pytest.approx(big.far_rc[1], abs=10.0)
    full = perceive(big.image, max_width_px=None)
    assert full.work_shape == (1080, 1920)
    assert np.max(np.abs(full.features - p_big.features)) < 0.02
    assert p_big.components.bbox is not None
    assert p_big.components.bbox[3] <= 1920


def test_input_types_give_the_same_result() -> None:
    base = perceive(STAGED.image)
    rgb = perceive(np.ascontiguousarray(STAGED.image[:, :, ::-1]), color_order="rgb")
    gray = perceive(
        np.asarray(
            np.rint(
                0.114 * STAGED.image[:, :, 0]
                + 0.587 * STAGED.image[:, :, 1]
                + 0.299 * STAGED.image[:, :, 2]
            ),
            dtype=np.uint8,
        )
    )
    u16 = perceive(STAGED.image.astype(np.uint16) * 257)
    flt = perceive(STAGED.image.astype(np.float32) / 255)
    for other in (rgb, u16, flt):
        assert np.array_equal(other.features, base.features)
    assert np.max(np.abs(gray.features - base.features)) < 0.01


def assert_mirrored(a: np.ndarray, b: np.ndarray, atol: float) -> None:
    """b are the features of the mirrored image of a's: x1<->x2, x3<->x4, x -> 1 - x.

    Exact everywhere: the features are fractions in [0, 1], not clipped into
    the paper's universe [0.1, 1] (which would map 0.95 and its mirror 0.05
    to different values).
    """
    np.testing.assert_allclose(b[:, [1, 0, 3, 2]], a[:, :4], atol=atol)
    np.testing.assert_allclose(b[:, 4:], 1.0 - a[:, 4:], atol=atol)


@pytest.mark.parametrize("name", sorted(SCENE_PRESETS))
def test_mirror_swaps_left_and_right(name: str) -> None:
    scene = render_scene(SCENE_PRESETS[name])
    a = perceive(scene.image)
    b = perceive(np.ascontiguousarray(scene.image[:, ::-1]))
    # Every step is mirror-symmetric for widths divisible by the coarse
    # pyramid (16 px).
    assert_mirrored(a.features, b.features, atol=1e-9)
    assert np.array_equal(b.mask, a.mask[:, ::-1])
    if a.direction_deg is not None:
        assert b.direction_deg == pytest.approx(-a.direction_deg, abs=1e-6)


@settings(max_examples=15, deadline=None)
@given(
    angle=st.floats(-35, 35),
    offset=st.floats(-0.5, 0.5),
    seed=st.integers(0, 2**16),
    cols=st.sampled_from([320, 333, 640]),
)
def test_mirror_property_on_random_scenes(
    angle: float, offset: float, seed: int, cols: int
) -> None:
    scene = render_scene(
        SceneSpec(
            shape=(240, cols),
            angle_deg=angle,
            offset_frac=offset,
            width_near_px=50,
            width_far_px=20,
            seed=seed,
        )
    )
    a = perceive(scene.image)
    b = perceive(np.ascontiguousarray(scene.image[:, ::-1]))
    # Widths not divisible by 16 pad the pooled copies on the right only, so
    # a pixel or two may change: within the quantisation of one pixel per
    # row of a 24-row half segment (1 / (24 * cols / 2)), a few times over.
    tol = 1e-9 if cols % 16 == 0 else 0.02
    assert_mirrored(a.features, b.features, atol=tol)


_DTYPES = st.sampled_from(["u8", "u16", "f32", "f64"])


@settings(max_examples=30, deadline=None)
@given(
    rows=st.integers(16, 90),
    cols=st.integers(16, 130),
    channels=st.sampled_from([0, 1, 3, 4]),
    dtype=_DTYPES,
    kind=st.sampled_from(["noise", "flat", "bars", "stripe"]),
    seed=st.integers(0, 2**16),
    band=st.booleans(),
    down=st.sampled_from([1, 2, 4, 8]),
)
def test_random_valid_images_never_crash(
    rows: int, cols: int, channels: int, dtype: str, kind: str, seed: int, band: bool, down: int
) -> None:
    rng = np.random.default_rng(seed)
    shape = (rows, cols) if channels == 0 else (rows, cols, channels)
    if kind == "noise":
        img = rng.random(shape)
    elif kind == "flat":
        img = np.full(shape, rng.random())
    elif kind == "bars":
        img = rng.random(shape)
        img[: rows // 4] = 0
    else:
        img = np.zeros(shape)
        img[:, cols // 3 : cols // 2] = 1.0
    img = {
        "u8": lambda a: np.rint(a * 255).astype(np.uint8),
        "u16": lambda a: np.rint(a * 65535).astype(np.uint16),
        "f32": lambda a: a.astype(np.float32),
        "f64": lambda a: a,
    }[dtype](img)
    p = perceive(img, band=(100, 255) if band else None, label_downscale=down, max_width_px=64)
    assert p.features.shape == (5, 6)
    assert np.all((p.features >= 0.0) & (p.features <= 1.0))
    assert p.status in ("found", "lost", "low_confidence")
    assert p.mask.shape == (rows, cols)
    assert p.visible.any() == (p.status != "lost") or p.status == "lost"
    assert p.overlay(img).shape == (rows, cols, 3)


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("band", (9, 3)),
        ("polarity", "bright"),
        ("n_segments", 0),
        ("n_segments", 2.5),
        ("segmentation", "equal-angle"),
        ("camera", (1.0, 30.0, 40.0)),
        ("open_px", -1),
        ("close_px", 100),
        ("open_px", 3.0),
        ("min_area_frac", 1.5),
        ("min_elongation", -1.0),
        ("max_width_px", 8),
        ("max_width_px", 640.0),
        ("shape_checks", 1),
        ("color_order", "bgra"),
        ("auto_method", "magic"),
        ("label_downscale", 3),
        ("letterbox", None),
        ("min_contrast", float("nan")),
        ("ground_range_m", (0.1, 1.0)),  # needs segmentation="equal-ground"
    ],
)
def test_bad_options_raise_naming_the_option(option: str, value: object) -> None:
    with pytest.raises(ConfigError, match=option):
        perceive(STAGED.image, **{option: value})  # type: ignore[arg-type]


def test_cached_options_still_validate() -> None:
    perceive(STAGED.image, band=(150, 255), open_px=3)
    with pytest.raises(ConfigError, match="band"):
        perceive(STAGED.image, band=(150.0, 255))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="open_px"):
        perceive(STAGED.image, band=(150, 255), open_px=3.0)  # type: ignore[arg-type]
    assert perceive(STAGED.image, band=[150, 255]).band == (150, 255)  # type: ignore[arg-type]


def test_equal_ground_needs_a_camera() -> None:
    with pytest.raises(ConfigError, match="camera"):
        perceive(STAGED.image, segmentation="equal-ground")
    cam = CameraGeometry(height_m=1.0, pitch_deg=45.0, vfov_deg=40.0)
    p = perceive(STAGED.image, segmentation="equal-ground", camera=cam)
    edges = p.segment_edges
    assert edges[0] == 480
    assert edges[-1] == 0
    # Cut at equal ground distance, the top (far) segments are thinner.
    heights = -np.diff(edges[::2])
    assert np.all(np.diff(heights) < 0)


def test_ground_range_cuts_segments_on_the_step_rows() -> None:
    # The segments share out 0.1125-1.2375 m ahead (centred on 0.225 k m),
    # not all the picture sees (0.20-1.50 m for this camera, docs/simulator.md).
    cam = CameraGeometry(height_m=0.7, pitch_deg=49.5, vfov_deg=49.0)
    p = perceive(
        STAGED.image, segmentation="equal-ground", camera=cam, ground_range_m=[0.1125, 1.2375]
    )
    edges = p.segment_edges
    assert edges[0] == 480
    assert 0 < edges[-1] < 120  # the far rows beyond 1.24 m are in no segment
    with pytest.raises(ConfigError, match="ground_range_m"):
        perceive(STAGED.image, segmentation="equal-ground", camera=cam, ground_range_m=(2, 1))
    assert p.options.segments.ground_range_m == (0.1125, 1.2375)


def test_perceive_with_prepared_options() -> None:
    options = VisionOptions.from_flat(n_segments=3)
    p = perceive_with(STAGED.image, options)
    assert p.features.shape == (3, 6)
    assert p.options is options
    with pytest.raises(ConfigError, match="options"):
        perceive_with(STAGED.image, {"n_segments": 3})  # type: ignore[arg-type]


def test_vision_imports_only_numpy_opencv_and_errors() -> None:
    code = (
        "import sys, json\nimport pipetrack.vision\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith('pipetrack'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    mods = set(__import__("json").loads(out.stdout.strip().splitlines()[-1]))
    # layer 0 of docs/architecture.md: errors, the argument checks and the frozen results
    # (standard library only)
    allowed = {"pipetrack", "pipetrack._version", "pipetrack.errors", "pipetrack._checks"}
    allowed.add("pipetrack._frozen")
    assert {m for m in mods if not m.startswith("pipetrack.vision")} <= allowed
    third = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, pipetrack.vision; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & "
            "{'matplotlib', 'rich', 'click', 'scipy', 'skimage', 'PIL', 'pydantic'}))",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert third.stdout.strip() == "[]"
