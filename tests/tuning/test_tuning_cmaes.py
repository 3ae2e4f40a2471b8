"""The tuner: reproducible, resumable to the same result, Ctrl-C safe; a tiny real run."""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipetrack.errors import TuningError
from pipetrack.fuzzy import FuzzySystem, load
from pipetrack.tuning.checkpoint import BEST_FIS_NAME, load_checkpoint
from pipetrack.tuning.cmaes import GenerationRecord, tune
from pipetrack.tuning.cost import SuiteObjective
from pipetrack.tuning.executor import MapExecutor, SerialExecutor
from pipetrack.tuning.parameters import ParameterSpace
from pipetrack.tuning.suites import named_suite

GRID = np.random.default_rng(11).uniform(0.1, 1.0, (64, 6))


class MatchTarget:
    """A cheap deterministic objective: mean squared output gap to a target system."""

    def __init__(self, target: FuzzySystem) -> None:
        self.target = target.evaluate(GRID)[:, 0]

    def evaluate(self, systems: Sequence[FuzzySystem], executor: MapExecutor) -> list[float]:
        return list(executor.map(self._one, systems))

    def _one(self, system: FuzzySystem) -> float:
        return float(np.mean((system.evaluate(GRID)[:, 0] - self.target) ** 2))

    def settings(self) -> dict[str, Any]:
        return {"kind": "match-target"}


@pytest.fixture(scope="module")
def problem(paper_system: FuzzySystem) -> tuple[ParameterSpace, MatchTarget]:
    space = ParameterSpace.from_system(paper_system, variables=["x5", "x6", "y1"])
    target = space.decode(np.clip(space.x0 + 0.2, 0.0, 1.0))
    return space, MatchTarget(target)


def _costs(history: Sequence[GenerationRecord]) -> list[float]:
    return [r.best_cost for r in history]


def test_same_seed_same_result_with_any_executor(problem: Any) -> None:
    space, objective = problem
    a = tune(space, objective, budget=4, seed=5, popsize=6, executor=SerialExecutor())
    with ThreadPoolExecutor(max_workers=2) as pool:
        b = tune(space, objective, budget=4, seed=5, popsize=6, executor=pool)
    c = tune(space, objective, budget=4, seed=6, popsize=6, executor=SerialExecutor())
    assert a.z == b.z
    assert a.cost == b.cost
    assert _costs(a.history) == _costs(b.history)
    assert a.z != c.z
    assert a.cost <= a.initial_cost
    assert a.generations == 4
    assert a.evaluations == 1 + 4 * 6
    # never worse than the base; the base is generation 0
    assert a.history[0].generation == 0
    assert a.history[0].best_cost == a.initial_cost


def test_resume_after_ctrl_c_gives_the_uninterrupted_result(problem: Any, tmp_path: Path) -> None:
    space, objective = problem
    straight = tune(
        space,
        objective,
        budget=5,
        seed=2,
        popsize=6,
        executor=SerialExecutor(),
        out_dir=tmp_path / "a",
    )

    def ctrl_c(record: GenerationRecord) -> None:
        if record.generation == 2:
            raise KeyboardInterrupt

    out = tmp_path / "b"
    cut = tune(
        space,
        objective,
        budget=5,
        seed=2,
        popsize=6,
        executor=SerialExecutor(),
        out_dir=out,
        on_generation=ctrl_c,
    )
    assert cut.interrupted
    assert cut.generations == 2
    # Ctrl-C leaves the best system so far saved and valid, and a checkpoint to resume from
    best = load(out / BEST_FIS_NAME)
    assert best.evaluate(GRID).shape == (64, 1)
    assert load_checkpoint(out).generation == 2
    resumed = tune(
        space,
        objective,
        budget=5,
        seed=2,
        popsize=6,
        executor=SerialExecutor(),
        out_dir=out,
        resume=True,
    )
    assert resumed.z == straight.z
    assert resumed.cost == straight.cost
    assert _costs(resumed.history) == _costs(straight.history)
    assert resumed.evaluations == straight.evaluations


def test_resume_does_not_depend_on_the_global_random_state(problem: Any, tmp_path: Path) -> None:
    space, objective = problem
    a = tune(
        space, objective, budget=2, seed=9, popsize=6, executor=SerialExecutor(), out_dir=tmp_path
    )
    np.random.seed(12345)  # noqa: NPY002 - other code touching the legacy generator
    np.random.random(1000)  # noqa: NPY002
    b = tune(
        space,
        objective,
        budget=4,
        seed=9,
        popsize=6,
        executor=SerialExecutor(),
        out_dir=tmp_path,
        resume=True,
    )
    c = tune(space, objective, budget=4, seed=9, popsize=6, executor=SerialExecutor())
    assert b.z == c.z
    assert a.generations == 2
    assert b.generations == 4


def test_resume_with_other_settings_is_refused(problem: Any, tmp_path: Path) -> None:
    space, objective = problem
    tune(
        space, objective, budget=1, seed=1, popsize=6, executor=SerialExecutor(), out_dir=tmp_path
    )
    with pytest.raises(TuningError, match=r"other settings \(seed differ\)"):
        tune(
            space,
            objective,
            budget=2,
            seed=2,
            popsize=6,
            executor=SerialExecutor(),
            out_dir=tmp_path,
            resume=True,
        )
    with pytest.raises(TuningError, match="no checkpoint to resume from"):
        tune(
            space,
            objective,
            budget=2,
            seed=1,
            popsize=6,
            executor=SerialExecutor(),
            out_dir=tmp_path / "empty",
            resume=True,
        )


def test_bad_options(problem: Any) -> None:
    space, objective = problem
    with pytest.raises(TuningError, match="budget"):
        tune(space, objective, budget=-1, executor=SerialExecutor())
    with pytest.raises(TuningError, match="sigma0"):
        tune(space, objective, budget=1, sigma0=2.0, executor=SerialExecutor())
    with pytest.raises(TuningError, match="popsize"):
        tune(space, objective, budget=1, popsize=1, executor=SerialExecutor())
    with pytest.raises(TuningError, match="resume: needs out_dir"):
        tune(space, objective, budget=1, resume=True, executor=SerialExecutor())


def test_tiny_closed_loop_run_end_to_end(paper_system: FuzzySystem, tmp_path: Path) -> None:
    # the real thing, as small as it gets: 2 short missions, 4 candidates, 1 generation
    space = ParameterSpace.from_system(paper_system, rule_weights=True)
    objective = SuiteObjective(named_suite("tiny"))
    result = tune(
        space, objective, budget=1, seed=1, popsize=4, executor=SerialExecutor(), out_dir=tmp_path
    )
    assert result.generations == 1
    assert result.evaluations == 5
    assert result.cost <= result.initial_cost
    again = objective.evaluate([result.system], SerialExecutor())[0]
    assert again == pytest.approx(result.cost, abs=1e-12)  # missions are deterministic
    assert load(tmp_path / BEST_FIS_NAME).name == paper_system.name
