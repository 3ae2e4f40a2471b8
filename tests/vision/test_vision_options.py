"""The options tree (issue 19, point 5): one set of defaults, every option from TOML.

The contract is docs/vision.md, *Options*: a frozen :class:`VisionOptions` of
nine groups, flat names unique across them, TOML as group tables or flat
keys, ``false`` for "off" (TOML has no null), recovery heuristics switched
off one by one.
"""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.sim import Scenario, load_scenario
from pipetrack.vision import (
    RECOVERIES,
    CameraGeometry,
    ThresholdOptions,
    Tracker,
    VisionOptions,
    perceive,
    render_scene,
)
from pipetrack.vision.options import GROUPS, flat_names
from pipetrack.vision.scenes import SCENE_PRESETS

STAGED = render_scene(SCENE_PRESETS["staged"])

#: A non-default, valid value for every flat option, written as TOML.
TOML_VALUES = {
    "method": ('"auto"', "auto"),
    "color_order": ('"rgb"', "rgb"),
    "max_width_px": ("320", 320),
    "letterbox": ("false", False),
    "band": ("[10, 90]", (10, 90)),
    "polarity": ('"dark"', "dark"),
    "auto_method": ('"otsu"', "otsu"),
    "open_px": ("5", 5),
    "close_px": ("0", 0),
    "shape_checks": ("false", False),
    "min_area_frac": ("0.01", 0.01),
    "min_elongation": ("2.5", 2.5),
    "label_downscale": ("2", 2),
    "retry_min_contrast": ("false", None),
    "far_hysteresis": ("0.25", 0.25),
    "join_collinear": ("false", False),
    "n_segments": ("4", 4),
    "segmentation": ('"equal-ground"', "equal-ground"),
    "camera": ("{ height_m = 1.0, pitch_deg = 45.0, vfov_deg = 40.0 }", None),
    "ground_range_m": ("[0.1, 1.0]", (0.1, 1.0)),
    "min_contrast": ("2.0", 2.0),
    "model": ('"my.onnx"', "my.onnx"),
    "learned_confidence": ("0.9", 0.9),
    "auto_order": ('"learned-first"', "learned-first"),
    # the learned mask's band (pipetrack.vision.band.BandOptions)
    "straighten": ("false", False),
    "n_slices": ("12", 12),
    "edge_percentile": ("5.0", 5.0),
    "min_agreement": ("0.5", 0.5),
    "snap_slope": ("0.0", 0.0),
    "snap_offset_frac": ("0.1", 0.1),
    "snap_blur_frac": ("0.02", 0.02),
    "fit_width_px": ("200", 200),
    "end_mads": ("2.5", 2.5),
    "end_floor_frac": ("0.1", 0.1),
    "grow_frac": ("0.3", 0.3),
    # the line method's group (pipetrack.vision.lines.LineOptions)
    "search_width_px": ("256", 256),
    "median_px": ("5", 5),
    "blur_sigma_px": ("2.0", 2.0),
    "canny_percentile": ("90.0", 90.0),
    "canny_low_ratio": ("0.5", 0.5),
    "border_px": ("3", 3),
    "hough_votes_frac": ("0.2", 0.2),
    "max_lines": ("10", 10),
    "nms_rho_px": ("4.0", 4.0),
    "nms_theta_deg": ("3.0", 3.0),
    "support_tol_px": ("1.5", 1.5),
    "max_gap_frac": ("0.1", 0.1),
    "strip_px": ("[3, 8]", (3, 8)),
    "min_support": ("0.6", 0.6),
    "min_partner_support": ("0.5", 0.5),
    "min_step_contrast": ("0.4", 0.4),
    "min_stretch_frac": ("0.3", 0.3),
    "border_frac": ("0.05", 0.05),
    "border_angle_deg": ("15.0", 15.0),
    "max_pair_angle_deg": ("20.0", 20.0),
    "min_band_px": ("4.0", 4.0),
    "min_ridge_contrast": ("0.8", 0.8),
    "max_ridge_step": ("0.2", 0.2),
    "ridge_half_px": ("2.0", 2.0),
    "ridge_join_deg": ("10.0", 10.0),
    "ridge_join_frac": ("0.05", 0.05),
    "min_side_frac": ("0.2", 0.2),
    "max_side_frac": ("0.8", 0.8),
}
CAMERA = CameraGeometry(height_m=1.0, pitch_deg=45.0, vfov_deg=40.0)


