"""The fit to demonstrations: squared and Huber losses of the clipped set point (tuning/fit.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.steering import PAPER_FIS, load_steering_fis, set_points_from_features
from pipetrack.tuning.cmaes import tune
from pipetrack.tuning.demonstrations import Demonstrations
from pipetrack.tuning.executor import SerialExecutor
from pipetrack.tuning.fit import DemonstrationObjective
from pipetrack.tuning.parameters import ParameterSpace


def test_objective_is_the_weighted_mean_squared_error(paper_system: FuzzySystem) -> None:
    x = np.array([[0.1, 0.1, 0.1, 0.1, 0.5, 0.5], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]])
    y = paper_system.evaluate(x)[:, 0]
    demos = Demonstrations(
        features=x, set_points=y + np.array([3.0, -6.0]), weights=np.array([2.0, 1.0])
    )
    cost = DemonstrationObjective(demos).evaluate([paper_system], SerialExecutor())[0]
    assert cost == pytest.approx((2 * 9 + 36) / 3)
    assert demos.rms_error_deg(paper_system) == pytest.approx(math.sqrt(cost))


def test_huber_objective_counts_large_errors_linearly(paper_system: FuzzySystem) -> None:
    # Huber (1964): e^2 for |e| <= d, 2 d |e| - d^2 beyond; d = 5 deg here
    x = np.array([[0.1, 0.1, 0.1, 0.1, 0.5, 0.5], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]])
    y = paper_system.evaluate(x)[:, 0]
    demos = Demonstrations(
        features=x, set_points=y + np.array([3.0, -20.0]), weights=np.array([2.0, 1.0])
    )
    objective = DemonstrationObjective(demos, huber_deg=5.0)
    np.testing.assert_allclose(objective.losses(paper_system), [9.0, 2 * 5 * 20 - 25])
    cost = objective.evaluate([paper_system], SerialExecutor())[0]
    assert cost == pytest.approx((2 * 9 + 175) / 3)
    assert objective.settings()["huber_deg"] == 5.0
    assert "Huber" in objective.settings()["cost"]
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ConfigError, match="huber_deg"):
            DemonstrationObjective(demos, huber_deg=bad)


def test_huber_fit_follows_the_many_rows_not_the_outliers(paper_system: FuzzySystem) -> None:
    # demonstrations from a known operator, 10 % of them replaced by wild labels
    # (misperceived segments): the Huber fit stays nearer the operator on the clean rows
    space = ParameterSpace.from_system(paper_system, variables=["x5", "x6", "y1"])
    operator = space.decode(np.clip(space.x0 + 0.15, 0.0, 1.0))
    rng = np.random.default_rng(8)
    x = rng.uniform(0.0, 1.0, (300, 6))
    y = operator.evaluate(x)[:, 0]
    wild = rng.random(300) < 0.1
    labels = np.where(wild, rng.uniform(0.0, 180.0, 300), y)
    demos = Demonstrations(features=x, set_points=labels, weights=np.ones(300))
    clean = Demonstrations(
        features=x[~wild], set_points=y[~wild], weights=np.ones(int((~wild).sum()))
    )
    fits = {
        d: tune(
            space,
            DemonstrationObjective(demos, huber_deg=d),
            budget=15,
            seed=3,
            executor=SerialExecutor(),
        ).system
        for d in (None, 5.0)
    }
    assert clean.rms_error_deg(fits[5.0]) < clean.rms_error_deg(fits[None])


def test_fit_recovers_a_system_from_its_own_demonstrations(paper_system: FuzzySystem) -> None:
    # demonstrations made by a known "operator" system; fitting the base to them must
    # shrink the set-point error a lot (the operator is inside the search space)
    space = ParameterSpace.from_system(paper_system, variables=["x5", "x6", "y1"])
    target_z = np.clip(space.x0 + 0.15, 0.0, 1.0)
    operator = space.decode(target_z)
    rng = np.random.default_rng(4)
    x = rng.uniform(0.1, 1.0, (200, 6))
    demos = Demonstrations(features=x, set_points=operator.evaluate(x)[:, 0], weights=np.ones(200))
    result = tune(
        space, DemonstrationObjective(demos), budget=12, seed=3, executor=SerialExecutor()
    )
    assert result.cost < 0.25 * result.initial_cost


def test_the_fit_scores_the_clipped_set_point() -> None:
    # a system whose output universe is wider than [0, 180] is scored on the set point the
    # controller uses (clipped), so a centroid past the end costs nothing on a label at the end
    paper = load_steering_fis(PAPER_FIS)
    out = paper.outputs[0]
    wide = dataclasses.replace(
        paper, outputs=(dataclasses.replace(out, range=(-60.0, 240.0)),)
    ).with_term_params("y1", "TurnLeft", (10.0, -40.0))
    x = np.array([[0.1, 0.0, 0.1, 0.0, 0.0, 0.0]])
    assert wide.evaluate(x)[0, 0] < 0.0
    demos = Demonstrations(x, np.array([0.0]), np.array([1.0]))
    assert DemonstrationObjective(demos).losses(wide)[0] == 0.0
    assert demos.rms_error_deg(wide) == 0.0
    assert set_points_from_features(wide, x)[0] == 0.0


def test_points_are_scored_as_their_decoded_systems(paper_system: FuzzySystem) -> None:
    # evaluate_points decodes in the tasks (issue 24): the very costs of evaluate on
    # the decoded systems, in order, serially and through a pool of threads
    from concurrent.futures import ThreadPoolExecutor

    space = ParameterSpace.from_system(paper_system)
    rng = np.random.default_rng(3)
    points = [np.clip(space.x0 + rng.normal(0.0, 0.1, space.size), 0.0, 1.0) for _ in range(5)]
    x = rng.uniform(0.0, 1.0, (40, 6))
    demos = Demonstrations(
        features=x, set_points=rng.uniform(60.0, 120.0, 40), weights=rng.uniform(0.5, 2.0, 40)
    )
    objective = DemonstrationObjective(demos, huber_deg=5.0, workers_hint=2)
    expected = objective.evaluate([space.decode(z) for z in points], SerialExecutor())
    assert objective.evaluate_points(space, points, SerialExecutor()) == expected
    with ThreadPoolExecutor(2) as pool:
        assert objective.evaluate_points(space, points, pool) == expected
        assert objective.evaluate_points(space, points[::-1], pool) == expected[::-1]
