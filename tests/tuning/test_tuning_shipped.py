"""The shipped ``paper_tuned.fis`` is what its recorded command defines (issue 6, point 7).

``src/pipetrack/data/paper_tuned.json`` records how the file was made
(``pipetrack tune --suite train --fis paper``, see docs/tuning.md) and what it scored.
These tests check the record against the file and the command's defaults,
and re-fly the cheap part of it (the paper scenario, one mission) to check
the recorded cost. When the simulator, perception or the steering engine
changes, the last one fails: re-run the recorded command and ship its
``tuned.fis`` and ``tuned.json`` (docs/tuning.md, "The shipped tuned system").
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import pytest

from pipetrack.fuzzy import FuzzySystem, dumps
from pipetrack.fuzzy.symmetry import is_mirror_symmetric
from pipetrack.sim import builtin_scenario, run_mission
from pipetrack.steering import PAPER_FIS, PAPER_TUNED_FIS, load_steering_fis
from pipetrack.tuning.cost import CostWeights, score_mission
from pipetrack.tuning.session import RECORDED_OPTIONS, SessionOptions
from pipetrack.tuning.suites import named_suite

RECORD = PAPER_TUNED_FIS.with_suffix(".json")
#: Options added to RECORDED_OPTIONS after the shipped file was made, with the value
#: that means "as before the option existed".
ADDED_LATER = {"output_margin_deg": 0.0}
RERUN = "re-run the command recorded in paper_tuned.json and ship its tuned.fis and tuned.json"


@pytest.fixture(scope="module")
def record() -> dict[str, Any]:
    assert PAPER_TUNED_FIS.is_file(), f"{PAPER_TUNED_FIS} is missing"
    data: dict[str, Any] = json.loads(Path(RECORD).read_text(encoding="utf-8"))
    return data


def test_the_record_describes_this_file(record: dict[str, Any]) -> None:
    digest = hashlib.sha256(PAPER_TUNED_FIS.read_bytes()).hexdigest()
    assert record["fis_sha256"] == digest, "paper_tuned.fis was edited after tuning"
    header = PAPER_TUNED_FIS.read_text(encoding="utf-8").splitlines()[:3]
    assert header[0].startswith("% Tuned by pipetrack tune")
    # the header lists the options that define the result, not the command line that ran
    # (docs/tuning.md: --out and --resume do not change the file)
    assert header[1] == f"% options: {json.dumps(record['options'])}"
    assert record["options"]["fis"] == "paper"  # the documented command names it


def test_recorded_settings_are_the_command_defaults(record: dict[str, Any]) -> None:
    # the documented command is `pipetrack tune --suite train --fis paper --out DIR`: every
    # other setting that shapes the result must be the command's default
    defaults = SessionOptions()
    for key in RECORDED_OPTIONS:
        value = getattr(defaults, key)
        if isinstance(value, tuple):
            value = list(value)
        # an option added after the record was made had its no-op value then
        recorded = record["options"].get(key, ADDED_LATER.get(key))
        assert recorded == value, key
    assert record["weights"] == CostWeights().to_dict()
    assert record["settings"]["seed"] == defaults.seed
    assert record["generations"] <= defaults.budget
    # it started from the shipped paper.fis, unchanged since
    base_text = dumps(load_steering_fis(PAPER_FIS), format="fis").encode("utf-8")
    assert record["base_sha256"] == hashlib.sha256(base_text).hexdigest(), RERUN
    # the training suite is still the one it was tuned on
    train = named_suite("train")
    assert record["settings"]["objective"]["suite"]["sha256"] == train.fingerprint(), RERUN


def test_shipped_system_is_a_valid_symmetric_steering_system(
    record: dict[str, Any], paper_system: FuzzySystem
) -> None:
    tuned = load_steering_fis(PAPER_TUNED_FIS)
    assert tuned.name == "paper_tuned"
    assert is_mirror_symmetric(tuned)
    # tuning kept the rule structure of paper.fis
    assert [(r.antecedent, r.consequent, r.connective) for r in tuned.rules] == [
        (r.antecedent, r.consequent, r.connective) for r in paper_system.rules
    ]
    # the result is never worse than the start on the objective that picked it: the
    # selection suite when there is one (early stopping), else the training suite
    selection = record.get("selection")
    if selection is None:
        assert record["cost"] <= record["initial_cost"]
    else:
        assert selection["cost"] <= selection["initial_cost"]
        assert selection["best_training_cost"] <= record["initial_cost"]


def test_recorded_paper_score_is_reproduced(record: dict[str, Any]) -> None:
    result = run_mission(builtin_scenario("paper"), fis=PAPER_TUNED_FIS)
    score = score_mission(result, CostWeights())
    assert score.cost == pytest.approx(record["paper"]["cost"], rel=1e-9, abs=1e-12), RERUN
    assert [list(r) for r in score.table] == record["paper"]["table"], RERUN
