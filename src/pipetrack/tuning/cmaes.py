"""The tuner: CMA-ES over a :class:`~pipetrack.tuning.parameters.ParameterSpace`.

One generation: CMA-ES proposes ``popsize`` points of the unit cube, each is
decoded to a valid fuzzy system, the objective scores them all at once (in
parallel through the executor), CMA-ES updates its search distribution, and
the tuner writes a checkpoint and the best system so far.

Reproducible: CMA-ES draws its samples from a generator of its own (seeded
from ``seed`` and pickled with the strategy in every checkpoint; ``cma``'s
few direct uses of NumPy's global generator see a private, checkpointed
state too, never shared with other code) and the objectives are deterministic, so
the same settings and seed give the same result, with any executor or
number of workers, whether the run was interrupted and resumed or not.

The base system is scored first ("generation 0") and competes for best, so
the tuned system is never worse than the base on the training objective.

Selection (early stopping). A closed loop over a few dozen missions can fit
those missions rather than the task: the training cost keeps falling while
held-out missions get worse. With a ``selection`` objective (the same cost
on other missions, disjoint from training and validation) each generation's
best candidate, the base's included, is also scored on it, and the result is
the candidate with the lowest *selection* cost: the base system when no
generation generalises better.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import TuningError
from pipetrack.fuzzy import FuzzySystem, dumps
from pipetrack.tuning.checkpoint import (
    BEST_FIS_NAME,
    CHECKPOINT_VERSION,
    Checkpoint,
    atomic_write_text,
    load_checkpoint,
    save_checkpoint,
)
from pipetrack.tuning.executor import MapExecutor, leased_executor
from pipetrack.tuning.parameters import ParameterSpace

__all__ = [
    "GenerationRecord",
    "Objective",
    "PointObjective",
    "TuningResult",
    "TuningRun",
    "default_popsize",
    "import_cma",
    "space_settings",
    "tune",
]

FloatArray = npt.NDArray[np.float64]


class Objective(Protocol):
    """A cost to minimise over fuzzy systems (lower is better)."""

    def evaluate(self, systems: Sequence[FuzzySystem], executor: MapExecutor) -> list[float]:
        """Cost of each system, in order; deterministic."""
        ...

    def settings(self) -> dict[str, Any]:
        """JSON-ready description: a resume must present the same."""
        ...


@runtime_checkable
class PointObjective(Objective, Protocol):
    """An objective that can also score points of a space, decoding them where it works.

    The tuner then hands it a generation's normalised points instead of the
    decoded systems, so that the decoding runs in the workers beside the
    scoring rather than serially in the tuner's process; the costs are the
    very numbers :meth:`evaluate` gives for ``[space.decode(z) for z in points]``.
    """

    def evaluate_points(
        self, space: ParameterSpace, points: Sequence[FloatArray], executor: MapExecutor
    ) -> list[float]:
        """Cost of ``space.decode(z)`` for each point, in order; deterministic."""
        ...


@dataclass(frozen=True, slots=True)
class GenerationRecord:
    """What happened in one generation.

    Attributes
    ----------
    generation
        1-based generation number (0 = the base system alone).
    best_cost
        Lowest cost in this generation.
    median_cost
        Median cost of the population.
    best_so_far
        Lowest cost seen in any generation up to this one (the base's included).
    sigma
        CMA-ES step size after the update (in normalised units).
    evaluations
        Candidate evaluations so far.
    elapsed_s
        Wall time since the run started (over every session, resumed ones too).
    generation_s
        Wall time of this generation.
    selection_cost
        With a selection objective: the selection cost of this generation's
        best candidate; otherwise None.
    selected_so_far
        With a selection objective: the lowest selection cost up to this
        generation (the result's); otherwise None.
    """

    generation: int
    best_cost: float
    median_cost: float
    best_so_far: float
    sigma: float
    evaluations: int
    elapsed_s: float
    generation_s: float
    selection_cost: float | None = None
    selected_so_far: float | None = None

    def to_dict(self) -> dict[str, float | int | None]:
        """JSON-ready values (the selection fields only when there is a selection)."""
        out: dict[str, float | int | None] = {
            "generation": self.generation,
            "best_cost": self.best_cost,
            "median_cost": self.median_cost,
            "best_so_far": self.best_so_far,
            "sigma": self.sigma,
            "evaluations": self.evaluations,
            "elapsed_s": round(self.elapsed_s, 3),
            "generation_s": round(self.generation_s, 3),
        }
        if self.selection_cost is not None:
            out["selection_cost"] = self.selection_cost
            out["selected_so_far"] = self.selected_so_far
        return out


@dataclass(frozen=True, slots=True)
class TuningResult:
    """The outcome of a tuning run.

    Attributes
    ----------
    system
        The best system found (the base system if nothing beat it): lowest
        training cost, or with a selection objective lowest selection cost
        among the generations' best candidates.
    z
        Its normalised coordinates in the parameter space.
    cost
        Its cost on the training objective.
    initial_cost
        The base system's cost.
    generations
        Generations completed.
    evaluations
        Candidate evaluations (the base's included).
    history
        One record per generation, generation 0 (the base) first.
    stop_reason
        ``"budget"``, ``"interrupted"`` (Ctrl-C: everything up to the last
        complete generation is kept) or CMA-ES's own criterion
        (e.g. ``"converged: tolfun"``).
    settings
        The run's settings (what a resume must match).
    elapsed_s
        Wall time over every session.
    out_dir
        Where the checkpoint and ``best.fis`` were written, or None.
    selection_cost
        Its selection cost, or None without a selection objective.
    selected_generation
        The generation it was the best candidate of (0 = the base), or None
        without a selection objective.
    best_cost
        The lowest training cost seen (``cost`` unless a selection objective
        preferred another candidate).
    """

    system: FuzzySystem
    z: tuple[float, ...]
    cost: float
    initial_cost: float
    generations: int
    evaluations: int
    history: tuple[GenerationRecord, ...]
    stop_reason: str
    settings: dict[str, Any]
    elapsed_s: float
    out_dir: Path | None
    selection_cost: float | None = None
    selected_generation: int | None = None
    best_cost: float | None = None

    @property
    def interrupted(self) -> bool:
        """Whether the run was stopped by Ctrl-C."""
        return self.stop_reason == "interrupted"

    @property
    def improvement(self) -> float:
        """Relative cost reduction, ``1 - cost / initial_cost`` (0 if the base cost is 0)."""
        if self.initial_cost == 0.0:
            return 0.0
        return 1.0 - self.cost / self.initial_cost

    def plot(self, *, ax: Any = None, title: str | None = None) -> Any:
        """The convergence figure (:func:`pipetrack.plots.tuning.plot_convergence`).

        Parameters
        ----------
        ax
            Axes to draw on; ``None`` makes a new figure.
        title
            Axes title; ``None`` = "Tuning convergence".

        Returns
        -------
        matplotlib.figure.Figure
        """
        from pipetrack.plots.tuning import plot_convergence

        return plot_convergence(self.history, ax=ax, title=title)


def default_popsize(n: int) -> int:
    """CMA-ES's default population size ``4 + floor(3 ln n)`` for ``n`` parameters.

    Parameters
    ----------
    n
        The number of parameters (at least 1 is used).

    Returns
    -------
    int
        The population size (Hansen's default, as the ``cma`` package's).
    """
    return 4 + math.floor(3.0 * math.log(max(n, 1)))


def space_settings(space: ParameterSpace) -> dict[str, Any]:
    """JSON-ready description of a parameter space (for fingerprints and reports)."""
    base_text = dumps(space.base, format="fis")
    return {
        "base_system": space.base.name,
        "base_sha256": hashlib.sha256(base_text.encode("utf-8")).hexdigest(),
        "variables": list(space.variables),
        "rule_weights": space.rule_weights,
        "rule_consequents": space.rule_consequents,
        "symmetry": "mirror" if space.symmetry is not None else "none",
        "min_width_frac": space.min_width_frac,
        "slots": [[s.name, s.lower, s.upper] for s in space.slots],
    }


class _PrivateRandom:
    """Run code with NumPy's legacy global generator set to a private state.

    CMA-ES draws its samples from the generator passed as its ``randn``
    option (pickled with the strategy); a few rarely used code paths of
    ``cma`` call ``np.random`` directly. Swapping a private state in and out
    around every call keeps those independent of any other user of the
    global generator, and lets a checkpoint save and restore them exactly.
    """

    def __init__(self, state: Any) -> None:
        self.state = state

    @contextlib.contextmanager
    def active(self) -> Iterator[None]:
        # cma samples from the legacy global generator: swap our state in
        outer = np.random.get_state()  # noqa: NPY002
        np.random.set_state(self.state)  # noqa: NPY002
        try:
            with warnings.catch_warnings():
                # cma reports internal events (e.g. flat fitness) as warnings;
                # they are not the user's concern and pytest turns them into errors
                warnings.filterwarnings("ignore", module=r"cma(\..*)?")
                warnings.filterwarnings("ignore", message=r".*\(time=")
                yield
        finally:
            self.state = np.random.get_state()  # noqa: NPY002
            np.random.set_state(outer)  # noqa: NPY002


def _json_equal(a: Any, b: Any) -> bool:
    return bool(json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True))


def _settings_diff(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    keys = sorted(set(old) | set(new))
    return [k for k in keys if not _json_equal(old.get(k), new.get(k))]


def tune(
    space: ParameterSpace,
    objective: Objective,
    *,
    budget: int,
    seed: int = 0,
    popsize: int | None = None,
    sigma0: float = 0.2,
    executor: MapExecutor | None = None,
    workers: int | None = None,
    out_dir: str | Path | None = None,
    resume: bool = False,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    selection: Objective | None = None,
) -> TuningResult:
    """Minimise ``objective`` over ``space`` with CMA-ES.

    Parameters
    ----------
    space
        What is tuned; the search starts at the base system (``space.x0``).
    objective
        The cost (:class:`~pipetrack.tuning.cost.SuiteObjective` for
        closed-loop tuning, :class:`~pipetrack.tuning.fit.DemonstrationObjective`
        for demonstrations).
    budget
        Number of CMA-ES generations in total (a resumed run counts the
        generations already done).
    seed
        Seed of CMA-ES's sampling (>= 0).
    popsize
        Candidates per generation; ``None`` = :func:`default_popsize`.
    sigma0
        Initial step size in normalised units (the unit cube's side is 1).
    executor
        Anything with ``map(fn, iterable)`` (a process pool, a Dask
        ``client.get_executor()``); ``None`` = :func:`~pipetrack.tuning.executor.make_executor`
        with ``workers``, shut down at the end.
    workers
        Size of the default executor (ignored when ``executor`` is given).
    out_dir
        Directory for ``checkpoint.pkl`` and ``best.fis`` after every
        generation; ``None`` = no checkpoints (and no resume).
    resume
        Continue the run checkpointed in ``out_dir`` (same settings required).
    on_generation
        Called with each :class:`GenerationRecord` after the checkpoint is
        written (generation 0 included). An exception raised there stops the
        run; ``KeyboardInterrupt`` (Ctrl-C, or SIGTERM under ``pipetrack``)
        ends it as ``"interrupted"``, there or anywhere in a generation after
        generation 0.
    selection
        Optional second objective (other missions) that picks the result
        among the generations' best candidates (module docstring); one more
        evaluation per generation.

    Returns
    -------
    TuningResult

    Raises
    ------
    TuningError
        Bad options, no checkpoint to resume, or a checkpoint with other settings.
    """
    lam = _checked_options(space, budget=budget, seed=seed, popsize=popsize, sigma0=sigma0)
    out = _checked_out_dir(out_dir, resume=resume)
    settings = _run_settings(space, objective, selection, seed=seed, popsize=lam, sigma0=sigma0)
    with leased_executor(executor, workers) as lease:
        parts = _RunParts(
            space, objective, selection, lease.executor, settings, out, time.perf_counter()
        )
        run = _open_run(parts, resume=resume, seed=seed, popsize=lam, sigma0=sigma0)
        if not resume and on_generation is not None:
            on_generation(run.history[-1])
        result = run.result(_drive(run, budget, on_generation))
        lease.abandon = result.interrupted  # an error or Ctrl-C: the workers are killed
        return result


def _open_run(
    parts: _RunParts, *, resume: bool, seed: int, popsize: int, sigma0: float
) -> TuningRun:
    """The checkpointed run to continue, or a new one with generation 0 checkpointed."""
    if resume:
        return TuningRun.resume(parts)
    run = TuningRun.start(parts, seed=seed, popsize=popsize, sigma0=sigma0)
    run.checkpoint()
    return run


def _checked_options(
    space: ParameterSpace,
    *,
    budget: int,
    seed: int,
    popsize: int | None,
    sigma0: float,
) -> int:
    """The population size, after checking :func:`tune`'s numeric options."""
    _checks.integer("budget", budget, low=0, error=TuningError)
    _checks.integer("seed", seed, low=0, error=TuningError)
    _checks.number("sigma0", sigma0, low=0, high=1, low_open=True, error=TuningError)
    lam = default_popsize(space.size) if popsize is None else popsize
    return _checks.integer("popsize", lam, low=2, error=TuningError)


def _checked_out_dir(out_dir: str | Path | None, *, resume: bool) -> Path | None:
    """The output directory; a resume needs one."""
    out = None if out_dir is None else Path(out_dir)
    if resume and out is None:
        raise TuningError("resume: needs out_dir, the directory of the run to continue")
    return out


def _run_settings(
    space: ParameterSpace,
    objective: Objective,
    selection: Objective | None,
    *,
    seed: int,
    popsize: int,
    sigma0: float,
) -> dict[str, Any]:
    """What a resume must match: the options, the space and the objectives' settings."""
    settings: dict[str, Any] = {
        "seed": seed,
        "popsize": popsize,
        "sigma0": sigma0,
        "space": space_settings(space),
        "objective": objective.settings(),
    }
    if selection is not None:
        settings["selection"] = selection.settings()
    return settings


def _drive(
    run: TuningRun, budget: int, on_generation: Callable[[GenerationRecord], None] | None
) -> str:
    """Step ``run`` until the budget, convergence or Ctrl-C; the stop reason."""
    try:
        while run.generation < budget:
            stop = run.converged()
            if stop:
                return "converged: " + stop
            record = run.step()
            run.checkpoint()
            if on_generation is not None:
                on_generation(record)
    except KeyboardInterrupt:
        # the state of the last complete generation is what we return (and
        # what the checkpoint holds); a half-done generation is dropped
        run.rollback()
        return "interrupted"
    return "budget"


@dataclass(frozen=True, slots=True)
class _RunParts:
    """What a run works with and never changes."""

    space: ParameterSpace
    objective: Objective
    selection: Objective | None
    executor: MapExecutor
    settings: dict[str, Any]
    out: Path | None
    started_s: float  # time.perf_counter() when this session started


class TuningRun:
    """A CMA-ES run in progress: the strategy, the best candidates so far, the history.

    :func:`tune` drives it: :meth:`start` (the base system is generation 0)
    or :meth:`resume` (from the checkpoint in the output directory), then
    :meth:`step` and :meth:`checkpoint` once a generation until the budget
    is spent or :meth:`converged` says so, then :meth:`result`.

    Parameters
    ----------
    parts
        The space, objectives, executor, settings and output directory.
    es
        The ``cma.CMAEvolutionStrategy``.
    rng
        The private NumPy state ``cma`` runs with.
    state
        The run's numbers: generation, evaluations, history, best and
        selected candidates, the base's cost and the time spent before this
        session (a :class:`~pipetrack.tuning.checkpoint.Checkpoint`; its
        ``es`` and ``rng_state`` are not read).
    """

    def __init__(
        self, parts: _RunParts, *, es: Any, rng: _PrivateRandom, state: Checkpoint
    ) -> None:
        self._parts = parts
        self.es = es
        self._rng = rng
        self.initial_cost = state.initial_cost
        self._elapsed_before_s = state.elapsed_s
        self._saved = state
        self.rollback()

    @classmethod
    def start(cls, parts: _RunParts, *, seed: int, popsize: int, sigma0: float) -> TuningRun:
        """A new run at the base system, which is scored as generation 0 (not yet checkpointed)."""
        rng = _PrivateRandom(np.random.RandomState(seed).get_state())
        es = _new_strategy(parts.space.x0, rng, seed=seed, popsize=popsize, sigma0=sigma0)
        base = parts.space.base
        initial_cost = float(parts.objective.evaluate([base], parts.executor)[0])
        _check_cost(initial_cost, "the base system")
        x0 = parts.space.x0
        selected, sel_cost = None, None
        if parts.selection is not None:
            sel_cost = _selection_cost(parts.selection, base, parts.executor)
            selected = (tuple(float(v) for v in x0), sel_cost, initial_cost, 0)
        now = time.perf_counter() - parts.started_s
        record = GenerationRecord(
            0, initial_cost, initial_cost, initial_cost, sigma0, 1, now, now, sel_cost, sel_cost
        )
        state = _state(
            parts.settings, 0, 1, es, rng, [record], x0, initial_cost, initial_cost, 0.0, selected
        )
        return cls(parts, es=es, rng=rng, state=state)

    @classmethod
    def resume(cls, parts: _RunParts) -> TuningRun:
        """The run checkpointed in ``parts.out``.

        Raises
        ------
        TuningError
            No checkpoint, or one written with other settings.
        """
        assert parts.out is not None
        state = load_checkpoint(parts.out)
        changed = _settings_diff(state.settings, parts.settings)
        if changed:
            raise TuningError(
                f"{parts.out}: cannot resume: the checkpoint was written with other settings "
                f"({', '.join(changed)} differ); use the same options, or another --out"
            )
        return cls(parts, es=state.es, rng=_PrivateRandom(state.rng_state), state=state)

    def rollback(self) -> None:
        """Back to the last checkpointed generation (a half-done one is dropped)."""
        state = self._saved
        self.history = list(state.history)
        self.best_z = np.asarray(state.best_z, dtype=np.float64)
        self.best_cost = state.best_cost
        self.generation = state.generation
        self.evaluations = state.evaluations
        self.selected = state.selected

    def converged(self) -> str | None:
        """CMA-ES's stop criteria that hold, comma-separated, or None."""
        with self._rng.active():
            stop = self.es.stop()
        return ", ".join(sorted(str(k) for k in stop)) if stop else None

    def step(self) -> GenerationRecord:
        """One generation: ask, decode, score, tell; the best and selected candidates updated."""
        space, ex = self._parts.space, self._parts.executor
        t0 = time.perf_counter()
        with self._rng.active():
            asked = self.es.ask()
        # tell() gets the very arrays ask() returned: cma finds each one's
        # genotype by hashing its bytes (a copy or a list would not match)
        candidates = [np.array(c, dtype=np.float64) for c in asked]
        costs = [float(c) for c in _candidate_costs(self._parts.objective, space, candidates, ex)]
        for c in costs:
            _check_cost(c, "a candidate")
        with self._rng.active():
            self.es.tell(asked, costs)
        self.generation += 1
        self.evaluations += len(candidates)
        i_best = int(np.argmin(costs))
        if costs[i_best] < self.best_cost:
            self.best_cost, self.best_z = costs[i_best], candidates[i_best]
        sel_cost = None
        if self._parts.selection is not None:
            best = space.decode(candidates[i_best])
            sel_cost = _selection_cost(self._parts.selection, best, ex)
            if self.selected is None or sel_cost < self.selected[1]:
                z_sel = tuple(float(v) for v in candidates[i_best])
                self.selected = (z_sel, sel_cost, costs[i_best], self.generation)
        now = time.perf_counter()
        record = GenerationRecord(
            generation=self.generation,
            best_cost=costs[i_best],
            median_cost=float(np.median(costs)),
            best_so_far=self.best_cost,
            sigma=float(self.es.sigma),
            evaluations=self.evaluations,
            elapsed_s=self._elapsed_before_s + (now - self._parts.started_s),
            generation_s=now - t0,
            selection_cost=sel_cost,
            selected_so_far=None if self.selected is None else self.selected[1],
        )
        self.history.append(record)
        return record

    @property
    def result_z(self) -> FloatArray:
        """The result's coordinates: the selected candidate's, else the best's."""
        if self.selected is None:
            return self.best_z
        return np.asarray(self.selected[0], dtype=np.float64)

    def checkpoint(self) -> Checkpoint:
        """Write ``best.fis`` and the checkpoint (with an output directory); the state kept.

        Returns
        -------
        Checkpoint
            What :meth:`rollback` returns to.
        """
        parts = self._parts
        state = _state(
            parts.settings,
            self.generation,
            self.evaluations,
            self.es,
            self._rng,
            self.history,
            self.best_z,
            self.best_cost,
            self.initial_cost,
            self.history[-1].elapsed_s,
            self.selected,
        )
        if parts.out is not None:
            # best.fis first: a checkpoint never points at a best system not on disk
            text = dumps(parts.space.decode(self.result_z), format="fis")
            atomic_write_text(parts.out / BEST_FIS_NAME, text)
            save_checkpoint(parts.out, state)
        self._saved = state
        return state

    def result(self, stop_reason: str) -> TuningResult:
        """The outcome so far, stopped for ``stop_reason``."""
        z_out, sel = self.result_z, self.selected
        return TuningResult(
            system=self._parts.space.decode(z_out),
            z=tuple(float(v) for v in z_out),
            cost=self.best_cost if sel is None else sel[2],
            initial_cost=self.initial_cost,
            generations=self.generation,
            evaluations=self.evaluations,
            history=tuple(self.history),
            stop_reason=stop_reason,
            settings=self._parts.settings,
            elapsed_s=self._elapsed_before_s + (time.perf_counter() - self._parts.started_s),
            out_dir=self._parts.out,
            selection_cost=None if sel is None else sel[1],
            selected_generation=None if sel is None else sel[3],
            best_cost=self.best_cost,
        )


def import_cma() -> None:
    """Import ``cma`` (about 1.5 s: it loads scipy.stats and matplotlib.pyplot when installed).

    The tuner imports it when its first run starts; a session calls this
    while the workers record the expert (:class:`~pipetrack.tuning.executor.WhileMapping`),
    so that the import costs no wall time of its own.
    """
    import cma  # noqa: F401


def _new_strategy(
    x0: FloatArray, rng: _PrivateRandom, *, seed: int, popsize: int, sigma0: float
) -> Any:
    """A ``cma.CMAEvolutionStrategy`` at ``x0`` in the unit cube, with its own sampler."""
    import cma

    # CMA-ES samples from its own generator, which lives inside the
    # strategy object, so a pickled strategy carries its exact state
    sampler = np.random.RandomState(seed + 1)
    with rng.active():
        return cma.CMAEvolutionStrategy(
            x0.tolist(),
            sigma0,
            {
                "bounds": [0.0, 1.0],
                "popsize": popsize,
                "randn": sampler.randn,
                "seed": float("nan"),  # seeded above, not by cma
                "verbose": -9,
                "verb_log": 0,
                "verb_disp": 0,
                "maxiter": 10**9,
                "tolflatfitness": 10**9,
            },
        )


def _candidate_costs(
    objective: Objective, space: ParameterSpace, points: list[FloatArray], ex: MapExecutor
) -> list[float]:
    """The objective's cost of each point's system (decoded by the objective if it can)."""
    if isinstance(objective, PointObjective):
        return objective.evaluate_points(space, points, ex)
    return objective.evaluate([space.decode(z) for z in points], ex)


def _selection_cost(selection: Objective, system: FuzzySystem, ex: MapExecutor) -> float:
    cost = float(selection.evaluate([system], ex)[0])
    _check_cost(cost, "a candidate on the selection objective")
    return cost


def _check_cost(cost: float, what: str) -> None:
    if not math.isfinite(cost):
        _checks.fail("objective", f"a finite cost for {what}", cost, error=TuningError)


def _state(
    settings: dict[str, Any],
    generation: int,
    evaluations: int,
    es: Any,
    rng: _PrivateRandom,
    history: list[GenerationRecord],
    best_z: FloatArray,
    best_cost: float,
    initial_cost: float,
    elapsed_s: float,
    selected: tuple[tuple[float, ...], float, float, int] | None,
) -> Checkpoint:
    return Checkpoint(
        version=CHECKPOINT_VERSION,
        settings=settings,
        generation=generation,
        evaluations=evaluations,
        es=es,
        rng_state=rng.state,
        history=tuple(history),
        best_z=tuple(float(v) for v in best_z),
        best_cost=best_cost,
        initial_cost=initial_cost,
        elapsed_s=elapsed_s,
        selected=selected,
    )
