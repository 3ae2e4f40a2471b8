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
    with pytest.raises(
        ScenarioError, match=r"^scenario: expected a built-in \(paper, .*got 'nope'$"
    ):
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
    with pytest.raises(
        ScenarioError,
        match=r"typo\.toml:6: camera\.widht_px: expected a key of \[camera\] \(width_px, .*\), "
        r"got the unknown key 'widht_px'$",
    ):
        load_scenario(f)


def test_missing_required_key(tmp_path: Path) -> None:
    f = tmp_path / "nopipe.toml"
    f.write_text('name = "x"\n')
    with pytest.raises(
        ScenarioError, match=r"nopipe\.toml: pipeline: expected a value \(the key is required\)"
    ):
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


# --------------------------------------------------------------------------- bad input


def _error(text: str) -> str:
    with pytest.raises(ScenarioError) as info:
        loads_scenario(text, source="s.toml")
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize(
    ("table", "line", "key"),
    [
        ("[envelope]\nlength_m = inf\n", 6, "envelope.length_m"),
        ("[envelope]\nwidth_m = inf\n", 6, "envelope.width_m"),
        ("[envelope]\ntolerance_cm = nan\n", 6, "envelope.tolerance_cm"),
        ("[vehicle]\nstart_m = [0.75, -inf]\n", 6, "vehicle.start_m[1]"),
    ],
)
def test_non_finite_numbers_are_refused(table: str, line: int, key: str) -> None:
    msg = _error(MINIMAL + table)
    assert msg.startswith(f"s.toml:{line}: {key}: expected a finite number, got ")


def test_non_finite_pipe_points_name_the_file_and_the_point() -> None:
    msg = _error('name = "x"\n[pipeline]\npoints_m = [[0.75, 0.0], [0.75, inf]]\n')
    assert msg == "s.toml:3: pipeline.points_m[1][1]: expected a finite number, got inf"


@pytest.mark.parametrize(
    ("text", "key", "expected"),
    [
        ("seed = true\n" + MINIMAL.replace('name = "mini"', 'name = "b"'), "seed", "an integer"),
        (MINIMAL + "[camera]\nwidth_px = true\n", "camera.width_px", "an integer"),
        (MINIMAL + "[envelope]\nlength_m = true\n", "envelope.length_m", "a number"),
        (MINIMAL + "[mission]\nsteps_per_image = true\n", "mission.steps_per_image", "an integer"),
    ],
)
def test_true_and_false_are_not_numbers(text: str, key: str, expected: str) -> None:
    # pydantic alone reads true as 1 (seed = true was seed 1)
    assert f": {key}: expected {expected}, got true" in _error(text)


def test_a_negative_seed_is_refused() -> None:
    assert "seed: expected a value >= 0, got -5" in _error("seed = -5\n" + MINIMAL)
    assert "seabed.seed: expected a value >= 0, got -1" in _error(
        MINIMAL + "[seabed]\nseed = -1\n"
    )


@pytest.mark.parametrize("start", ["[2.0, 0.0]", "[0.75, -0.5]", "[-0.1, 1.0]", "[0.75, 2.5]"])
def test_a_start_outside_the_envelope_is_refused(start: str) -> None:
    msg = _error(MINIMAL + f"[vehicle]\nstart_m = {start}\n")
    assert msg.startswith("s.toml:6: vehicle.start_m: expected a point inside the envelope ")
    assert "[0, 1.5] x [0, 2] m" in msg


def test_the_envelopes_edge_is_inside() -> None:
    sc = loads_scenario(MINIMAL + "[vehicle]\nstart_m = [1.5, 0.0]\n")
    assert sc.vehicle.start_m == (1.5, 0.0)


@pytest.mark.parametrize(
    ("pipeline", "message"),
    [
        (
            "points_m = [[0.75, 0.0], [0.75, 0.0], [0.75, 2.0]]",
            "3: pipeline.points_m[1]: expected a point distinct from the one before, got "
            "[0.75, 0.0] twice",
        ),
        (
            "points_m = [[0.75, 0.0], [0.75, 2.0]]\ngaps_m = [[3.0, 4.0]]",
            "4: pipeline.gaps_m[0]: expected an interval that overlaps the pipe",
        ),
        (
            "points_m = [[0.75, 0.0], [0.75, 2.0]]\ngaps_m = [[1.0, 0.5]]",
            "4: pipeline.gaps_m[0]: expected [start_m, end_m] with start < end, got [1.0, 0.5]",
        ),
    ],
)
def test_pipe_geometry_errors_name_the_file_and_the_key(pipeline: str, message: str) -> None:
    # these used to surface only when the world was built, without the file
    assert _error(f'name = "x"\n[pipeline]\n{pipeline}\n').startswith(f"s.toml:{message}")


