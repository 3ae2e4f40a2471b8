"""The closed-loop cost: how well a fuzzy system tracks the pipe over a suite of missions.

Per step ``k`` of a mission the error is

    e_k = max(|drift_k|, |cross_track_k|)        (cm; drift where defined)

the quantity the simulator compares with the tolerance ``tol`` (8 cm) to
call a step within tolerance. With ``r_k = e_k / tol`` and the capped
square ``h(r) = min(r, c)^2 + tail * max(r - c, 0)`` (``c = 2``: errors up
to twice the tolerance count quadratically, beyond that only a gentle slope,
so missions lost to perception cannot drown the ones steering can win), a
mission of ``K`` steps costs

    cost = mean_k h(r_k)                          tracking error (capped MSE)
         + outside * (steps with e_k > tol) / K    the tolerance, per step
         + failed * [some step has e_k > tol]     the mission left the tolerance
         + worst * h(max_k r_k)                   the worst step (the paper's figure)
         + lost * (lost events)                   pipeline out of view
         + left_envelope * [left the envelope]    drifted off sideways or backwards

and a suite costs the weighted mean of its missions' costs (each scenario
carries a weight, 1 by default). The ``failed`` term makes the share of
missions kept within tolerance the first thing the tuner improves, the
capped terms the second. A mission with no step at all counts as failed at
the cap. Lower is better; a system that keeps every step exactly on the pipe,
never loses it and stays in the envelope costs 0. The weights are in
:class:`CostWeights` and are recorded in every report and checkpoint.

Missions are run with :func:`pipetrack.sim.run_mission` through the
pluggable executor, one task per scenario carrying every candidate system
of the generation, so each worker builds a scenario's world (its seabed
texture, the expensive part) once per generation; a small per-process
cache keeps recently used worlds across generations.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pipetrack import _checks
from pipetrack.errors import TuningError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.sim.oracle import OracleMode, check_oracle
from pipetrack.tuning.executor import MapExecutor, batched_map

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import MissionResult, Scenario
    from pipetrack.sim.world import World
    from pipetrack.tuning.suites import Suite

__all__ = [
    "CostWeights",
    "MissionScore",
    "SuiteObjective",
    "capped_square",
    "evaluate_suite",
    "mission_cost",
    "score_mission",
    "suite_costs",
]

#: Worlds kept per process between tasks (each is a few MB at suite image sizes).
WORLD_CACHE_SIZE = 64


@dataclass(frozen=True, slots=True)
class CostWeights:
    """The weights of the closed-loop cost (see the module docstring).

    Parameters
    ----------
    cap
        ``c``: errors up to ``c`` tolerances count quadratically (2 = 16 cm at 8 cm).
    tail
        Slope of ``h`` beyond the cap, per tolerance.
    outside
        Weight of the fraction of steps outside the tolerance.
    failed
        Cost of a mission with any step outside the tolerance.
    worst
        Weight of the worst step's ``h``.
    lost
        Cost per lost event (the pipeline went out of view).
    left_envelope
        Cost of a mission that ended by leaving the envelope sideways or backwards.
    tolerance_cm
        Tolerance ``tol``; ``None`` = each scenario's ``envelope.tolerance_cm``.
    """

    cap: float = 2.0
    tail: float = 0.02
    outside: float = 1.0
    failed: float = 2.0
    worst: float = 0.5
    lost: float = 0.5
    left_envelope: float = 2.0
    tolerance_cm: float | None = None

    def __post_init__(self) -> None:
        for name in ("cap", "tail", "outside", "failed", "worst", "lost", "left_envelope"):
            _checks.number(f"CostWeights.{name}", getattr(self, name), low=0, error=TuningError)
        _checks.number("CostWeights.cap", self.cap, low=0, low_open=True, error=TuningError)
        if self.tolerance_cm is not None:
            _checks.number(
                "CostWeights.tolerance_cm",
                self.tolerance_cm,
                low=0,
                low_open=True,
                expected="a number > 0 or None",
                error=TuningError,
            )

    def to_dict(self) -> dict[str, float | None]:
        """JSON-ready values."""
        return asdict(self)


def capped_square(r: np.ndarray | float, cap: float, tail: float) -> np.ndarray:
    """``min(|r|, cap)^2 + tail * max(|r| - cap, 0)``.

    Parameters
    ----------
    r
        Errors in tolerances.
    cap
        Where the square stops growing.
    tail
        Slope beyond the cap.

    Returns
    -------
    numpy.ndarray
    """
    a = np.abs(np.asarray(r, dtype=np.float64))
    out: np.ndarray = np.minimum(a, cap) ** 2 + tail * np.maximum(a - cap, 0.0)
    return out


@dataclass(frozen=True, slots=True)
class MissionScore:
    """One mission's cost and the figures reports need (small and picklable).

    Attributes
    ----------
    scenario
        Scenario name.
    cost
        The mission's cost (module docstring).
    n_steps
        Steps flown.
    max_error_cm
        ``max_k e_k``: the worst of drift and cross-track over the steps.
    max_abs_drift_cm, mean_abs_drift_cm
        The paper's x-drift (NaN when the pipe crosses no step row).
    rms_cross_track_cm, max_abs_cross_track_cm
        Cross-track error.
    steps_outside
        Steps outside the tolerance.
    within_tolerance
        Every step within the tolerance (and at least one step).
    lost_events
        Times the pipeline went out of view.
    stop_reason
        Why the mission ended.
    table
        The paper's table rows ``(step, pipeline x, vehicle x, drift, drift %)``.
    """

    scenario: str
    cost: float
    n_steps: int
    max_error_cm: float
    max_abs_drift_cm: float
    mean_abs_drift_cm: float
    rms_cross_track_cm: float
    max_abs_cross_track_cm: float
    steps_outside: int
    within_tolerance: bool
    lost_events: int
    stop_reason: str
    table: tuple[tuple[int, float, float, float, float], ...]


def mission_cost(
    errors_cm: Sequence[float] | np.ndarray,
    *,
    tolerance_cm: float,
    lost_events: int,
    left_envelope: bool,
    weights: CostWeights,
) -> float:
    """The cost of one mission from its per-step errors (module docstring).

    Parameters
    ----------
    errors_cm
        ``e_k`` per step, cm (>= 0).
    tolerance_cm
        The tolerance.
    lost_events
        Lost events.
    left_envelope
        The mission ended by leaving the envelope.
    weights
        The weights.

    Returns
    -------
    float
    """
    w = weights
    tol = w.tolerance_cm if w.tolerance_cm is not None else tolerance_cm
    e = np.asarray(errors_cm, dtype=np.float64)
    if e.size == 0:
        h_cap = float(capped_square(w.cap, w.cap, w.tail))
        return (
            (1.0 + w.worst) * h_cap
            + w.outside
            + w.failed
            + w.lost * lost_events
            + (w.left_envelope if left_envelope else 0.0)
        )
    r = e / tol
    cost = float(np.mean(capped_square(r, w.cap, w.tail)))
    n_out = int(np.count_nonzero(e > tol))
    cost += w.outside * n_out / e.size
    cost += w.failed * (n_out > 0)
    cost += w.worst * float(capped_square(float(np.max(r)), w.cap, w.tail))
    cost += w.lost * lost_events
    if left_envelope:
        cost += w.left_envelope
    return cost


def _nan_stat(values: np.ndarray, fn: Any) -> float:
    v = values[np.isfinite(values)]
    return float(fn(v)) if v.size else float("nan")


def score_mission(result: MissionResult, weights: CostWeights) -> MissionScore:
    """Score a finished mission.

    Parameters
    ----------
    result
        From :func:`pipetrack.sim.run_mission`.
    weights
        The cost weights.

    Returns
    -------
    MissionScore
    """
    tol = result.spec.envelope.tolerance_cm
    drift = np.array([s.drift_cm for s in result.steps], dtype=np.float64)
    cross = np.array([s.cross_track_cm for s in result.steps], dtype=np.float64)
    err = np.abs(cross)
    finite = np.isfinite(drift)
    err[finite] = np.maximum(err[finite], np.abs(drift[finite]))
    lost_flags = [im.lost for im in result.images]
    lost_events = sum(
        1 for i, v in enumerate(lost_flags) if v and (i == 0 or not lost_flags[i - 1])
    )
    limit = weights.tolerance_cm if weights.tolerance_cm is not None else tol
    within = bool(result.steps) and all(s.within_tolerance for s in result.steps)
    if weights.tolerance_cm is not None:
        within = bool(result.steps) and bool(np.all(err <= limit))
    cost = mission_cost(
        err,
        tolerance_cm=tol,
        lost_events=lost_events,
        left_envelope=result.stop_reason == "left_envelope",
        weights=weights,
    )
    return MissionScore(
        scenario=result.scenario,
        cost=cost,
        n_steps=len(result.steps),
        max_error_cm=float(np.max(err)) if err.size else float("nan"),
        max_abs_drift_cm=_nan_stat(np.abs(drift), np.max),
        mean_abs_drift_cm=_nan_stat(np.abs(drift), np.mean),
        rms_cross_track_cm=float(np.sqrt(np.mean(cross**2))) if cross.size else float("nan"),
        max_abs_cross_track_cm=float(np.max(np.abs(cross))) if cross.size else float("nan"),
        steps_outside=int(np.count_nonzero(err > limit)),
        within_tolerance=within,
        lost_events=lost_events,
        stop_reason=result.stop_reason,
        table=tuple(result.table_rows()),
    )


# ---------------------------------------------------------------------------
# Running a suite through an executor
# ---------------------------------------------------------------------------

_WORLDS: OrderedDict[tuple[str, int], World] = OrderedDict()


def _world(scenario: Scenario, seed: int) -> World:
    """A per-process LRU cache of built worlds (results never depend on it)."""
    from pipetrack.sim.world import World

    key = (scenario.model_dump_json(), seed)
    world = _WORLDS.get(key)
    if world is None:
        world = World.from_scenario(scenario, seed=seed)
        _WORLDS[key] = world
        while len(_WORLDS) > WORLD_CACHE_SIZE:
            _WORLDS.popitem(last=False)
    else:
        _WORLDS.move_to_end(key)
    return world


@dataclass(frozen=True, slots=True)
class _ScenarioJob:
    scenario: Scenario
    systems: tuple[FuzzySystem, ...]
    weights: CostWeights
    oracle: OracleMode = "off"


def _run_jobs(jobs: list[_ScenarioJob]) -> list[list[MissionScore]]:
    """Worker entry point: every system of each job on the job's scenario."""
    from pipetrack.sim import run_mission

    out = []
    for job in jobs:
        world = _world(job.scenario, job.scenario.seed)
        scores = []
        for system in job.systems:
            result = run_mission(job.scenario, fis=system, world=world, oracle=job.oracle)
            scores.append(score_mission(result, job.weights))
        out.append(scores)
    return out


