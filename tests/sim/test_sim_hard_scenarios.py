"""The harder named scenarios (issue 19): fouled, oblique, seagrass, diver.

They are loadable by name like the built-ins but kept out of
``BUILTIN_SCENARIOS`` (the demo and the ``builtin`` suite), so figures
measured on those stay comparable (docs/simulator.md, *Harder scenarios*).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipetrack.cli.simulate import resolve_scenario
from pipetrack.errors import ScenarioError
from pipetrack.sim import (
    BUILTIN_SCENARIOS,
    HARD_SCENARIOS,
    World,
    builtin_scenario,
    render_frame,
    run_mission,
)


def test_hard_scenarios_are_named_apart_from_the_builtins() -> None:
    assert set(HARD_SCENARIOS) == {"fouled", "oblique", "seagrass", "diver"}
    assert not set(HARD_SCENARIOS) & set(BUILTIN_SCENARIOS)
    with pytest.raises(ScenarioError, match="fouled, oblique, seagrass, diver"):
        builtin_scenario("whale")


@pytest.mark.parametrize("name", HARD_SCENARIOS)
def test_each_loads_by_name_and_flies(name: str) -> None:
    sc = builtin_scenario(name)
    assert sc.name == name
    assert sc.description
    assert resolve_scenario(name) == sc
    result = run_mission(sc.updated({"mission": {"max_images": 1}}), seed=0)
    assert len(result.steps) >= 1
    assert all(math.isfinite(s.x_m) and math.isfinite(s.cross_track_cm) for s in result.steps)


def test_fouled_pipe_is_barely_darker_than_the_mud() -> None:
    sc = builtin_scenario("fouled")
    pipe = np.array(sc.pipeline.albedo_rgb)
    mud = np.array(sc.seabed.sand_rgb)
    # darker, by less than a third of the mud's reflectance: low contrast
    assert np.all(pipe < mud)
    assert np.all(mud - pipe < mud / 3)
    assert sc.pipeline.burial >= 0.3
    assert sc.pipeline.gaps_m


def test_oblique_camera_sees_the_far_field_fade() -> None:
    sc = builtin_scenario("oblique")
    assert sc.camera.pitch_deg <= 30.0  # the top of the view is >= 5 m ahead
    image = render_frame(World.from_scenario(sc), (0.85, 0.0, 0.0), noise=False)
    gray = image.mean(axis=2)
    rows = gray.shape[0]
    # Far rows have less texture than near rows: veiling light fills them.
    assert gray[: rows // 8].std(axis=1).mean() < 0.6 * gray[-rows // 8 :].std(axis=1).mean()