def test_a_distractors_errors_name_it() -> None:
    text = MINIMAL + "[[distractors]]\npoints_m = [[0.2, 0.0], [0.2, 0.0]]\n"
    assert "s.toml:6: distractors[0].points_m[1]: expected a point distinct" in _error(text)


def test_every_problem_of_a_file_on_one_line() -> None:
    msg = _error(MINIMAL + "[camera]\nwidth_px = 3\npitch_deg = 120\n")
    assert "s.toml:6: camera.width_px: expected a value >= 32, got 3" in msg
    assert "s.toml:7: camera.pitch_deg: expected a value <= 90, got 120" in msg


def test_a_union_says_every_alternative() -> None:
    msg = _error(MINIMAL + "[camera]\nexposure = -1\n")
    assert msg == "s.toml:6: camera.exposure: expected one of 'auto' or a value > 0, got -1"


def test_updated_names_its_source_and_the_key() -> None:
    sc = builtin_scenario("paper")
    with pytest.raises(ScenarioError) as info:
        sc.updated({"envelope.length_m": float("inf")}, source="paper.toml with --set")
    assert str(info.value) == (
        "paper.toml with --set: envelope.length_m: expected a finite number, got inf"
    )
    with pytest.raises(ScenarioError, match=r"^<updated>: camera\.nope: expected a key of "):
        sc.updated({"camera.nope": 1})
    with pytest.raises(ScenarioError, match=r"^<updated>: nope\.x: expected a key of the "):
        sc.updated({"nope.x": 1})


def test_seeds_passed_to_the_simulator_are_checked() -> None:
    from pipetrack.sim import World, run_mission

    sc = builtin_scenario("paper")
    for bad in (-1, True, 1.5, "3"):
        with pytest.raises(ConfigError, match=r"^seed: expected an integer >= 0, got "):
            run_mission(sc, seed=bad)  # type: ignore[arg-type]
        with pytest.raises(ConfigError, match=r"^seed: expected an integer >= 0, got "):
            World.from_scenario(sc, seed=bad)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- limits
# (each refused when the scenario is validated, before any world is built: these
# tests take milliseconds because they never build one)

LONG = [[0.75, -0.5], [0.75, 1.0e5]]


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"envelope.length_m": 1e5}, "envelope.length_m"),
        ({"envelope.width_m": 1e5}, "envelope.width_m"),
        ({"pipeline.points_m": LONG}, "pipeline.points_m"),
        ({"distractors": [{"points_m": LONG}]}, "distractors[0].points_m"),
        ({"seabed.rocks_per_m2": 1e9}, "seabed.rocks_per_m2"),
        ({"seabed.weeds_per_m2": 1e9}, "seabed.weeds_per_m2"),
        ({"camera.marine_snow": 1e9}, "camera.marine_snow"),
        ({"camera.blur_px": 1e4}, "camera.blur_px"),
        # each within its own limit, too much together
        (
            {"envelope.length_m": 3000.0, "seabed.rocks_per_m2": 50.0},
            "seabed.rocks_per_m2",
        ),
        (
            {"envelope.length_m": 3000.0, "seabed.texture_m_per_px": 0.001},
            "seabed.texture_m_per_px",
        ),
        ({"pipeline.points_m": [[0.75, 0.01 * i] for i in range(20_001)]}, "pipeline.points_m"),
        ({"distractors": [{"points_m": [[0.1, 0.0], [0.1, 1.0]]}] * 40}, "distractors"),
    ],
)
def test_values_beyond_the_limits_are_refused_naming_the_key(
    changes: dict[str, object], key: str
) -> None:
    with pytest.raises(ScenarioError) as info:
        builtin_scenario("straight").updated(changes, source="big.toml")
    msg = str(info.value)
    assert f"big.toml: {key}: expected " in msg
    assert "docs/simulator.md section Limits" in msg


def test_a_few_kilometres_are_within_the_limits() -> None:
    sc = builtin_scenario("straight").updated(
        {
            "envelope.length_m": 2000.0,
            "pipeline.points_m": [[0.75, -0.5], [0.75, 2001.0]],
            "mission.max_steps": 10_000,
        }
    )
    assert sc.envelope.length_m == 2000.0
