"""The step planner as it was before issue 24, kept as the reference of its test.

A verbatim copy of ``plan_steps`` from ``src/pipetrack/sim/guidance.py`` at
commit 22a11a0, which always ran the cross-entropy search. Issue 24 returns
the greedy plan at once when it already reaches every target, still drawing
the search's random numbers; ``test_sim_plan_early_exit.py`` checks that
plans and random states stay the same. Not part of the package.
"""

# ruff: noqa
# mypy: ignore-errors

from __future__ import annotations

import math

import numpy as np


def reference_plan_steps(
    targets_m: np.ndarray,
    *,
    step_m: float,
    max_step_angle_deg: float,
    max_turn_deg_per_step: float,
    rng: np.random.Generator,
    start_lateral_m: float = 0.0,
    start_direction_deg: float = 0.0,
    samples: int = 512,
    iterations: int = 8,
) -> np.ndarray:
    """Step directions that keep the vehicle nearest the targets, within the limits.

    Minimises ``max_k |lat_k - target_k| + 0.25 mean_k |lat_k - target_k|``
    over the rows with a target, where ``lat_k = lat_0 + sum_{j <= k} step
    tan(theta_j)`` and the directions obey ``|theta_k| <= max_step_angle`` and
    ``|theta_k - theta_{k-1}| <= max_turn`` (``theta_0`` = the direction the
    vehicle last moved in), by the cross-entropy method over the turn
    increments (antithetic draws ``z`` and ``-z``), seeded with the greedy
    plan (aim at each row in turn). A problem and its mirror image are
    solved in the same canonical frame, so mirrored targets get exactly the
    mirrored plan; the same inputs and ``rng`` state give the same plan.

    Parameters
    ----------
    targets_m
        Target laterals per row, metres to the right of the capture axis
        (NaN = no target on that row).
    step_m
        Forward advance per step.
    max_step_angle_deg, max_turn_deg_per_step
        The vehicle's limits.
    rng
        Random source of the search.
    start_lateral_m
        Where the vehicle is across the capture axis when the plan starts.
    start_direction_deg
        Its last direction of travel relative to the capture heading (the
        turn limit applies from it).
    samples, iterations
        Size of the search.

    Returns
    -------
    numpy.ndarray
        ``theta_k`` in degrees relative to the capture heading, shape
        ``targets_m.shape``.
    """
    n = targets_m.shape[0]
    valid = np.isfinite(targets_m)
    if not np.any(valid):
        return np.zeros(n)
    # Plan in a canonical frame: the mirror image of a problem (targets and
    # start negated) is solved as the problem itself and the plan negated,
    # so mirrored targets get exactly the mirrored plan. The frame is the
    # one in which the first non-zero number of the problem is positive.
    key = np.concatenate([np.where(valid, targets_m, 0.0), [start_lateral_m, start_direction_deg]])
    nonzero = np.flatnonzero(key)
    if nonzero.size and key[nonzero[0]] < 0:
        mirrored = reference_plan_steps(
            -targets_m,
            step_m=step_m,
            max_step_angle_deg=max_step_angle_deg,
            max_turn_deg_per_step=max_turn_deg_per_step,
            rng=rng,
            start_lateral_m=-start_lateral_m,
            start_direction_deg=-start_direction_deg,
            samples=samples,
            iterations=iterations,
        )
        return np.asarray(-mirrored)
    tgt = np.where(valid, targets_m, 0.0)
    lim, turn = max_step_angle_deg, max_turn_deg_per_step
    theta0 = float(np.clip(start_direction_deg, -lim, lim))

    def rollout(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.empty_like(u)
        prev = np.full(u.shape[0], theta0)
        for k in range(n):
            prev = np.clip(prev + turn * np.clip(u[:, k], -1.0, 1.0), -lim, lim)
            theta[:, k] = prev
        lat = start_lateral_m + np.cumsum(step_m * np.tan(np.radians(theta)), axis=1)
        err = np.abs(lat - tgt) * valid
        cost = err.max(axis=1) + 0.25 * err.sum(axis=1) / valid.sum()
        return theta, cost

    greedy = np.zeros(n)
    lat, prev = float(start_lateral_m), theta0
    last = float(tgt[valid][0])
    for k in range(n):
        goal = tgt[k] if valid[k] else last
        last = goal
        want = math.degrees(math.atan2(goal - lat, step_m))
        th = float(np.clip(np.clip(want, prev - turn, prev + turn), -lim, lim))
        greedy[k] = np.clip((th - prev) / turn, -1.0, 1.0)
        prev = th
        lat += step_m * math.tan(math.radians(th))
    mean, std = greedy.copy(), np.full(n, 0.5)
    best_u, best_cost = greedy[None, :], rollout(greedy[None, :])[1]
    for _ in range(iterations):
        z = rng.standard_normal((max(samples // 2, 1), n))
        u = np.clip(mean + std * np.vstack([z, -z]), -1.0, 1.0)
        u = np.vstack([u, best_u])
        _, cost = rollout(u)
        order = np.argsort(cost, kind="stable")
        elite = u[order[: max(8, samples // 16)]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.02
        if cost[order[0]] <= best_cost[0]:
            best_u, best_cost = u[order[:1]], cost[order[:1]]
    theta, _ = rollout(best_u)
    out: np.ndarray = theta[0]
    return out
