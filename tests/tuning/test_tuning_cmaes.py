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


class StayHome:
    """A selection objective that prefers systems near the base: distance to the base's outputs."""

    def __init__(self, base: FuzzySystem) -> None:
        self.base = base.evaluate(GRID)[:, 0]

    def evaluate(self, systems: Sequence[FuzzySystem], executor: MapExecutor) -> list[float]:
        return [float(np.mean((s.evaluate(GRID)[:, 0] - self.base) ** 2)) for s in systems]

    def settings(self) -> dict[str, Any]:
        return {"kind": "stay-home"}


def test_selection_picks_the_generation_that_generalises(problem: Any) -> None:
    # Training pulls away from the base; a selection objective that prefers the base
    # (every move "overfits") keeps the base: early stopping at generation 0.
    space, objective = problem
    kw: dict[str, Any] = {"budget": 4, "seed": 5, "popsize": 6, "executor": SerialExecutor()}
    plain = tune(space, objective, **kw)
    picked = tune(space, objective, selection=StayHome(space.base), **kw)
    assert picked.selected_generation == 0
    assert picked.z == tuple(space.x0)
    assert picked.selection_cost == 0.0
    assert picked.cost == picked.initial_cost
    assert picked.best_cost == plain.cost < picked.cost  # training itself went on as before
    assert _costs(picked.history) == _costs(plain.history)
    assert picked.evaluations == plain.evaluations  # selection evaluations are not counted
    sel = [r.selection_cost for r in picked.history]
    assert sel[0] == 0.0
    assert all(c is not None and c > 0 for c in sel[1:])
    assert all(r.selected_so_far == 0.0 for r in picked.history)
    assert "selection_cost" in picked.history[1].to_dict()
    assert "selection_cost" not in plain.history[1].to_dict()
    assert picked.settings["selection"] == {"kind": "stay-home"}
    # when the selection agrees with the training cost, the result is the training best
    same = tune(space, objective, selection=objective, **kw)
    assert same.z == plain.z
    assert same.selection_cost == same.cost == plain.cost


def test_resume_with_selection_gives_the_uninterrupted_result(
    problem: Any, tmp_path: Path
) -> None:
    space, objective = problem
    select = StayHome(space.decode(np.clip(space.x0 + 0.1, 0.0, 1.0)))
    kw: dict[str, Any] = {"budget": 5, "seed": 2, "popsize": 6, "executor": SerialExecutor()}
    straight = tune(space, objective, selection=select, out_dir=tmp_path / "a", **kw)

    def ctrl_c(record: GenerationRecord) -> None:
        if record.generation == 2:
            raise KeyboardInterrupt

    out = tmp_path / "b"
    cut = tune(space, objective, selection=select, out_dir=out, on_generation=ctrl_c, **kw)
    assert cut.interrupted
    # best.fis is the selected system of the last complete generation
    np.testing.assert_allclose(
        load(out / BEST_FIS_NAME).evaluate(GRID), space.decode(np.array(cut.z)).evaluate(GRID)
    )
    resumed = tune(space, objective, selection=select, out_dir=out, resume=True, **kw)
    assert resumed.z == straight.z
    assert resumed.selection_cost == straight.selection_cost
    assert resumed.selected_generation == straight.selected_generation
    assert [r.selection_cost for r in resumed.history] == [
        r.selection_cost for r in straight.history
    ]
    with pytest.raises(TuningError, match="selection"):
        tune(space, objective, out_dir=out, resume=True, **kw)  # no selection: other settings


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


def test_a_run_stepped_by_hand_is_tune(problem: Any) -> None:
    # tune() is TuningRun.start, then step() and checkpoint() once a generation: driven by
    # hand the run gives tune's history; rollback() drops a generation not checkpointed
    import time

    from pipetrack.tuning.cmaes import TuningRun, _run_settings, _RunParts

    space, objective = problem
    want = tune(space, objective, budget=3, seed=4, popsize=6, executor=SerialExecutor())
    settings = _run_settings(space, objective, None, seed=4, popsize=6, sigma0=0.2)
    parts = _RunParts(
        space, objective, None, SerialExecutor(), settings, None, time.perf_counter()
    )
    run = TuningRun.start(parts, seed=4, popsize=6, sigma0=0.2)
    run.checkpoint()
    for _ in range(3):
        assert run.converged() is None
        run.step()
        run.checkpoint()
    got = run.result("budget")
    assert got.z == want.z
    assert _costs(got.history) == _costs(want.history)
    run.step()  # generation 4, not checkpointed
    assert run.generation == 4
    run.rollback()
    assert run.generation == 3
    assert _costs(run.history) == _costs(want.history)
