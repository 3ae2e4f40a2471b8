"""Expert tuning: the demonstrations CSV format, the fit, and the geometric expert."""

from __future__ import annotations

import dataclasses
import math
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
from pipetrack.steering import PAPER_FIS, load_steering_fis, set_points_from_features
from pipetrack.tuning.cmaes import tune
from pipetrack.tuning.dagger import record_expert, record_learner, relabel_flight
from pipetrack.tuning.demonstrations import (
    DemonstrationError,
    Demonstrations,
    load_demonstrations,
    parse_demonstrations,
    write_demonstrations,
)
from pipetrack.tuning.executor import SerialExecutor
from pipetrack.tuning.fit import DemonstrationObjective
from pipetrack.tuning.parameters import ParameterSpace
from pipetrack.tuning.suites import Suite

HEADER = "x1,x2,x3,x4,x5,x6,set_point"


def test_csv_round_trip_keeps_every_column(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    demos = Demonstrations(
        features=rng.uniform(0.1, 1.0, (7, 6)),
        set_points=rng.uniform(0.0, 180.0, 7),
        weights=np.array([1.0, 2.0, 0.5, 1.0, 0.0, 1.0, 3.0]),
        extra={"scenario": tuple(f"s{i}" for i in range(7))},
    )
    path = write_demonstrations(tmp_path / "d.csv", demos, comments=["made in a test"])
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# pipetrack demonstrations v1\n# made in a test\n")
    back = load_demonstrations(path)
    np.testing.assert_allclose(back.features, demos.features, rtol=1e-5)
    np.testing.assert_allclose(back.set_points, demos.set_points, atol=1e-4)
    np.testing.assert_array_equal(back.weights, demos.weights)
    assert back.extra == demos.extra
    assert back.source == str(path)


def test_columns_in_any_order_and_comments() -> None:
    text = (
        "# a comment\n\nset_point,x6,x5,x4,x3,x2,x1,note\n# skipped\n"
        "120,0.6,0.5,0.4,0.3,0.2,0.1,hi\n"
    )
    d = parse_demonstrations(text)
    np.testing.assert_allclose(d.features, [[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]])
    assert d.set_points.tolist() == [120.0]
    assert d.weights.tolist() == [1.0]
    assert d.extra == {"note": ("hi",)}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"demo.csv: no header row"),
        ("x1,x2,x3,x4,x5,set_point\n", r"demo.csv:1: missing column\(s\) x6"),
        (HEADER + "\n", "no data rows"),
        (HEADER + "\n0.1,0.2,0.3,0.4,0.5,0.6,abc\n", r"demo.csv:2: column 'set_point': got 'abc'"),
        (
            HEADER + "\n0.1,0.2,0.3,0.4,0.5,0.6,200\n",
            r"demo.csv:2: .*got 200.0, expected a value in \[0, 180\]",
        ),
        (HEADER + "\n0.1,0.2,0.3\n", r"demo.csv:2: 3 cells, expected 7"),
        (
            HEADER + ",weight\n0.1,0.2,0.3,0.4,0.5,0.6,90,-1\n",
            r"demo.csv:2: column 'weight': got -1",
        ),
        (HEADER + ",weight\n0.1,0.2,0.3,0.4,0.5,0.6,90,0\n", "every weight is 0"),
        (HEADER + ",x1\n", r"duplicate column\(s\) x1"),
        (HEADER + "\n0.1,0.2,0.3,0.4,0.5,nan,90\n", r"column 'x6': got nan, expected a finite"),
    ],
)
def test_bad_files_name_file_line_and_column(text: str, message: str) -> None:
    with pytest.raises(DemonstrationError, match=message):
        parse_demonstrations(text, source="demo.csv")


def test_missing_file() -> None:
    with pytest.raises(DemonstrationError, match="no such demonstrations file"):
        load_demonstrations("/nonexistent/demo.csv")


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


def test_concat_keeps_rows_in_order_and_fills_missing_columns() -> None:
    a = parse_demonstrations(f"{HEADER},scenario\n0.1,0.1,0.1,0.1,0.5,0.5,90,s1\n")
    b = parse_demonstrations(
        f"{HEADER},round\n0.2,0.1,0.1,0.1,0.6,0.6,100,1\n0.3,0.1,0.1,0.1,0.4,0.4,80,1\n"
    )
    both = Demonstrations.concat([a, b], source="a+b")
    assert len(both) == 3
    np.testing.assert_array_equal(both.set_points, [90.0, 100.0, 80.0])
    assert both.extra == {"scenario": ("s1", "", ""), "round": ("", "1", "1")}
    assert both.source == "a+b"
    with pytest.raises(DemonstrationError, match="at least one"):
        Demonstrations.concat([])
    other = Demonstrations(
        features=a.features, set_points=a.set_points, weights=a.weights, input_names=("a",) * 6
    )
    with pytest.raises(DemonstrationError, match="set 1 has inputs"):
        Demonstrations.concat([a, other])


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
