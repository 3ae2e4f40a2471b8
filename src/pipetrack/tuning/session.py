"""A whole tuning session: what ``pipetrack tune`` does, as a function.

:func:`run_session` resolves the suites, builds the parameter space and the
objective (closed loop, or demonstrations with ``expert_csv``), runs the
tuner with checkpoints, rounds the best system to a readable precision,
flies the base and the tuned system on the training suite, the held-out
validation suite and the paper's scenario, and writes

``tuned.fis``
    The tuned system, with a ``%`` header comment giving the options that
    define it (:data:`RECORDED_OPTIONS`, not the command line: a resumed
    run writes the very bytes an uninterrupted one does), the settings, the
    seed and the cost.
``report.json``, ``report.md``
    :class:`~pipetrack.tuning.report.TuningReport`.
``best.fis``, ``checkpoint.pkl``
    Written after every generation (:mod:`~pipetrack.tuning.checkpoint`).

If the run is interrupted (Ctrl-C) during the closed loop, ``best.fis`` and
the checkpoint of the last complete generation stay on disk and the session
returns early with ``outcome.result.interrupted``; ``resume=True`` continues
it. An interruption at another stage propagates. Either way the missions
still running are abandoned: the pool's workers are killed, not waited for
(:func:`~pipetrack.tuning.executor.shutdown_executor`).

The session writes files but draws nothing: the convergence figure is
:meth:`TuningResult.plot() <pipetrack.tuning.cmaes.TuningResult.plot>`
(``pipetrack tune`` writes it as ``convergence.png``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipetrack import _checks
from pipetrack.errors import TuningError
from pipetrack.fuzzy import FuzzySystem, dumps
from pipetrack.tuning.checkpoint import atomic_write_text
from pipetrack.tuning.cmaes import GenerationRecord, Objective, TuningResult, import_cma, tune
from pipetrack.tuning.cost import (
    CostWeights,
    MissionScore,
    SuiteObjective,
    evaluate_suite,
    suite_costs,
)
from pipetrack.tuning.demonstrations import Demonstrations, load_demonstrations
from pipetrack.tuning.executor import (
    MapExecutor,
    WhileMapping,
    default_workers,
    leased_executor,
)
from pipetrack.tuning.fit import DemonstrationObjective
from pipetrack.tuning.options import DEFAULT_BASE, SessionOptions
from pipetrack.tuning.parameters import ParameterSpace, widened_outputs
from pipetrack.tuning.report import SuiteFigures, TuningReport, suite_figures, write_report
from pipetrack.tuning.suites import (
    Suite,
    check_disjoint,
    named_suite,
    resolve_suite,
    selection_suite_for,
    validation_suite_for,
)

__all__ = [
    "DEFAULT_BASE",
    "RECORDED_OPTIONS",
    "SessionOptions",
    "SessionOutcome",
    "recorded_options",
    "round_system",
    "run_session",
    "tuned_header",
]

TUNED_FIS_NAME = "tuned.fis"
TUNED_JSON_NAME = "tuned.json"

#: The options that define the tuned system: ``tuned.fis``'s header and
#: ``tuned.json`` list them (not ``out_dir``, ``workers``, ``resume``, ...).
RECORDED_OPTIONS = (
    "suite",
    "fis",
    "budget",
    "seed",
    "validation",
    "variables",
    "rule_weights",
    "rule_consequents",
    "symmetry",
    "popsize",
    "sigma0",
    "init",
    "init_budget",
    "init_sigma0",
    "expert_noise_deg",
    "dagger_rounds",
    "huber_deg",
    "selection",
    "output_margin_deg",
)


@dataclass(frozen=True, eq=False)
class SessionOutcome:
    """What a session produced.

    Attributes
    ----------
    result
        The tuner's result.
    tuned
        The tuned system as written to ``tuned.fis`` (rounded), or None if
        the run was interrupted.
    report
        The report, or None (interrupted, or ``validate=False``).
    paths
        Files written: ``tuned``, ``best``, ``checkpoint``, ``json``, ``markdown``, ``record``.
    """

    result: TuningResult
    tuned: FuzzySystem | None
    report: TuningReport | None
    paths: dict[str, Path]


def _quantum(width: float) -> float:
    return float(10.0 ** (math.floor(math.log10(width)) - 6))


def round_system(system: FuzzySystem) -> FuzzySystem:
    """Round membership parameters to 1e-6 of each range's magnitude, weights to 1e-6.

    Keeps a tuned file readable; the change is far below anything that
    matters (and symmetric systems stay exactly symmetric).

    Parameters
    ----------
    system
        The system.

    Returns
    -------
    FuzzySystem
    """

    def var(v: Any) -> Any:
        q = _quantum(v.range[1] - v.range[0])
        terms = tuple(
            dataclasses.replace(t, params=tuple(round(p / q) * q for p in t.params))
            for t in v.terms
        )
        return dataclasses.replace(v, terms=terms)

    rules = tuple(dataclasses.replace(r, weight=round(r.weight, 6)) for r in system.rules)
    return dataclasses.replace(
        system,
        inputs=tuple(var(v) for v in system.inputs),
        outputs=tuple(var(v) for v in system.outputs),
        rules=rules,
    )


def _selection_info(result: TuningResult) -> dict[str, Any] | None:
    """What the selection suite decided, or None without one."""
    if result.selection_cost is None:
        return None
    return {
        "suite": result.settings["selection"]["suite"]["name"],
        "generation": result.selected_generation,
        "cost": result.selection_cost,
        "initial_cost": result.history[0].selection_cost,
        "best_training_cost": result.best_cost,
    }


def recorded_options(options: SessionOptions) -> dict[str, Any]:
    """The options that define the tuned system (:data:`RECORDED_OPTIONS`), JSON-ready.

    Parameters
    ----------
    options
        The session's options.

    Returns
    -------
    dict
        In :data:`RECORDED_OPTIONS` order; ``fis`` as given (``None``:
        :data:`DEFAULT_BASE`), ``variables`` as a list.
    """
    opts = {k: getattr(options, k) for k in RECORDED_OPTIONS}
    opts["fis"] = DEFAULT_BASE if opts["fis"] is None else str(opts["fis"])
    if opts["variables"] is not None:
        opts["variables"] = list(opts["variables"])
    return opts


def tuned_header(
    *,
    options: dict[str, Any],
    settings: dict[str, Any],
    cost: float,
    initial_cost: float,
    generations: int,
    selection: dict[str, Any] | None = None,
) -> str:
    """The ``%`` comment block at the top of a tuned ``.fis`` file.

    Parameters
    ----------
    options
        The options that define the result (:func:`recorded_options`); the
        command line is not recorded, so that a resumed run (``--resume``,
        another ``--out`` or ``--workers``) writes the same bytes as an
        uninterrupted one.
    settings
        The tuner's settings (:attr:`~pipetrack.tuning.cmaes.TuningResult.settings`).
    cost, initial_cost
        The tuned and the base system's training cost.
    generations
        Generations run.
    selection
        What the selection suite decided, if there was one.

    Returns
    -------
    str
        Lines starting with ``%``, each ending with a newline.
    """
    lines = [
        "% Tuned by pipetrack tune (see docs/tuning.md).",
        f"% options: {json.dumps(options)}",
        f"% seed: {settings.get('seed')}  popsize: {settings.get('popsize')}  "
        f"sigma0: {settings.get('sigma0')}  generations: {generations}",
        f"% objective: {json.dumps(settings.get('objective', {}), sort_keys=True)}",
        f"% space: {settings['space']['variables']} rule_weights="
        f"{settings['space']['rule_weights']} symmetry={settings['space']['symmetry']}",
        f"% cost: {initial_cost:.6g} (base) -> {cost:.6g} (tuned, training objective)",
    ]
    if selection is not None:
        lines.append(
            f"% selected on {selection['suite']}: generation {selection['generation']}'s best, "
            f"selection cost {selection['initial_cost']:.6g} (base) -> {selection['cost']:.6g}"
        )
    return "\n".join(lines) + "\n"


def tuned_record(
    options: SessionOptions,
    result: TuningResult,
    fis_path: Path,
    report: TuningReport | None,
    *,
    base: FuzzySystem | None = None,
) -> dict[str, Any]:
    """The JSON sidecar of a tuned file: how it was made and what it scored.

    Parameters
    ----------
    options
        The session's options.
    result
        The tuner's result.
    fis_path
        The written ``tuned.fis`` (its SHA-256 is recorded).
    report
        The before/after report, if the session validated.
    base
        The system the session started from (before any warm start); its
        SHA-256 (of its ``.fis`` text) is recorded as ``base_sha256``.

    Returns
    -------
    dict
        ``command``, ``options`` (:data:`RECORDED_OPTIONS`), ``settings``,
        ``generations``, ``evaluations``, ``initial_cost``, ``cost``,
        ``fis_sha256``, and with a report ``paper`` (the tuned system's paper
        scenario score: ``cost``, ``max_abs_drift_cm``, ``table``) and
        ``figures`` (training and validation, before and after).
    """
    import hashlib

    record: dict[str, Any] = {
        "command": options.command,
        "options": recorded_options(options),
        "weights": options.weights.to_dict(),
        "settings": result.settings,
        "generations": result.generations,
        "evaluations": result.evaluations,
        "initial_cost": result.initial_cost,
        "cost": result.cost,
        "elapsed_s": round(result.elapsed_s, 1),
        "fis_sha256": hashlib.sha256(fis_path.read_bytes()).hexdigest(),
    }
    selection = _selection_info(result)
    if selection is not None:
        record["selection"] = selection
    if base is not None:
        text = dumps(base, format="fis").encode("utf-8")
        record["base_sha256"] = hashlib.sha256(text).hexdigest()
    if report is not None:
        if report.paper is not None:
            before, after = report.paper
            record["paper"] = {
                "cost": after.cost,
                "max_abs_drift_cm": after.max_abs_drift_cm,
                "table": [list(r) for r in after.table],
                "untuned_max_abs_drift_cm": before.max_abs_drift_cm,
            }
        record["figures"] = {
            role: {k: v.to_dict() for k, v in pair.items()}
            for role, pair in report.figures.items()
        }
    return record


INIT_FIS_NAME = "init.fis"
EXPERT_CSV_NAME = "expert.csv"


def _expert_init(
    base: FuzzySystem,
    train: Suite,
    options: SessionOptions,
    ex: MapExecutor,
    stage: Callable[[str], None],
    on_fit_generation: Callable[[GenerationRecord], None] | None = None,
) -> FuzzySystem:
    """Fit ``base`` to the geometric expert on ``train``: the closed loop's start.

    Deterministic (seeded), and kept in ``init.fis`` so that a resume starts
    from the very same system without redoing the fit. ``on_fit_generation``
    sees every iteration of every fit (each fit starts at generation 0).
    """
    from pipetrack.fuzzy import load
    from pipetrack.tuning.dagger import record_expert, record_learner
    from pipetrack.tuning.demonstrations import write_demonstrations

    out = Path(options.out_dir)
    init_path = out / INIT_FIS_NAME
    if options.resume and init_path.is_file():
        return load(init_path)
    stage(f"recording the geometric expert on {train.name} ({len(train)} missions)")
    # the fit's CMA-ES is imported here while the workers fly the expert
    recording_ex = WhileMapping(ex, import_cma)
    rec = record_expert(
        train, noise_deg=options.expert_noise_deg, seed=options.seed, executor=recording_ex
    )
    space = _space(base, options)

    def fit(demos: Demonstrations) -> tuple[FuzzySystem, TuningResult]:
        n, budget = len(demos), options.init_budget
        stage(f"fitting {base.name} to {n} demonstrations ({budget} generations)")
        return _fit(space, demos, options, ex, on_fit_generation)

    parts = [_with_round(rec.demos, 0)]

    def save() -> Demonstrations:
        """Every row so far, in expert.csv (kept if a later fit is interrupted)."""
        demos = Demonstrations.concat(parts, source=rec.demos.source)
        write_demonstrations(
            out / EXPERT_CSV_NAME,
            demos,
            comments=[
                f"geometric expert on suite {train.name}, for init.fis (round 0: its own "
                "flights; round r: fit r-1's flights, DAgger)"
            ],
        )
        return demos

    system, result = fit(save())
    fits = [(system, result)]
    train_costs: list[float] = []
    for r in range(1, options.dagger_rounds + 1):
        stage(f"DAgger round {r}: the expert labels fit {r - 1}'s flights on {train.name}")
        flown = record_learner(
            train, system, seed=options.seed + 1000 * r, executor=ex, weights=options.weights
        )
        train_costs.append(suite_costs([flown.scores], train)[0])
        parts.append(_with_round(flown.demos, r))
        system, result = fit(save())
        fits.append((system, result))
    note = ""
    if options.dagger_rounds:
        system, result, note = _dagger_choice(fits, train_costs, train, ex, options)
    atomic_write_text(
        init_path,
        f"% {base.name} fitted to the geometric expert on suite {train.name}: "
        f"{result.settings['objective']['cost']}, {result.initial_cost:.4g} -> "
        f"{result.cost:.4g}{note}\n" + dumps(system, format="fis"),
    )
    return system


def _fit(
    space: ParameterSpace,
    demos: Demonstrations,
    options: SessionOptions,
    ex: MapExecutor,
    on_fit_generation: Callable[[GenerationRecord], None] | None,
) -> tuple[FuzzySystem, TuningResult]:
    """One fit of the base (``space``) to demonstrations: the system rounded, and the run."""
    result = tune(
        space,
        DemonstrationObjective(demos, huber_deg=options.huber_deg, workers_hint=options.workers),
        budget=options.init_budget,
        seed=options.seed,
        sigma0=options.init_sigma0,
        executor=ex,
        on_generation=on_fit_generation,
    )
    return dataclasses.replace(round_system(result.system), name=space.base.name), result


def _dagger_choice(
    fits: list[tuple[FuzzySystem, TuningResult]],
    train_costs: list[float],
    train: Suite,
    ex: MapExecutor,
    options: SessionOptions,
) -> tuple[FuzzySystem, TuningResult, str]:
    """The DAgger fit with the lowest training cost (the last one flown here), and a note."""
    last = evaluate_suite([fits[-1][0]], train, ex, weights=options.weights)[0]
    costs = [*train_costs, suite_costs([last], train)[0]]
    chosen = min(range(len(costs)), key=costs.__getitem__)
    system, result = fits[chosen]
    note = (
        f"; DAgger: {options.dagger_rounds} rounds, training costs "
        + ", ".join(f"{c:.4g}" for c in costs)
        + f", fit {chosen} chosen"
    )
    return system, result, note


def _with_round(demos: Demonstrations, r: int) -> Demonstrations:
    """``demos`` with a provenance column ``round`` (DAgger's round, 0 = the expert's flights)."""
    return dataclasses.replace(demos, extra={**demos.extra, "round": (str(r),) * len(demos)})


def _load_base(fis: str | Path | FuzzySystem | None) -> FuzzySystem:
    from pipetrack.steering import load_steering_fis

    return load_steering_fis(DEFAULT_BASE if fis is None else fis)


def _check_dagger(options: SessionOptions) -> None:
    """``dagger_rounds`` >= 0, and only with the expert warm start of a closed loop."""
    _checks.integer("dagger_rounds", options.dagger_rounds, low=0, error=TuningError)
    if options.dagger_rounds and (options.expert_csv is not None or options.init != "expert"):
        raise TuningError(
            f"dagger_rounds: got {options.dagger_rounds}, but DAgger refines the expert warm "
            "start of a closed-loop run: expected init='expert' and no expert_csv"
        )


def _session_suites(options: SessionOptions) -> tuple[Suite, Suite, Suite | None]:
    """The training, validation and selection suites, checked disjoint."""
    train = resolve_suite(options.suite)
    validation = (
        resolve_suite(options.validation)
        if options.validation is not None
        else validation_suite_for(train)
    )
    check_disjoint(train, validation)
    selection: Suite | None = None
    if options.expert_csv is None and options.selection != "none":
        selection = (
            selection_suite_for(train)
            if options.selection == "auto"
            else resolve_suite(options.selection)
        )
    if selection is not None:
        check_disjoint(train, selection)
        check_disjoint(selection, validation)
    return train, validation, selection


def _objective(
    options: SessionOptions, base: FuzzySystem, train: Suite, workers_hint: int
) -> Objective:
    """The demonstrations' fit with ``expert_csv``, else the closed loop on ``train``."""
    if options.expert_csv is not None:
        out_var = base.outputs[0]
        demos = load_demonstrations(
            options.expert_csv, input_names=base.input_names, set_point_range=out_var.range
        )
        return DemonstrationObjective(
            demos, huber_deg=options.huber_deg, workers_hint=workers_hint
        )
    return SuiteObjective(train, options.weights, workers_hint=workers_hint)


