"""The vehicle's guidance: from one image's targets to the step directions.

Each image gives one target per row ahead (where across the row ``k * step_m``
ahead of the capture the vehicle should be: the set point of segment ``k``,
:mod:`pipetrack.sim.vehicle`). How the vehicle gets there is its guidance
(``VehicleSpec.guidance``):

``"greedy"``
    each step heads for its own row's target from where the last one ended,
    then the step-angle and turn-rate limits clip that direction: simple, but
    a step that had to swing far to reach its row overshoots the next one,
    which the turn limit then cannot take back in one step;
``"plan"`` (default)
    at each image the autopilot plans the directions of all the image's steps
    at once, within the limits, to stay nearest the targets over the whole
    stretch (:func:`plan_steps`): what a waypoint autopilot with a turn-rate
    limit does with the five waypoints an image gives it. The set points are
    the same; only their execution looks ahead.

The planner is also what the simulated expert (:mod:`pipetrack.sim.pilot`)
uses with the true pipe positions.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["plan_steps", "set_point_targets"]

FloatArray = npt.NDArray[np.float64]

#: Largest miss (metres, the plan's cost) of a greedy plan that reaches every target:
#: a plan that steers straight at each row's target misses it by rounding only
#: (about 1e-17 m), one that a limit clipped by centimetres.
_REACHED_M = 1e-9


def plan_steps(  # over 80 lines: 39 are the docstring; plans pinned bit-identical
    targets_m: FloatArray,
    *,
    step_m: float,
    max_step_angle_deg: float,
    max_turn_deg_per_step: float,
    rng: np.random.Generator,
    start_lateral_m: float = 0.0,
    start_direction_deg: float = 0.0,
    samples: int = 512,
    iterations: int = 8,
) -> FloatArray:
    """Step directions that keep the vehicle nearest the targets, within the limits.

    Minimises ``max_k |lat_k - target_k| + 0.25 mean_k |lat_k - target_k|``
    over the rows with a target, where ``lat_k = lat_0 + sum_{j <= k} step
    tan(theta_j)`` and the directions obey ``|theta_k| <= max_step_angle`` and
    ``|theta_k - theta_{k-1}| <= max_turn`` (``theta_0`` = the direction the
    vehicle last moved in), by the cross-entropy method over the turn
    increments (antithetic draws ``z`` and ``-z``), seeded with the greedy
    plan (aim at each row in turn), which is returned at once when it
    already reaches every target (the limits never clipped it; the search's
    random draws are still made). A problem and its mirror image are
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
        mirrored = plan_steps(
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

    def rollout(u: FloatArray) -> tuple[FloatArray, FloatArray]:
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
    greedy_theta, best_cost = rollout(greedy[None, :])
    half = max(samples // 2, 1)
    if best_cost[0] <= _REACHED_M:
        # The greedy plan reaches every target (to rounding): the search could at best
        # tie it, and keeps it, so it is the answer. The search's draws are still made
        # (one call draws the same stream as one per iteration), so that the random
        # source, and every later plan, is the same as with the search.
        rng.standard_normal((iterations * half, n))
        reached: FloatArray = greedy_theta[0]
        return reached
    best_u = greedy[None, :]
    for _ in range(iterations):
        z = rng.standard_normal((half, n))
        u = np.clip(mean + std * np.vstack([z, -z]), -1.0, 1.0)
        u = np.vstack([u, best_u])
        _, cost = rollout(u)
        order = np.argsort(cost, kind="stable")
        elite = u[order[: max(8, samples // 16)]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.02
        if cost[order[0]] <= best_cost[0]:
            best_u, best_cost = u[order[:1]], cost[order[:1]]
    theta, _ = rollout(best_u)
    out: FloatArray = theta[0]
    return out


def set_point_targets(
    set_points: FloatArray,
    *,
    set_point_mode: str,
    step_m: float,
    row_half_widths_m: FloatArray,
) -> FloatArray | None:
    """The target laterals an image's set points name, one per row.

    Parameters
    ----------
    set_points
        Shape (n,): the set points of rows 1..n, degrees (90 = straight).
    set_point_mode
        ``"lateral"``: ``(s - 90) / 90`` of the row's half-width;
        ``"bearing"``: the point on row ``k`` at bearing ``s - 90`` from the
        capture position; ``"heading"``: directions, not targets (``None``).
    step_m
        Row spacing.
    row_half_widths_m
        Shape (n,): half the seabed width the camera sees on each row.

    Returns
    -------
    numpy.ndarray or None
        Shape (n,): metres to the right of the capture axis, or ``None`` for
        ``"heading"``.
    """
    cmd = np.clip(np.nan_to_num(np.asarray(set_points, dtype=np.float64) - 90.0), -90.0, 90.0)
    if set_point_mode == "lateral":
        return np.asarray(cmd / 90.0 * np.asarray(row_half_widths_m, dtype=np.float64))
    if set_point_mode == "bearing":
        rows = step_m * np.arange(1, cmd.shape[0] + 1, dtype=np.float64)
        return np.asarray(rows * np.tan(np.radians(np.clip(cmd, -89.0, 89.0))))
    return None
