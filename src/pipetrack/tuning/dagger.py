"""Recording demonstrations from the simulated expert, and DAgger.

:func:`record_expert` produces a demonstrations file
(:mod:`pipetrack.tuning.demonstrations`) without an operator: the geometric
expert (:class:`pipetrack.sim.pilot.GeometricExpert`, a controller that knows
the true pipe) drives the simulated vehicle through a suite of scenarios, and
every image's features are logged with the set points it chose.
:func:`record_learner` has the expert label the images another system's
flights produce instead (:func:`relabel_flight`; DAgger, Ross, Gordon &
Bagnell 2011).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.sim.pilot import GeometricExpert, expert_labels, expert_scenario
from pipetrack.tuning.cost import CostWeights, MissionScore, score_mission
from pipetrack.tuning.demonstrations import DEFAULT_INPUTS, Demonstrations
from pipetrack.tuning.executor import MapExecutor, SerialExecutor, batched_map

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import MissionResult, Scenario
    from pipetrack.tuning.suites import Suite

__all__ = ["ExpertRecording", "record_expert", "record_learner", "relabel_flight"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ExpertRecording:
    """What :func:`record_expert` and :func:`record_learner` return.

    Attributes
    ----------
    demos
        The demonstrations (visible segments of every image).
    scores
        The tracking of whoever flew, per scenario. For :func:`record_expert`
        the expert's own: with the vehicle limits and only the rows ahead of
        each capture to go by, it is a practical upper bound for any steering
        system on these scenarios. For :func:`record_learner` the learner's.
    """

    demos: Demonstrations
    scores: tuple[MissionScore, ...]


@dataclass(frozen=True, slots=True)
class _ExpertJob:
    scenario: Scenario
    noise_deg: float
    seed: int
    weights: CostWeights


def _run_expert_jobs(
    jobs: list[_ExpertJob],
) -> list[tuple[list[tuple[int, int, FloatArray, float, bool]], MissionScore]]:
    from pipetrack.sim import run_mission

    out = []
    for job in jobs:
        sc = expert_scenario(job.scenario)
        labels = expert_labels(job.scenario)
        expert = GeometricExpert(sc, noise_deg=job.noise_deg, seed=job.seed, labels=labels)
        result = run_mission(sc, controller=expert)
        expert.check(result)
        out.append((list(expert.rows), score_mission(result, job.weights)))
    return out


def record_expert(
    suite: Suite,
    *,
    noise_deg: float = 6.0,
    seed: int = 0,
    executor: MapExecutor | None = None,
    weights: CostWeights | None = None,
) -> ExpertRecording:
    """Fly the geometric expert through a suite and log its decisions.

    Parameters
    ----------
    suite
        The scenarios (run with the ``paper`` schedule, without actuator
        noise and with ``"greedy"`` guidance, which the expert's pose
        tracking needs). A scenario whose vehicle plans its own steps
        (``guidance = "plan"``, the default) is labelled with where the pipe
        crosses each step's row (``labels="targets"``), a ``"greedy"`` one
        with the expert's planned steps (:class:`GeometricExpert`).
    noise_deg
        Perturbation of the executed set points (see :class:`GeometricExpert`).
    seed
        Seeds the expert (scenario ``i`` uses ``seed + i``).
    executor
        Runs the missions (``None`` = in this process).
    weights
        Cost weights for the expert's own scores.

    Returns
    -------
    ExpertRecording
        Rows for every visible segment of every image, with provenance
        columns ``scenario``, ``image``, ``segment``.
    """
    ex: MapExecutor = SerialExecutor() if executor is None else executor
    w = CostWeights() if weights is None else weights
    jobs = [_ExpertJob(sc, noise_deg, seed + i, w) for i, sc in enumerate(suite.scenarios)]
    results = batched_map(ex, _run_expert_jobs, jobs, max_batch=4)
    return _recording(
        suite, results, source=f"geometric expert on suite {suite.name!r}", who="the expert"
    )


def _recording(
    suite: Suite,
    results: Sequence[tuple[Sequence[tuple[int, int, FloatArray, float, bool]], MissionScore]],
    *,
    source: str,
    who: str,
) -> ExpertRecording:
    """The visible segments' rows of every scenario, with provenance columns, and the scores."""
    feats: list[FloatArray] = []
    labels: list[float] = []
    weights_out: list[float] = []
    extra: dict[str, list[str]] = {"scenario": [], "image": [], "segment": []}
    for (rows, _), sc, sw in zip(results, suite.scenarios, suite.weights, strict=True):
        for image, segment, f, label, visible in rows:
            if not visible:
                continue
            feats.append(f)
            labels.append(label)
            weights_out.append(sw)
            extra["scenario"].append(sc.name)
            extra["image"].append(str(image))
            extra["segment"].append(str(segment))
    if not feats:
        raise ConfigError(
            f"suite {suite.name!r}: {who} recorded no visible segment; expected scenarios "
            "where the pipeline is in view"
        )
    demos = Demonstrations(
        features=np.vstack(feats),
        set_points=np.asarray(labels, dtype=np.float64),
        weights=np.asarray(weights_out, dtype=np.float64),
        input_names=DEFAULT_INPUTS,
        extra={k: tuple(v) for k, v in extra.items()},
        source=source,
    )
    return ExpertRecording(demos=demos, scores=tuple(score for _, score in results))


