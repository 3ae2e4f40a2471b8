"""The geometric expert (sim/pilot.py), its step planner, and recording it (tuning/dagger.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.sim import builtin_scenario
from pipetrack.sim.guidance import plan_steps
from pipetrack.sim.oracle import pipe_laterals
from pipetrack.sim.pilot import GeometricExpert
from pipetrack.tuning.dagger import record_expert, record_learner, relabel_flight
from pipetrack.tuning.demonstrations import (
    load_demonstrations,
    write_demonstrations,
)
from pipetrack.tuning.suites import Suite


@settings(max_examples=25, deadline=None)
@given(
    targets=st.lists(st.floats(-0.6, 0.6), min_size=5, max_size=5),
    turn=st.floats(10.0, 90.0),
)
def test_plans_respect_the_vehicle_limits(targets: list[float], turn: float) -> None:
    theta = plan_steps(
        np.array(targets),
        step_m=0.225,
        max_step_angle_deg=60.0,
        max_turn_deg_per_step=turn,
        rng=np.random.default_rng(0),
        samples=64,
        iterations=3,
    )
    assert np.all(np.abs(theta) <= 60.0 + 1e-9)
    assert np.all(np.abs(np.diff(np.concatenate([[0.0], theta]))) <= turn + 1e-9)


def test_reachable_targets_are_hit() -> None:
    # a row every 22.5 cm, 5 cm further right each time: 12.5 deg per step, well within limits
    targets = 0.05 * np.arange(1, 6)
    theta = plan_steps(
        targets,
        step_m=0.225,
        max_step_angle_deg=60.0,
        max_turn_deg_per_step=60.0,
        rng=np.random.default_rng(1),
    )
    lat = np.cumsum(0.225 * np.tan(np.radians(theta)))
    np.testing.assert_allclose(lat, targets, atol=2e-3)


def test_expert_tracks_the_paper_scenario_and_records_it(tmp_path: Path) -> None:
    suite = Suite("paper", (builtin_scenario("paper"),), (1.0,))
    rec = record_expert(suite, noise_deg=0.0, seed=0)
    (score,) = rec.scores
    # the expert knows the pipe: the paper's 8 cm tolerance is easy for it
    assert score.within_tolerance
    assert score.max_abs_drift_cm < 3.0
    assert len(rec.demos) >= 4
    assert set(rec.demos.extra["scenario"]) == {"paper"}
    assert np.all((rec.demos.set_points >= 0) & (rec.demos.set_points <= 180))
    # the first row is to the right (the pipe is at 91.9 cm, the vehicle at 75 cm)
    first = next(i for i, s in enumerate(rec.demos.extra["segment"]) if s == "1")
    assert rec.demos.set_points[first] > 100.0
    path = write_demonstrations(tmp_path / "expert.csv", rec.demos)
    assert len(load_demonstrations(path)) == len(rec.demos)


def test_expert_labels_targets_for_a_planning_vehicle() -> None:
    # With guidance "plan" (the default) the autopilot plans the steps itself, so the
    # expert's label is where the pipe crosses each step's row (as a set point,
    # 90 + 90 lateral / half-width), not its own planned step.
    from pipetrack.sim import run_mission
    from pipetrack.sim.camera import CameraModel
    from pipetrack.sim.pilot import expert_scenario

    scenario = expert_scenario(builtin_scenario("paper"))
    expert = GeometricExpert(scenario, labels="targets")
    run_mission(scenario, controller=expert)
    image, segment = expert.rows[0][:2]
    assert (image, segment) == (1, 1)
    v = scenario.vehicle
    lateral = pipe_laterals(expert._points, tuple(v.start_m), v.heading_deg, v.step_m, 5)
    camera = CameraModel.from_spec(scenario.camera)
    half_widths = [camera.ground_half_width_m((k + 1) * v.step_m) for k in range(5)]
    expected = 90.0 + 90.0 * lateral / np.array(half_widths)
    np.testing.assert_allclose([r[3] for r in expert.rows[:5]], expected)
    planned = GeometricExpert(scenario, labels="plan")
    run_mission(scenario, controller=planned)
    assert [r[3] for r in planned.rows[:5]] != [r[3] for r in expert.rows[:5]]
    with pytest.raises(ConfigError, match="labels"):
        GeometricExpert(scenario, labels="steps")  # type: ignore[arg-type]


def test_relabelling_the_experts_own_flight_gives_its_labels() -> None:
    # relabel_flight answers from each image's capture pose; on the expert's own
    # flight those poses are the ones it planned from, so where the pipe crosses
    # the rows (its "targets" labels) the answers are the same.
    from pipetrack.sim import run_mission
    from pipetrack.sim.pilot import expert_scenario

    scenario = expert_scenario(builtin_scenario("paper"))
    expert = GeometricExpert(scenario, labels="targets")
    result = run_mission(scenario, controller=expert)
    rows = relabel_flight(scenario, result, labels="targets")
    assert [r[:2] for r in rows] == [r[:2] for r in expert.rows]
    for (_, _, f, label, visible), (_, _, f0, label0, visible0) in zip(
        rows, expert.rows, strict=True
    ):
        np.testing.assert_array_equal(f, f0)
        assert visible == visible0
        assert label == pytest.approx(label0, abs=1e-9)


def test_learner_flights_are_labelled_by_the_expert(paper_system: FuzzySystem) -> None:
    # DAgger's states are the learner's: the untuned paper.fis drifts 11.5 cm on the
    # paper scenario (docs/tuning.md), so the expert's labels differ from what it
    # did, and its score is its own, not the expert's.
    from pipetrack.sim import run_mission
    from pipetrack.tuning.cost import CostWeights, score_mission

    scenario = builtin_scenario("paper")
    suite = Suite("paper", (scenario,), (2.0,))
    rec = record_learner(suite, paper_system, seed=3)
    flown = run_mission(scenario, fis=paper_system)
    (score,) = rec.scores
    assert score == score_mission(flown, CostWeights())
    assert not score.within_tolerance
    visible = [(im.index, k + 1) for im in flown.images for k in np.flatnonzero(im.visible)]
    assert (
        list(
            zip(
                map(int, rec.demos.extra["image"]),
                map(int, rec.demos.extra["segment"]),
                strict=True,
            )
        )
        == visible
    )
    np.testing.assert_array_equal(rec.demos.weights, 2.0)
    errors = np.abs(
        rec.demos.set_points
        - np.array([flown.images[i - 1].set_points[k - 1] for i, k in visible])
    )
    assert errors.max() > 5.0
    assert "'paper'" in str(rec.demos.source)


def test_relabelling_refuses_a_mirrored_render() -> None:
    from pipetrack.sim import run_mission

    scenario = builtin_scenario("paper").updated({"mirror_render": True, "mission.max_images": 1})
    result = run_mission(scenario)
    with pytest.raises(ConfigError, match="mirror_render"):
        relabel_flight(scenario, result)
