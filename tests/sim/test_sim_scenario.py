"""Scenario models, TOML loading, error messages and the built-ins."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from pipetrack.errors import ConfigError, ScenarioError
from pipetrack.sim import (
    BUILTIN_SCENARIOS,
    Scenario,
    builtin_scenario,
    load_scenario,
    loads_scenario,
)

MINIMAL = """
name = "mini"
[pipeline]
points_m = [[0.75, 0.0], [0.75, 2.0]]
"""


def test_every_builtin_loads_and_validates() -> None:
    for name in BUILTIN_SCENARIOS:
        sc = builtin_scenario(name)
        assert isinstance(sc, Scenario)
        assert sc.name == name
        assert sc.description


def test_paper_builtin_matches_the_paper() -> None:
    # Chua Kia & Arshad, Section 3: 1.5 m x 2.0 m envelope, +-8.0 cm, 22.5 cm
    # steps, 5 per image; Tables 1-2 pipeline x = 91.9 80.8 69.6 58.5 47.5 cm.
    sc = builtin_scenario("paper")
    assert (sc.envelope.width_m, sc.envelope.length_m) == (1.5, 2.0)
    assert sc.envelope.tolerance_cm == 8.0
    assert sc.vehicle.step_m == 0.225
    assert sc.mission.steps_per_image == 5
    assert sc.mission.max_images == 1
    assert sc.vehicle.start_m == (0.75, 0.0)
    pts = dict((round(y, 4), x) for x, y in sc.pipeline.points_m)
    for y, x in ((0.225, 0.919), (0.45, 0.808), (0.675, 0.696), (0.9, 0.585), (1.125, 0.475)):
        assert pts[y] == pytest.approx(x, abs=1e-12)


def test_unknown_builtin_names_the_choices() -> None:
    with pytest.raises(ScenarioError, match=r"not a built-in.*paper"):
        builtin_scenario("nope")


def test_minimal_file_gets_defaults(tmp_path: Path) -> None:
    f = tmp_path / "mini.toml"
    f.write_text(MINIMAL)
    sc = load_scenario(f)
    assert sc.camera.width_px == 640
    assert sc.water.jerlov == "I"
    assert sc.mission.schedule == "paper"


def test_bad_value_names_file_line_and_key(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(MINIMAL + "diameter_m = -0.1\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    msg = str(info.value)
    assert str(f) in msg
    assert "pipeline.diameter_m" in msg
    assert f"{f}:5:" in msg  # the line of the bad key
    assert "-0.1" in msg


def test_unknown_key_is_an_error_naming_it(tmp_path: Path) -> None:
    f = tmp_path / "typo.toml"
    f.write_text(MINIMAL + "[camera]\nwidht_px = 320\n")
    with pytest.raises(ScenarioError, match=r"camera\.widht_px.*Extra inputs"):
        load_scenario(f)


def test_missing_required_key(tmp_path: Path) -> None:
    f = tmp_path / "nopipe.toml"
    f.write_text('name = "x"\n')
    with pytest.raises(ScenarioError, match=r"nopipe\.toml.*key 'pipeline'.*required"):
        load_scenario(f)


def test_toml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    f = tmp_path / "syntax.toml"
    f.write_text('name = "x"\n[pipeline\n')
    with pytest.raises(ScenarioError, match=r"syntax\.toml: TOML syntax error.*line 2"):
        load_scenario(f)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "absent.toml")


def test_scenario_error_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="schedule"):
        loads_scenario(MINIMAL + '[mission]\nschedule = "fast"\n')


def test_overlap_must_be_less_than_steps() -> None:
    with pytest.raises(ScenarioError, match="overlap_steps"):
        loads_scenario(MINIMAL + "[mission]\nsteps_per_image = 2\noverlap_steps = 2\n")


def test_updated_validates_and_rejects_unknown_keys() -> None:
    sc = builtin_scenario("paper")
    smaller = sc.updated({"camera.width_px": 160, "water.jerlov": "9C"})
    assert smaller.camera.width_px == 160
    assert smaller.water.jerlov == "9C"
    assert sc.camera.width_px == 640  # original unchanged (frozen)
    with pytest.raises(ScenarioError, match="unknown key"):
        sc.updated({"camera.nope": 1})
    with pytest.raises(ScenarioError, match=r"camera\.width_px"):
        sc.updated({"camera.width_px": 3})


def test_frozen_and_picklable() -> None:
    sc = builtin_scenario("bend")
    assert pickle.loads(pickle.dumps(sc)) == sc
    with pytest.raises(Exception, match="frozen"):
        sc.name = "other"  # type: ignore[misc]


def test_mirrored_geometry() -> None:
    sc = builtin_scenario("paper").updated({"vehicle.current_m_per_step": [0.01, 0.02]})
    m = sc.mirrored()
    w = sc.envelope.width_m
    for (x, y), (mx, my) in zip(sc.pipeline.points_m, m.pipeline.points_m, strict=True):
        assert mx == pytest.approx(w - x)
        assert my == y
    assert m.vehicle.start_m[0] == pytest.approx(w - sc.vehicle.start_m[0])
    assert m.vehicle.current_m_per_step == (-0.01, 0.02)
    assert m.mirror_render
    assert not m.mirrored().mirror_render


def test_bad_name_rejected() -> None:
    with pytest.raises(ConfigError, match="name"):
        loads_scenario(MINIMAL.replace('"mini"', '"a b/c"'))