# ---------------------------------------------------------------------------
# The expert labels the learner's own flights (DAgger)
# ---------------------------------------------------------------------------


def relabel_flight(
    scenario: Scenario,
    result: MissionResult,
    *,
    seed: int = 0,
    labels: Literal["targets", "plan"] | None = None,
) -> list[tuple[int, int, FloatArray, float, bool]]:
    """The geometric expert's labels for every image of a flown mission.

    Whoever flew the mission (a fuzzy system, a pilot), each image's
    segments are labelled with what :class:`GeometricExpert` would have
    answered from that image's capture pose: the states are the flier's,
    the answers the expert's. This is the aggregation step of DAgger (Ross,
    Gordon & Bagnell 2011, "A reduction of imitation learning and structured
    prediction to no-regret online learning"): a system fitted only to the
    expert's own flights never sees the states its own mistakes lead to.

    Parameters
    ----------
    scenario
        The scenario the mission flew (its pipe, vehicle and camera).
    result
        The mission (:func:`pipetrack.sim.run_mission`), with its image records.
    seed
        Seeds the expert's step planner (used where the pipe does not cross
        a segment's row, and for ``"greedy"`` vehicles).
    labels
        What the expert answers (:class:`GeometricExpert`); ``None`` =
        ``"targets"`` for a vehicle that plans its own steps (``guidance =
        "plan"``), ``"plan"`` for a ``"greedy"`` one, as :func:`record_expert`.

    Returns
    -------
    list of (image, segment, features, label, visible)
        One row per segment of every image, 1-based image and segment.

    Raises
    ------
    ConfigError
        A scenario rendered mirrored (``mirror_render``), whose images do
        not show the world the expert measures.
    """
    if scenario.mirror_render:
        raise ConfigError(
            f"scenario {scenario.name!r}: mirror_render is set; the expert labels the "
            "unmirrored world, expected mirror_render = false"
        )
    expert = GeometricExpert(scenario, seed=seed, labels=labels or expert_labels(scenario))
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xDA6]))
    rows: list[tuple[int, int, FloatArray, float, bool]] = []
    for rec in result.images:
        features = np.asarray(rec.features, dtype=np.float64)
        visible = np.asarray(rec.visible, dtype=bool)
        answer, _ = expert.plan_at((rec.x_m, rec.y_m, rec.heading_deg), features.shape[0], rng)
        for k in range(features.shape[0]):
            rows.append((rec.index, k + 1, features[k].copy(), float(answer[k]), bool(visible[k])))
    return rows


@dataclass(frozen=True, slots=True)
class _LearnerJob:
    scenario: Scenario
    system: FuzzySystem
    seed: int
    weights: CostWeights


def _run_learner_jobs(
    jobs: list[_LearnerJob],
) -> list[tuple[list[tuple[int, int, FloatArray, float, bool]], MissionScore]]:
    from pipetrack.sim import run_mission

    out = []
    for job in jobs:
        result = run_mission(job.scenario, fis=job.system)
        rows = relabel_flight(job.scenario, result, seed=job.seed)
        out.append((rows, score_mission(result, job.weights)))
    return out


def record_learner(
    suite: Suite,
    system: FuzzySystem,
    *,
    seed: int = 0,
    executor: MapExecutor | None = None,
    weights: CostWeights | None = None,
) -> ExpertRecording:
    """Fly ``system`` through a suite and have the geometric expert label its images.

    The missions are flown as the scenarios define them (schedule, guidance,
    actuator noise), steered by ``system``; every visible segment is then
    labelled by :func:`relabel_flight`. Added to the expert's own
    demonstrations (:func:`record_expert`) and fitted again, these rows
    teach a system what to do in the states its own errors lead to (DAgger).

    Parameters
    ----------
    suite
        The scenarios.
    system
        The steering system that flies them (the learner).
    seed
        Seeds the expert's planner (scenario ``i`` uses ``seed + i``).
    executor
        Runs the missions (``None`` = in this process).
    weights
        Cost weights for the learner's scores.

    Returns
    -------
    ExpertRecording
        The rows (provenance columns ``scenario``, ``image``, ``segment``)
        and the learner's own score on each scenario.
    """
    ex: MapExecutor = SerialExecutor() if executor is None else executor
    w = CostWeights() if weights is None else weights
    jobs = [_LearnerJob(sc, system, seed + i, w) for i, sc in enumerate(suite.scenarios)]
    results = batched_map(ex, _run_learner_jobs, jobs, max_batch=4)
    return _recording(
        suite,
        results,
        source=f"geometric expert labelling {system.name!r} on suite {suite.name!r}",
        who=f"system {system.name!r}",
    )