def test_every_option_has_a_toml_case() -> None:
    assert set(TOML_VALUES) == set(flat_names())


@pytest.mark.parametrize("name", sorted(TOML_VALUES))
@pytest.mark.parametrize("form", ["group", "flat"])
def test_every_option_is_reachable_from_toml(tmp_path: Path, name: str, form: str) -> None:
    text, expected = TOML_VALUES[name]
    group = flat_names()[name]
    # equal-ground needs a camera; ground_range_m needs equal-ground.
    extra = {
        "segmentation": {"camera": TOML_VALUES["camera"][0]},
        "ground_range_m": {
            "segmentation": '"equal-ground"',
            "camera": TOML_VALUES["camera"][0],
        },
    }.get(name, {})
    lines = []
    if form == "group" and group:
        lines.append(f"[{group}]")
    lines.append(f"{name} = {text}")
    for key, value in extra.items():
        lines.append(f"{key} = {value}")  # the same group: segments
    path = tmp_path / "vision.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    options = VisionOptions.from_toml(path)
    value = options.flat()[name]
    assert value == (CAMERA if name == "camera" else expected)
    if group:
        assert getattr(getattr(options, group), name) == value
    # Everything else keeps its default.
    changed = {k for k, v in options.flat().items() if v != VisionOptions().flat()[k]}
    assert changed == {name, *extra}


def test_toml_errors_name_the_file_and_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[threshold]\npolarty = 'dark'\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.toml: threshold\.polarty: not an option"):
        VisionOptions.from_toml(bad)
    bad.write_text("[mask]\nopen_px = -1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.toml: open_px"):
        VisionOptions.from_toml(bad)
    bad.write_text("[mask\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.toml: "):
        VisionOptions.from_toml(bad)
    bad.write_text("band = [1, 2]\n[threshold]\nband = [3, 4]\n", encoding="utf-8")
    options = VisionOptions.from_toml(bad)  # the group table is read after the flat key
    assert options.threshold.band == (3, 4)
    with pytest.raises(ConfigError, match=r"missing\.toml: cannot read"):
        VisionOptions.from_toml(tmp_path / "missing.toml")


def test_the_tree_is_frozen_and_groups_are_typed() -> None:
    options = VisionOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.method = "learned"  # type: ignore[misc]
    with pytest.raises(ConfigError, match="threshold: expected a ThresholdOptions"):
        VisionOptions(threshold={"band": (0, 80)})  # type: ignore[arg-type]
    assert VisionOptions(threshold=ThresholdOptions(band=(0, 80))) == VisionOptions.from_flat(
        band=(0, 80)
    )
    assert list(GROUPS) == [f.name for f in dataclasses.fields(VisionOptions)][1:]


@settings(max_examples=40, deadline=None)
@given(
    st.fixed_dictionaries(
        {},
        optional={
            "open_px": st.integers(0, 9),
            "min_contrast": st.floats(0.0, 10.0),
            "polarity": st.sampled_from(["auto", "light", "dark"]),
            "far_hysteresis": st.none() | st.floats(0.05, 0.95),
            "n_segments": st.integers(1, 10),
            "method": st.sampled_from(["threshold", "learned", "auto"]),
        },
    )
)
def test_flat_and_tree_round_trip(changes: dict[str, object]) -> None:
    options = VisionOptions.from_flat(**changes)
    assert VisionOptions.from_flat(**options.flat()) == options
    assert VisionOptions.from_mapping(options.flat()) == options
    for name, value in changes.items():
        assert options.flat()[name] == value