def _write_tuned(
    options: SessionOptions, result: TuningResult, original: FuzzySystem
) -> tuple[FuzzySystem, Path]:
    """``tuned.fis``: the result rounded, named after the base, with its header."""
    tuned = dataclasses.replace(round_system(result.system), name=f"{original.name}_tuned")
    header = tuned_header(
        options=recorded_options(options),
        settings=result.settings,
        cost=result.cost,
        initial_cost=result.initial_cost,
        generations=result.generations,
        selection=_selection_info(result),
    )
    path = Path(options.out_dir) / TUNED_FIS_NAME
    atomic_write_text(path, header + dumps(tuned, format="fis"))
    return tuned, path


def _write_record(
    options: SessionOptions,
    result: TuningResult,
    tuned_path: Path,
    report: TuningReport | None,
    original: FuzzySystem,
) -> Path:
    """``tuned.json``: :func:`tuned_record`."""
    path = Path(options.out_dir) / TUNED_JSON_NAME
    record = tuned_record(options, result, tuned_path, report, base=original)
    atomic_write_text(path, json.dumps(record, indent=2, allow_nan=False) + "\n")
    return path


def _space(base: FuzzySystem, options: SessionOptions) -> ParameterSpace:
    """The parameter space the options name, of ``base``."""
    return ParameterSpace.from_system(
        base,
        variables=options.variables,
        rule_weights=options.rule_weights,
        rule_consequents=options.rule_consequents,
        symmetry=options.symmetry,
    )


