"""The vehicle's guidance (``VehicleSpec.guidance``): greedy steps or a plan per image."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_helpers import FixedController, small

from pipetrack.sim import builtin_scenario, run_mission
from pipetrack.sim.guidance import plan_steps, set_point_targets


@settings(max_examples=40, deadline=None)
@given(
    targets=st.lists(st.floats(-0.6, 0.6), min_size=5, max_size=5),
    start_lateral=st.floats(-0.3, 0.3),
    start_direction=st.floats(-60.0, 60.0),
    turn=st.floats(10.0, 90.0),
)
def test_plans_respect_the_limits_from_the_last_direction(
    targets: list[float], start_lateral: float, start_direction: float, turn: float
) -> None:
    theta = plan_steps(
        np.array(targets),
        step_m=0.225,
        max_step_angle_deg=60.0,
        max_turn_deg_per_step=turn,
        rng=np.random.default_rng(0),
        start_lateral_m=start_lateral,
        start_direction_deg=start_direction,
        samples=64,
        iterations=3,
    )
    assert np.all(np.abs(theta) <= 60.0 + 1e-9)
    turns = np.diff(np.concatenate([[start_direction], theta]))
    assert np.all(np.abs(turns) <= turn + 1e-9)


def test_a_plan_looks_ahead_where_greedy_steps_overshoot() -> None:
    # The paper scenario's first image asks for +16.9 cm on row 1 and +5.8 cm
    # on row 2, then 11 cm further left per row (Table 1's pipe positions):
    # greedy takes row 1 at 37 deg, then a 45 deg turn limit cannot bring
    # row 2 back (it needs 63 deg); the plan gives up a little of row 1 for
    # row 2. (samples=1, iterations=0 is the greedy plan that seeds the search.)
    targets = np.array([0.169, 0.058, -0.054, -0.165, -0.275])
    limits = {"step_m": 0.225, "max_step_angle_deg": 60.0, "max_turn_deg_per_step": 45.0}

    def worst(theta: np.ndarray) -> float:
        return float(np.max(np.abs(np.cumsum(0.225 * np.tan(np.radians(theta))) - targets)))

    planned = plan_steps(targets, rng=np.random.default_rng(3), **limits)  # type: ignore[arg-type]
    greedy = plan_steps(
        targets,
        rng=np.random.default_rng(3),
        samples=1,
        iterations=0,
        **limits,  # type: ignore[arg-type]
    )
    assert worst(planned) < 0.5 * worst(greedy)


def test_set_point_targets_per_mode() -> None:
    sp = np.array([90.0, 135.0, 45.0, 180.0, 250.0])
    half = np.array([0.4, 0.5, 0.6, 0.7, 0.8])
    lateral = set_point_targets(sp, set_point_mode="lateral", step_m=0.225, row_half_widths_m=half)
    assert lateral is not None
    np.testing.assert_allclose(lateral, [0.0, 0.25, -0.3, 0.7, 0.8])  # (s - 90) / 90 x half
    bearing = set_point_targets(sp, set_point_mode="bearing", step_m=0.225, row_half_widths_m=half)
    assert bearing is not None
    assert bearing[1] == pytest.approx(2 * 0.225 * math.tan(math.radians(45.0)))
    assert (
        set_point_targets(sp, set_point_mode="heading", step_m=0.2, row_half_widths_m=half) is None
    )


@pytest.mark.parametrize("guidance", ["plan", "greedy"])
def test_missions_keep_the_limits(guidance: str) -> None:
    sc = small(builtin_scenario("paper")).updated(
        {"vehicle.guidance": guidance, "vehicle.max_turn_deg_per_step": 25.0}
    )
    result = run_mission(sc, controller=FixedController([150.0, 40.0, 140.0, 50.0, 130.0]))
    directions = [sc.vehicle.heading_deg] + [s.heading_deg for s in result.steps]
    turns = np.abs(np.diff(directions))
    assert np.all(turns <= 25.0 + 1e-6)
    assert np.all(np.abs([s.theta_deg for s in result.steps]) <= sc.vehicle.max_step_angle_deg)


def test_plan_is_the_default_and_reproducible() -> None:
    sc = small(builtin_scenario("paper"))
    assert sc.vehicle.guidance == "plan"
    a, b = run_mission(sc), run_mission(sc)
    assert [s.x_m for s in a.steps] == [s.x_m for s in b.steps]


@settings(max_examples=25, deadline=None)
@given(
    targets=st.lists(st.floats(-0.6, 0.6), min_size=5, max_size=5),
    start_direction=st.floats(-40.0, 40.0),
)
def test_mirrored_targets_get_the_mirrored_plan(
    targets: list[float], start_direction: float
) -> None:
    kw = {"step_m": 0.225, "max_step_angle_deg": 60.0, "max_turn_deg_per_step": 45.0}
    a = plan_steps(
        np.array(targets), rng=np.random.default_rng(7), start_direction_deg=start_direction, **kw
    )  # type: ignore[arg-type]
    b = plan_steps(
        -np.array(targets),
        rng=np.random.default_rng(7),
        start_direction_deg=-start_direction,
        **kw,
    )  # type: ignore[arg-type]
    np.testing.assert_array_equal(b, -a)  # exactly: both are solved in one frame