@pytest.mark.parametrize("name", sorted(RECOVERIES))
def test_each_recovery_heuristic_switches_off_alone(name: str) -> None:
    entry = RECOVERIES[name]
    module, _, attr = entry.function.rpartition(".")
    assert callable(getattr(importlib.import_module(module), attr))
    off = VisionOptions().without(name)
    changed = {k for k, v in off.flat().items() if v != VisionOptions().flat()[k]}
    assert changed == {entry.option}
    assert off.flat()[entry.option] == entry.off
    assert perceive(STAGED.image, off).status == "found"
    with pytest.raises(ConfigError, match="recovery: expected one of"):
        VisionOptions().without("magic")


def test_perceive_and_tracker_take_the_tree() -> None:
    options = VisionOptions.from_flat(n_segments=3, polarity="light")
    p = perceive(STAGED.image, options)
    assert p.options is options
    assert p.features.shape == (3, 6)
    assert perceive(STAGED.image, options, n_segments=4).features.shape == (4, 6)
    tracker = Tracker(options, memory=False)
    assert tracker.options is options
    np.testing.assert_array_equal(tracker.update(STAGED.image).features, p.features)
    with pytest.raises(ConfigError, match="options: expected a VisionOptions"):
        perceive(STAGED.image, {"n_segments": 3})  # type: ignore[arg-type]


def test_the_tracker_runs_the_learned_method() -> None:
    tracker = Tracker(method="learned")
    out = tracker.update(STAGED.image)
    assert out.method == "learned"
    assert 0.0 <= out.confidence <= 1.0


def _scenario_text(options: str) -> str:
    return (
        'name = "opts"\n'
        "[pipeline]\n"
        "points_m = [[0.75, 0.0], [0.75, 2.0]]\n"
        "[perception]\n"
        'polarity = "light"\n'
        f"{options}"
    )


def test_scenario_files_reach_every_other_option(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        _scenario_text(
            "[perception.options]\nmethod = 'auto'\n[perception.options.recovery]\n"
            "far_hysteresis = false\n"
        ),
        encoding="utf-8",
    )
    scenario = load_scenario(path)
    assert dict(scenario.perception.options) == {"far_hysteresis": None, "method": "auto"}
    assert isinstance(hash(scenario), int)
    assert Scenario.model_validate_json(scenario.model_dump_json()) == scenario
    path.write_text(_scenario_text("[perception.options]\npolarity = 'dark'\n"), "utf-8")
    with pytest.raises(ConfigError, match=r"s\.toml.*perception\.options.*polarity.*perception"):
        load_scenario(path)
    path.write_text(_scenario_text("[perception.options]\nopen_px = 'x'\n"), "utf-8")
    with pytest.raises(ConfigError, match=r"s\.toml.*open_px"):
        load_scenario(path)


def test_cli_analyze_reads_a_vision_file(tmp_path: Path) -> None:
    frame = tmp_path / "frame.png"
    import cv2

    cv2.imwrite(str(frame), STAGED.image)
    vision = tmp_path / "v.toml"
    vision.write_text("[segments]\nn_segments = 3\n", encoding="utf-8")
    out = tmp_path / "out.jsonl"
    cmd = [sys.executable, "-m", "pipetrack", "analyze", str(frame), "-q"]
    done = subprocess.run(
        [*cmd, "--vision", str(vision), "--output", str(out)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert '"features":[[' in out.read_text()
    import json

    record = json.loads(out.read_text().splitlines()[0])
    assert len(record["features"]) == 3
    vision.write_text("[segments]\nn_segmnts = 3\n", encoding="utf-8")
    done = subprocess.run(
        [*cmd, "--vision", str(vision), "--output", str(tmp_path / "o2.jsonl")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0
    assert "v.toml: segments.n_segmnts: not an option of [segments]" in done.stderr
    assert not (tmp_path / "o2.jsonl").exists()