def _finish(
    options: SessionOptions,
    result: TuningResult,
    original: FuzzySystem,
    space: ParameterSpace,
    suites: tuple[Suite, Suite],
    ex: MapExecutor,
    workers_hint: int,
    stage: Callable[[str], None],
) -> SessionOutcome:
    """After a complete run: ``tuned.fis``, the report (with ``validate``), ``tuned.json``."""
    out = Path(options.out_dir)
    paths = {"best": out / "best.fis", "checkpoint": out / "checkpoint.pkl"}
    tuned, paths["tuned"] = _write_tuned(options, result, original)
    report = None
    if options.validate:
        train, validation = suites
        report = _validate(
            original, tuned, result, space, train, validation, ex, options, workers_hint, stage
        )
        paths.update(write_report(report, out))
    paths["record"] = _write_record(options, result, paths["tuned"], report, original)
    return SessionOutcome(result, tuned, report, paths)


# 82 lines: a 38-line docstring; the body delegates to _check_dagger, _session_suites,
# _objective, _expert_init, tune and _finish
def run_session(
    options: SessionOptions,
    *,
    executor: MapExecutor | None = None,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    on_fit_generation: Callable[[GenerationRecord], None] | None = None,
    on_stage: Callable[[str], None] | None = None,
) -> SessionOutcome:
    """Run a tuning session (module docstring).

    Parameters
    ----------
    options
        What to tune and how.
    executor
        Runs the missions (``None`` = :func:`~pipetrack.tuning.executor.make_executor`
        with ``options.workers``, shut down at the end).
    on_generation
        Progress callback, once per closed-loop (or ``expert_csv``) generation
        (generation 0 included).
    on_fit_generation
        Progress callback of the expert warm start (``init="expert"``): once
        per iteration of its fit to the demonstrations, 0 to ``init_budget``;
        with DAgger each round's fit starts again at 0.
    on_stage
        Called with a short description when a stage starts ("tuning",
        "validating on holdout", ...).

    Returns
    -------
    SessionOutcome

    Raises
    ------
    TuningError, ConfigError
        Bad options, a suite that is not held out, a resume that does not match.
    """
    stage = on_stage or (lambda _msg: None)
    _check_dagger(options)
    out = Path(options.out_dir)
    original = _load_base(options.fis)
    train, validation, selection = _session_suites(options)
    # the tuned system starts from the base with the wider output universe;
    # reports compare against the base as given
    base = widened_outputs(original, options.output_margin_deg)
    workers_hint = options.workers or default_workers()
    objective = _objective(options, base, train, workers_hint)

    with leased_executor(executor, options.workers) as lease:
        ex = lease.executor
        if options.expert_csv is None and options.init == "expert":
            base = _expert_init(base, train, options, ex, stage, on_fit_generation)
        space = _space(base, options)
        stage("tuning")
        result = tune(
            space,
            objective,
            budget=options.budget,
            seed=options.seed,
            popsize=options.popsize,
            sigma0=options.sigma0,
            executor=ex,
            out_dir=out,
            resume=options.resume,
            on_generation=on_generation,
            selection=None
            if selection is None
            else SuiteObjective(selection, options.weights, workers_hint=workers_hint),
        )
        if result.interrupted:  # the workers are killed, not waited for
            paths = {"best": out / "best.fis", "checkpoint": out / "checkpoint.pkl"}
            return SessionOutcome(result, None, None, paths)
        outcome = _finish(
            options, result, original, space, (train, validation), ex, workers_hint, stage
        )
        lease.abandon = False
        return outcome


