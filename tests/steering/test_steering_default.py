"""The steering system used when none is named is the tuned one (issue 18, point 4).

``paper_tuned.fis`` drifts 1.43 cm at worst on the paper scenario against
11.5 cm for the hand-written ``paper.fis`` (``docs/tuning.md``, "The shipped
tuned system"), so the library, the simulator and ``pipetrack simulate`` fly
it by default; ``fis="paper"`` (``--fis paper``) still flies the paper's
untuned system of its Table 1. Tuning is the exception: it starts from
``paper.fis`` (``tests/tuning/test_tuning_cli.py``).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pipetrack.cli import main
from pipetrack.fuzzy import dumps
from pipetrack.sim import World, builtin_scenario, run_mission
from pipetrack.steering import SteeringController, load_steering_fis


def test_the_library_default_is_the_tuned_system() -> None:
    tuned = dumps(load_steering_fis("paper_tuned"), format="fis")
    assert dumps(load_steering_fis(), format="fis") == tuned
    assert dumps(SteeringController().system, format="fis") == tuned
    assert dumps(load_steering_fis("paper"), format="fis") != tuned


def test_missions_and_simulate_fly_the_tuned_system_unless_told(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = builtin_scenario("paper")
    world = World.from_scenario(scenario)
    default = run_mission(scenario, world=world)
    tuned = run_mission(scenario, fis="paper_tuned", world=world)
    paper = run_mission(scenario, fis="paper", world=world)
    assert default.table_rows() == tuned.table_rows()
    assert default.summary["fis"] == "paper_tuned.fis"
    # the tuned system stays inside the paper's 8 cm tolerance, the untuned one does not
    assert default.summary["max_abs_drift_cm"] < 8.0 < paper.summary["max_abs_drift_cm"]
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--json", "--out", str(tmp_path)])
    assert info.value.code == 0
    flown = json.loads(capsys.readouterr().out)
    assert flown["max_abs_drift_cm"] == default.summary["max_abs_drift_cm"]