def evaluate_suite(
    systems: Sequence[FuzzySystem],
    suite: Suite,
    executor: MapExecutor,
    *,
    weights: CostWeights | None = None,
    workers_hint: int | None = None,
    oracle: OracleMode = "off",
) -> list[list[MissionScore]]:
    """Fly every system on every scenario of a suite.

    Parameters
    ----------
    systems
        Steering systems.
    suite
        The scenarios.
    executor
        Anything with ``map(fn, iterable)``.
    weights
        Cost weights (default :class:`CostWeights`).
    workers_hint
        Sizes the batches (scenarios per task).
    oracle
        ``"off"`` (default), ``"positions"`` or ``"full"``: fly with the true
        pipe in place of what perception measured (:mod:`pipetrack.sim.oracle`),
        to see how much of a system's misses perception causes.

    Returns
    -------
    list of list of MissionScore
        ``scores[i][j]``: system ``i`` on scenario ``j``.

    Raises
    ------
    ConfigError
        An unknown ``oracle``.
    """
    w = CostWeights() if weights is None else weights
    oracle = check_oracle(oracle)
    jobs = [_ScenarioJob(sc, tuple(systems), w, oracle) for sc in suite.scenarios]
    # each job already holds len(systems) missions: keep tasks small
    per_scenario = batched_map(executor, _run_jobs, jobs, workers_hint=workers_hint, max_batch=4)
    return [[per_scenario[j][i] for j in range(len(jobs))] for i in range(len(systems))]