def _validate(
    base: FuzzySystem,
    tuned: FuzzySystem,
    result: TuningResult,
    space: ParameterSpace,
    train: Suite,
    validation: Suite,
    ex: MapExecutor,
    options: SessionOptions,
    workers_hint: int,
    stage: Callable[[str], None],
) -> TuningReport:
    systems = [base, tuned]
    figures: dict[str, dict[str, SuiteFigures]] = {}
    by_name: dict[str, list[list[MissionScore]]] = {}
    for role, suite in (("training", train), ("validation", validation)):
        stage(f"flying untuned and tuned on {role} suite {suite.name} ({len(suite)} missions)")
        scores = evaluate_suite(
            systems, suite, ex, weights=options.weights, workers_hint=workers_hint
        )
        by_name[suite.name] = scores
        figures[role] = {
            "before": suite_figures(
                scores[0], suite=suite.name, system=base.name, weights=suite.weights
            ),
            "after": suite_figures(
                scores[1], suite=suite.name, system=tuned.name, weights=suite.weights
            ),
        }
    paper_pair = _paper_scores(systems, train, by_name, ex, options.weights)
    result_info = {
        "generations": result.generations,
        "evaluations": result.evaluations,
        "initial_cost": result.initial_cost,
        "cost": result.cost,
        "stop_reason": result.stop_reason,
        "elapsed_s": round(result.elapsed_s, 3),
        "improvement": result.improvement,
    }
    selection = _selection_info(result)
    if selection is not None:
        result_info["selection_suite"] = selection["suite"]
        result_info["selection_cost"] = selection["cost"]
        result_info["selected_generation"] = selection["generation"]
        result_info["best_training_cost"] = selection["best_training_cost"]
    return TuningReport(
        command=options.command or "run_session(...)",
        settings=result.settings,
        result=result_info,
        history=tuple(r.to_dict() for r in result.history),
        figures=figures,
        paper=paper_pair,
        parameters=space.describe(result.z),
    )


def _paper_scores(
    systems: Sequence[FuzzySystem],
    train: Suite,
    done: dict[str, list[list[MissionScore]]],
    ex: MapExecutor,
    weights: CostWeights,
) -> tuple[MissionScore, MissionScore] | None:
    for scores in done.values():
        for j, s in enumerate(scores[0]):
            if s.scenario == "paper":
                return scores[0][j], scores[1][j]
    try:
        paper = named_suite("paper")
    except TuningError:  # pragma: no cover - the built-in always exists
        return None
    scores = evaluate_suite(systems, paper, ex, weights=weights)
    return scores[0][0], scores[1][0]
