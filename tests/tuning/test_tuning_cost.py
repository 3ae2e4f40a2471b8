"""The closed-loop cost: hand-computed values, Huber shape, scoring real missions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError, TuningError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.sim import builtin_scenario, run_mission
from pipetrack.tuning.cost import (
    CostWeights,
    MissionScore,
    capped_square,
    evaluate_suite,
    mission_cost,
    score_mission,
    suite_costs,
)
from pipetrack.tuning.executor import SerialExecutor
from pipetrack.tuning.suites import Suite

W = CostWeights()


def test_capped_square() -> None:
    # h(r) = min(r, cap)^2 + tail * max(r - cap, 0): quadratic to the cap, then a gentle slope
    np.testing.assert_allclose(
        capped_square(np.array([0.0, 1.0, -1.5, 2.0]), 2.0, 0.02), [0.0, 1.0, 2.25, 4.0]
    )
    assert float(capped_square(27.0, 2.0, 0.02)) == pytest.approx(4.0 + 0.02 * 25.0)
    assert float(capped_square(27.0, 2.0, 0.0)) == 4.0


def test_mission_cost_by_hand() -> None:
    # errors 4, 8, 12 cm with tol 8: r = 0.5, 1, 1.5 (all below the cap 2): h = 0.25, 1, 2.25
    # mean 3.5 / 3; one step outside (12 > 8): outside 1/3 and failed 2; worst 0.5 * 2.25;
    # one lost event 0.5
    cost = mission_cost(
        [4.0, 8.0, 12.0], tolerance_cm=8.0, lost_events=1, left_envelope=False, weights=W
    )
    assert cost == pytest.approx(3.5 / 3 + 1 / 3 + 2.0 + 0.5 * 2.25 + 0.5)
    left = mission_cost(
        [4.0, 8.0, 12.0], tolerance_cm=8.0, lost_events=1, left_envelope=True, weights=W
    )
    assert left - cost == pytest.approx(W.left_envelope)
    # within tolerance everywhere: no outside or failed term
    inside = mission_cost(
        [4.0, 8.0], tolerance_cm=8.0, lost_events=0, left_envelope=False, weights=W
    )
    assert inside == pytest.approx((0.25 + 1.0) / 2 + 0.5 * 1.0)


def test_a_failed_mission_always_costs_more_than_a_kept_one() -> None:
    # the share of missions within tolerance comes first: the worst mission within tolerance
    # (every step at exactly 8 cm) costs less than the mildest failure (one step just over)
    kept = mission_cost(
        [8.0] * 10, tolerance_cm=8.0, lost_events=0, left_envelope=False, weights=W
    )
    failed = mission_cost(
        [0.0] * 9 + [8.01], tolerance_cm=8.0, lost_events=0, left_envelope=False, weights=W
    )
    assert kept < failed


def test_perfect_mission_costs_nothing_and_empty_one_is_a_failure() -> None:
    perfect = mission_cost(
        [0.0] * 9, tolerance_cm=8.0, lost_events=0, left_envelope=False, weights=W
    )
    assert perfect == 0.0
    empty = mission_cost([], tolerance_cm=8.0, lost_events=0, left_envelope=True, weights=W)
    assert empty == pytest.approx(1.5 * 4.0 + W.outside + W.failed + W.left_envelope)


@settings(max_examples=40, deadline=None)
@given(
    errors=st.lists(st.floats(0.0, 200.0), min_size=1, max_size=30),
    extra=st.floats(0.0, 50.0),
    index=st.integers(0, 29),
)
def test_cost_grows_with_any_step_error(errors: list[float], extra: float, index: int) -> None:
    worse = list(errors)
    worse[index % len(worse)] += extra
    a = mission_cost(errors, tolerance_cm=8.0, lost_events=0, left_envelope=False, weights=W)
    b = mission_cost(worse, tolerance_cm=8.0, lost_events=0, left_envelope=False, weights=W)
    assert b >= a - 1e-12


def test_weights_are_checked() -> None:
    with pytest.raises(
        TuningError, match=r"^CostWeights.outside: expected a number >= 0, got -1.0$"
    ):
        CostWeights(outside=-1.0)
    with pytest.raises(TuningError, match="cap"):
        CostWeights(cap=0.0)
    with pytest.raises(TuningError, match="tolerance_cm"):
        CostWeights(tolerance_cm=0.0)


def _score(cost: float, name: str = "s") -> MissionScore:
    return MissionScore(name, cost, 1, 0.0, 0.0, 0.0, 0.0, 0.0, 0, True, 0, "end_of_pipe", ())


def test_suite_cost_is_the_weighted_mean() -> None:
    scenario = builtin_scenario("paper")
    suite = Suite("two", (scenario, scenario), (3.0, 1.0))
    costs = suite_costs([[_score(1.0), _score(5.0)], [_score(2.0), _score(2.0)]], suite)
    assert costs == pytest.approx([(3 * 1 + 5) / 4, 2.0])


def test_score_of_the_paper_mission_matches_its_records(paper_system: FuzzySystem) -> None:
    scenario = builtin_scenario("paper")
    result = run_mission(scenario, fis=paper_system)
    score = score_mission(result, W)
    drift = np.array([s.drift_cm for s in result.steps])
    cross = np.array([s.cross_track_cm for s in result.steps])
    errors = np.maximum(np.abs(drift), np.abs(cross))
    assert score.n_steps == 5  # the paper's one image, five steps
    assert score.max_abs_drift_cm == pytest.approx(np.max(np.abs(drift)))
    assert score.max_error_cm == pytest.approx(np.max(errors))
    assert score.within_tolerance == all(s.within_tolerance for s in result.steps)
    expected = mission_cost(
        errors,
        tolerance_cm=8.0,
        lost_events=score.lost_events,
        left_envelope=result.stop_reason == "left_envelope",
        weights=W,
    )
    assert score.cost == pytest.approx(expected)
    assert [row[0] for row in score.table] == [1, 2, 3, 4, 5]
    # the paper's five pipeline positions (paper-notes.md, Tables 1-2)
    assert [row[1] for row in score.table] == [91.9, 80.8, 69.6, 58.5, 47.5]
    assert math.isfinite(score.rms_cross_track_cm)


def test_evaluate_suite_flies_with_an_oracle(paper_system: FuzzySystem) -> None:
    # the same missions as run_mission(oracle=...) flies them, and a bad mode is refused
    scenario = builtin_scenario("paper")
    suite = Suite("paper", (scenario,), (1.0,))
    ex = SerialExecutor()
    for mode in ("off", "full"):
        (score,) = evaluate_suite([paper_system], suite, ex, oracle=mode)[0]
        alone = score_mission(run_mission(scenario, fis=paper_system, oracle=mode), W)
        assert score.table == alone.table
    off = evaluate_suite([paper_system], suite, ex)[0][0]
    full = evaluate_suite([paper_system], suite, ex, oracle="full")[0][0]
    assert off.table != full.table
    with pytest.raises(ConfigError, match="oracle"):
        evaluate_suite([paper_system], suite, ex, oracle="truth")  # type: ignore[arg-type]