def suite_costs(scores: Sequence[Sequence[MissionScore]], suite: Suite) -> list[float]:
    """Weighted mean mission cost of each system (rows of :func:`evaluate_suite`).

    Parameters
    ----------
    scores
        One row of :class:`MissionScore` per system, one per suite mission.
    suite
        The suite (its weights).

    Returns
    -------
    list of float
        The cost of each system.
    """
    w = np.asarray(suite.weights, dtype=np.float64)
    total = float(np.sum(w))
    return [
        float(np.dot(w, np.array([s.cost for s in row], dtype=np.float64))) / total
        for row in scores
    ]


@dataclass(frozen=True, eq=False)
class SuiteObjective:
    """Closed-loop objective: the weighted mean mission cost over a suite.

    Parameters
    ----------
    suite
        The training suite.
    weights
        The cost weights.
    workers_hint
        Sizes the batches for the executor (``None`` = this machine's CPUs).
    """

    suite: Suite
    weights: CostWeights = CostWeights()
    workers_hint: int | None = None

    def evaluate(self, systems: Sequence[FuzzySystem], executor: MapExecutor) -> list[float]:
        """Suite cost of each system.

        Parameters
        ----------
        systems
            Candidate systems.
        executor
            Runs the missions.

        Returns
        -------
        list of float
        """
        scores = evaluate_suite(
            systems, self.suite, executor, weights=self.weights, workers_hint=self.workers_hint
        )
        return suite_costs(scores, self.suite)

    def settings(self) -> dict[str, Any]:
        """The suite's identity and the weights (for resume checks and reports)."""
        return {
            "kind": "closed-loop",
            "suite": self.suite.settings(),
            "weights": self.weights.to_dict(),
        }
