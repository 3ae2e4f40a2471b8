"""The vision option tree on the command line (issue 20, point 4).

The contract is docs/vision.md, *Options on the command line*, and
docs/cli/analyze.md: ``--vision-set GROUP.FIELD=VALUE`` reaches every field
of :class:`~pipetrack.vision.VisionOptions` through the path a ``--vision``
TOML file takes, on top of that file; a bad key or value is one line on
stderr and exit 2; ``pipetrack vision options`` lists every ``GROUP.FIELD``
with the tree's own default. Keys and defaults are read from the dataclasses
here, never re-typed.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner
from test_vision_options import CAMERA, TOML_VALUES

from pipetrack.cli import EXIT_USAGE
from pipetrack.cli._vision_options import (
    option_rows,
    scenario_with_vision_set,
    vision_options,
)
from pipetrack.errors import ConfigError
from pipetrack.sim import builtin_scenario
from pipetrack.vision import VisionOptions
from pipetrack.vision.options import GROUPS


def _tree_keys() -> Iterator[tuple[str, dataclasses.Field[object]]]:
    """``GROUP.FIELD`` (``method`` for the method) and its field, for every option."""
    for f in dataclasses.fields(VisionOptions):
        if f.name not in GROUPS:
            yield f.name, f
    for group, cls in GROUPS.items():
        for f in dataclasses.fields(cls):
            yield f"{group}.{f.name}", f


KEYS = [key for key, _ in _tree_keys()]


def _default(f: dataclasses.Field[object]) -> object:
    if f.default is not dataclasses.MISSING:
        return f.default
    factory: object = f.default_factory
    assert callable(factory)
    return factory()


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pipetrack", *args],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )


@pytest.mark.parametrize("key", KEYS)
def test_every_field_of_the_tree_is_reachable_with_vision_set(key: str) -> None:
    name = key.rpartition(".")[2]
    text, expected = TOML_VALUES[name]
    # equal-ground needs a camera; ground_range_m needs equal-ground (as in a TOML file)
    camera = f"segments.camera={TOML_VALUES['camera'][0]}"
    extra = {
        "segmentation": [camera],
        "ground_range_m": ["segments.segmentation=equal-ground", camera],
    }.get(name, [])
    options = vision_options(None, None, (f"{key}={text}", *extra))
    assert options is not None
    assert options.flat()[name] == (CAMERA if name == "camera" else expected)
    changed = {k for k, v in options.flat().items() if v != VisionOptions().flat()[k]}
    assert changed == {name, *(item.partition("=")[0].rpartition(".")[2] for item in extra)}


def test_a_bare_word_is_a_string_and_false_switches_off() -> None:
    options = vision_options(
        None, None, ("threshold.polarity=dark", "recovery.far_hysteresis=false")
    )
    assert options is not None
    assert options.threshold.polarity == "dark"
    assert options.recovery.far_hysteresis is None


def test_vision_set_goes_on_top_of_the_file_and_method_on_top_of_both(tmp_path: Path) -> None:
    path = tmp_path / "vision.toml"
    path.write_text(
        'method = "lines"\n[threshold]\npolarity = "dark"\n[mask]\nopen_px = 5\n',
        encoding="utf-8",
    )
    options = vision_options(str(path), "learned", ("threshold.polarity=light",))
    assert options is not None
    assert options.threshold.polarity == "light"  # --vision-set over the file
    assert options.mask.open_px == 5  # the file's, untouched
    assert options.method == "learned"  # --method over both
    assert vision_options(None, None, ()) is None  # nothing given: the library's defaults


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("mask.open_px=-1", "--vision-set: mask.open_px: expected "),
        ("threshold.polarity=sideways", "--vision-set: threshold.polarity: expected one of "),
        ("threshold.polarty=dark", "--vision-set: threshold.polarty: not an option of "),
        ("nogroup.x=1", "--vision-set: nogroup: not a vision option or group"),
        ("polarity", "--vision-set: expected GROUP.FIELD=VALUE"),
    ],
)
def test_a_bad_setting_names_the_key(item: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        vision_options(None, None, (item,))
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "command",
    [["analyze"], ["follow", "--mavlink", "udpin:127.0.0.1:14599"]],
    ids=["analyze", "follow"],
)
def test_a_bad_value_is_one_line_on_stderr_and_exit_2(tmp_path: Path, command: list[str]) -> None:
    # checked before the source opens (and before a vehicle is reached)
    source = str(tmp_path / "none.mp4")
    result = run_cli(*command, source, "--vision-set", "mask.open_px=-1")
    assert result.returncode == EXIT_USAGE
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("pipetrack: error: --vision-set: mask.open_px: expected ")


def test_simulate_sets_the_scenarios_perception_options() -> None:
    scenario = scenario_with_vision_set(
        builtin_scenario("paper"), ("recovery.far_hysteresis=false", "mask.open_px=5")
    )
    assert dict(scenario.perception.options) == {"far_hysteresis": None, "open_px": 5}
    # the scenario's own perception keys stay with --set perception.KEY
    with pytest.raises(ConfigError, match=r"perception\.options\.band: .*perception\.band"):
        scenario_with_vision_set(builtin_scenario("paper"), ("threshold.band=[0, 80]",))


def test_simulate_exits_2_on_a_bad_value() -> None:
    result = run_cli("simulate", "--vision-set", "recovery.far_hysteresis=2", "--json")
    assert result.returncode == EXIT_USAGE
    assert result.stderr.strip() == (
        "pipetrack: error: --vision-set: recovery.far_hysteresis: expected a number in "
        "[0, 1], got 2"
    )


def test_the_listing_shows_every_key_with_the_trees_default() -> None:
    from pipetrack.cli.vision import vision

    result = CliRunner().invoke(vision, ["options"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].split() == ["option", "type", "default", "documentation"]
    by_key = {line.split()[0]: line for line in lines[1:]}
    assert list(by_key) == KEYS
    for key, f in _tree_keys():
        columns = [c for c in by_key[key].split("  ") if c.strip()]
        assert columns[2].strip() == repr(_default(f)), key
        assert len(columns) >= 4, f"{key}: no documentation"


def test_the_rows_document_every_field_from_its_docstring() -> None:
    rows = {r.key: r for r in option_rows()}
    assert rows["mask.close_px"].doc.startswith(
        "Side of the square kernels"
    )  # "open_px, close_px"
    assert rows["input.max_width_px"].type == "int | None"
    assert rows["threshold.polarity"].type == "'auto' | 'light' | 'dark'"
    assert rows["segments.segmentation"].doc.count("segments.camera") == 1  # fields as keys
