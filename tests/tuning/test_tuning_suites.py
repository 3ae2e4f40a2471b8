"""Suites: named ones are reproducible and held out; suite TOML files; clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipetrack.tuning.suites import (
    Suite,
    SuiteError,
    check_disjoint,
    layout_key,
    load_suite,
    named_suite,
    resolve_suite,
    selection_suite_for,
    validation_suite_for,
)


def test_named_suites_are_reproducible() -> None:
    a, b = named_suite("small"), named_suite("small")
    assert a.fingerprint() == b.fingerprint()
    assert len(a) == 9
    assert a.scenarios[0].name == "paper"


@pytest.mark.parametrize(
    ("train", "expected"),
    [
        ("tiny", "tiny-holdout"),
        ("small", "small-holdout"),
        ("train", "holdout"),
        ("paper", "holdout"),
    ],
)
def test_training_and_validation_suites_are_disjoint(train: str, expected: str) -> None:
    t = named_suite(train)
    v = validation_suite_for(t)
    assert v.name == expected
    check_disjoint(t, v)  # raises if a layout or a seed is shared
    assert not {layout_key(s) for s in t.scenarios} & {layout_key(s) for s in v.scenarios}


def test_holdout_suite_matches_the_issue() -> None:
    # issue 6, point 8: >= 200 random scenarios, straight (+-45 deg), bends, S-curves, gaps,
    # Jerlov I to 5C, dim light
    h = named_suite("holdout")
    assert len(h) >= 200
    kinds = {s.name.rsplit("-", 1)[-1] for s in h.scenarios}
    assert {"straight", "bend", "curve", "gap"} <= kinds
    assert {s.water.jerlov for s in h.scenarios} == {"I", "III", "3C", "5C"}
    assert any(s.light.ambient < 0.1 for s in h.scenarios)


def test_not_held_out_is_an_error() -> None:
    t = named_suite("tiny")
    with pytest.raises(SuiteError, match="not held out"):
        check_disjoint(t, t)


def test_suite_file_with_overrides(tmp_path: Path) -> None:
    scen = tmp_path / "site.toml"
    scen.write_text(
        'name = "site"\nseed = 3\n[pipeline]\npoints_m = [[0.75, 0.0], [0.8, 2.0]]\n',
        encoding="utf-8",
    )
    suite_file = tmp_path / "rov.toml"
    suite_file.write_text(
        """
name = "rov"
validation = "tiny-holdout"
selection = "rov-select.toml"
[override]
"vehicle.max_turn_deg_per_step" = 30.0
[[random]]
n = 2
seed = 5
kinds = ["straight"]
water = ["3C"]
image_size_px = [160, 120]
[random.override]
"camera.height_m" = 0.9
[[builtin]]
name = "paper"
weight = 4
[[scenario]]
path = "site.toml"
""",
        encoding="utf-8",
    )
    suite = load_suite(suite_file)
    assert suite.name == "rov"
    assert len(suite) == 4
    assert suite.weights == (1.0, 1.0, 4.0, 1.0)
    assert all(s.vehicle.max_turn_deg_per_step == 30.0 for s in suite.scenarios)
    assert [s.camera.height_m for s in suite.scenarios[:2]] == [0.9, 0.9]
    assert all(s.water.jerlov == "3C" for s in suite.scenarios[:2])
    assert suite.scenarios[3].name == "site"
    assert validation_suite_for(suite).name == "tiny-holdout"
    assert suite.selection == str(tmp_path / "rov-select.toml")  # relative to the file
    assert resolve_suite(str(suite_file)).fingerprint() == suite.fingerprint()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[[random]]\nn = 2\n", r"random\[0\]: missing key 'seed'"),
        ("[[random]]\nn = 2\nseed = 1\nbogus = 3\n", r"random\[0\]: unknown key\(s\) bogus"),
        (
            "[[builtin]]\nname = 'nope'\n",
            r"builtin\[0\]: key 'name': expected one of .*, got 'nope'$",
        ),
        (
            "[[builtin]]\nname = 'paper'\nweight = -1\n",
            r"key 'weight': expected a number >= 0, got -1$",
        ),
        ("colour = 1\n", r"unknown key\(s\) colour"),
        ("name = 'x'\n", "no scenarios"),
        ("[[scenario]]\npath = 'missing.toml'\n", r"scenario\[0\].*missing.toml"),
        (
            "[[builtin]]\nname = 'paper'\n[builtin.override]\n'vehicle.nope' = 1\n",
            r"builtin\[0\]: override.*vehicle.nope",
        ),
        ("name = [\n", "TOML syntax error"),
    ],
)
def test_bad_suite_files_name_file_and_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SuiteError, match=message) as info:
        load_suite(path)
    assert str(path) in str(info.value)


def test_unknown_names() -> None:
    with pytest.raises(
        SuiteError, match=r"^suite: expected one of .* or a suite TOML file, got 'nope'$"
    ):
        named_suite("nope")
    with pytest.raises(SuiteError, match="neither a suite name"):
        resolve_suite("nope")
    with pytest.raises(SuiteError, match="suite file not found"):
        resolve_suite("nope.toml")


def test_suite_checks_its_weights() -> None:
    sc = named_suite("paper").scenarios
    with pytest.raises(SuiteError, match="weights"):
        Suite("w", sc, (0.0,))
    with pytest.raises(SuiteError, match="1 scenarios"):
        Suite("w", sc, (1.0, 1.0))


def test_train_names_a_disjoint_selection_suite() -> None:
    # early stopping (pipetrack.tuning.cmaes) needs missions that neither train nor validate
    train = named_suite("train")
    select = selection_suite_for(train)
    assert select is not None
    assert select.name == "train-select"
    assert len(select) == 120
    holdout = validation_suite_for(train)
    check_disjoint(train, select)
    check_disjoint(select, holdout)
    assert selection_suite_for(named_suite("small")) is None
