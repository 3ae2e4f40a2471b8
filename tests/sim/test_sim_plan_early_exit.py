"""The planner's early exit changes no plan and no random draw (issue 24).

When the greedy plan (aim at each row in turn) already reaches every target,
``plan_steps`` returns it without the cross-entropy search, but still draws
the search's random numbers. The reference is the planner before issue 24,
kept verbatim in ``plan_steps_reference.py`` (commit 22a11a0): for
reachable and unreachable targets alike, the plan and the state of the
random source afterwards must be the same.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from plan_steps_reference import reference_plan_steps

from pipetrack.sim.guidance import plan_steps

STEP_M = 0.225
LIMIT_DEG = 60.0


def _reachable(directions_deg: list[float], start_lateral_m: float) -> np.ndarray:
    """Targets a vehicle meets exactly by moving in ``directions_deg`` (the limits hold)."""
    lat = start_lateral_m + np.cumsum(STEP_M * np.tan(np.radians(directions_deg)))
    return np.asarray(lat, dtype=np.float64)


def _both(targets: np.ndarray, seed: int, **kw: float) -> tuple[np.ndarray, np.ndarray, bool]:
    new_rng, old_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    new = plan_steps(targets, step_m=STEP_M, max_step_angle_deg=LIMIT_DEG, rng=new_rng, **kw)
    old = reference_plan_steps(
        targets, step_m=STEP_M, max_step_angle_deg=LIMIT_DEG, rng=old_rng, **kw
    )
    return new, old, new_rng.bit_generator.state == old_rng.bit_generator.state


@settings(max_examples=60, deadline=None)
@given(
    turns=st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=6),
    start_lateral=st.floats(-0.3, 0.3),
    start_direction=st.floats(-LIMIT_DEG, LIMIT_DEG),
    turn=st.floats(10.0, 60.0),
    missing=st.lists(st.booleans(), min_size=6, max_size=6),
    seed=st.integers(0, 2**32 - 1),
)
def test_reachable_targets_get_the_searched_plan_and_draws(
    turns: list[float],
    start_lateral: float,
    start_direction: float,
    turn: float,
    missing: list[bool],
    seed: int,
) -> None:
    directions, prev = [], start_direction
    for u in turns:  # a path within both limits, 90 % of the turn at most
        prev = float(np.clip(prev + 0.9 * turn * u, -0.9 * LIMIT_DEG, 0.9 * LIMIT_DEG))
        directions.append(prev)
    targets = _reachable(directions, start_lateral)
    targets[np.array(missing[: len(turns)])] = math.nan
    kw = {
        "max_turn_deg_per_step": turn,
        "start_lateral_m": start_lateral,
        "start_direction_deg": start_direction,
    }
    new, old, same_state = _both(targets, seed, samples=64, iterations=4, **kw)
    assert np.array_equal(new, old)
    assert same_state


@settings(max_examples=40, deadline=None)
@given(
    targets=st.lists(st.floats(-0.8, 0.8), min_size=5, max_size=5),
    start_direction=st.floats(-LIMIT_DEG, LIMIT_DEG),
    seed=st.integers(0, 2**32 - 1),
)
def test_any_targets_get_the_same_plan_and_draws(
    targets: list[float], start_direction: float, seed: int
) -> None:
    new, old, same_state = _both(
        np.array(targets),
        seed,
        max_turn_deg_per_step=20.0,
        start_direction_deg=start_direction,
        samples=64,
        iterations=4,
    )
    assert np.array_equal(new, old)
    assert same_state


def test_a_straight_pipe_is_planned_straight_without_a_search() -> None:
    # targets dead ahead: the greedy plan (0 deg every step) is exact, and the default
    # search size's draws are still taken (8 iterations of 256 antithetic pairs)
    rng, drawn = np.random.default_rng(4), np.random.default_rng(4)
    theta = plan_steps(
        np.zeros(5),
        step_m=STEP_M,
        max_step_angle_deg=LIMIT_DEG,
        max_turn_deg_per_step=20.0,
        rng=rng,
    )
    for _ in range(8):
        drawn.standard_normal((256, 5))
    assert np.array_equal(theta, np.zeros(5))
    assert rng.bit_generator.state == drawn.bit_generator.state
