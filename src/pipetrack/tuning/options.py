"""The options of a tuning session: a light module (the standard library only).

:class:`SessionOptions` is what :func:`pipetrack.tuning.session.run_session`
takes and what ``pipetrack tune``'s options are made from; importing it
loads neither NumPy nor the simulator, so ``pipetrack tune --help`` stays
quick (:mod:`pipetrack.tuning` loads its other modules on first use).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.tuning.cost import CostWeights

__all__ = ["DEFAULT_BASE", "SessionOptions", "SymmetryMode"]

#: How a parameter space uses mirror symmetry (``ParameterSpace.from_system``).
SymmetryMode = Literal["auto", "mirror", "none"]

#: The system tuning starts from unless told otherwise: the untuned, hand-written
#: ``paper.fis``, not the tuned default of the simulator and the controller (tuning
#: from an earlier result would make every re-run of a documented command start
#: from the file it is meant to re-make).
DEFAULT_BASE = "paper"


def _cost_weights() -> CostWeights:
    """The documented cost's weights (imported on use: the cost module loads NumPy)."""
    from pipetrack.tuning.cost import CostWeights

    return CostWeights()


@dataclass(frozen=True, slots=True)
class SessionOptions:
    """Options of a tuning session (the CLI's options).

    ``pipetrack tune`` makes its options from these fields: their defaults,
    and their help from the entries below (``cli/tune.py`` only says how
    each is spelled and parsed), so write each entry for both readers.

    Parameters
    ----------
    suite
        Training suite: a named suite (paper, tiny, small, train, builtin:
        :data:`~pipetrack.tuning.suites.SUITE_NAMES`) or a suite TOML file.
        With ``expert_csv``, the suite the fitted system is flown on.
    fis
        Base system to tune: a ``.fis``, ``.fcl`` or ``.fll`` file, or a
        shipped name (``"paper"``, ``"paper_tuned"``,
        :data:`~pipetrack.steering.SHIPPED_SYSTEMS`). The default,
        :data:`DEFAULT_BASE` (or ``None``), is the untuned ``paper.fis``,
        not the tuned default of simulate and analyze: tuning starts
        from the hand-written system, so a re-run makes paper_tuned.fis again.
    budget
        CMA-ES generations (a resumed run counts those already done).
    seed
        Seed of CMA-ES and of the expert (missions use their scenarios' own seeds).
    workers
        Worker processes (``None``: every CPU of this machine; 1 = no pool).
    out_dir
        Output folder (and checkpoint folder).
    resume
        Continue the run checkpointed in ``out_dir`` (the same settings required).
    expert_csv
        Fit to these demonstrations instead of flying the suite
        (docs/tuning.md gives the CSV format).
    validation
        Held-out validation suite, a name or a file (``None``: the one the
        training suite names, e.g. holdout).
    variables
        Variables to tune (``None``: every input and output).
    rule_weights
        Also tune the rule weights (the rules themselves never change).
    rule_consequents
        Also tune which output term each rule concludes (changes the rule
        structure, which tuning otherwise never does).
    symmetry
        Keep the system mirror-symmetric: ``"auto"`` (if the base is),
        ``"mirror"`` or ``"none"`` (see :mod:`~pipetrack.tuning.parameters`).
    popsize
        CMA-ES population (``None``: its default for the dimension, 4 + 3
        ln(parameters)).
    sigma0
        Initial CMA-ES step of the closed loop, in units of each parameter's
        range (small: by default the closed loop refines the expert fit; use
        ~0.2 with ``init="base"``).
    weights
        Cost weights.
    init
        Closed-loop start: ``"expert"`` first fits the base system to the
        geometric expert's demonstrations on the training suite (a cheap,
        good starting point; written as ``init.fis`` with the demonstrations
        in ``expert.csv``), ``"base"`` starts from the base system itself.
    init_budget
        Generations of the ``init="expert"`` fit (cheap: no missions).
    init_sigma0
        Initial CMA-ES step of the ``init="expert"`` fit.
    expert_noise_deg
        Degrees of perturbation of the expert's executed set points while
        recording; the labels stay clean, so the demonstrations show recoveries.
    dagger_rounds
        Rounds of DAgger after the ``init="expert"`` fit (0 = none): each
        flies the latest fit through the training suite, has the geometric
        expert label the images it saw
        (:func:`~pipetrack.tuning.dagger.record_learner`), adds them to the
        demonstrations and fits the base again; the warm start is the fit
        with the lowest training cost among the rounds' (every fit is flown
        once, so that costs nothing extra).
    huber_deg
        Threshold (deg) of the Huber loss of every fit to demonstrations
        (the expert warm start and ``expert_csv``), or ``None`` for the
        squared error (:class:`~pipetrack.tuning.fit.DemonstrationObjective`).
    selection
        Selection suite of the closed loop (early stopping: the result is the
        generation best with the lowest cost on it, see
        :mod:`~pipetrack.tuning.cmaes`): ``"auto"`` = the one the training
        suite names (train: train-select; none for the others), ``"none"``,
        a suite name or a file.
    output_margin_deg
        Widen the base's output universe by this many degrees on both sides
        before tuning (:func:`~pipetrack.tuning.parameters.widened_outputs`;
        the set point is the output clipped into [0, 180], so the centroid
        can reach the ends); 0 keeps it.
    validate
        Fly the before/after comparison on the training and validation
        suites after tuning.
    command
        The command line, recorded in the report and ``tuned.json`` (the
        ``.fis`` header records the options instead).
    """

    suite: str = "train"
    fis: str | Path | None = DEFAULT_BASE
    budget: int = 40
    seed: int = 1
    workers: int | None = None
    out_dir: Path = Path("pipetrack-out/tune")
    resume: bool = False
    expert_csv: Path | None = None
    validation: str | None = None
    variables: tuple[str, ...] | None = None
    rule_weights: bool = True
    rule_consequents: bool = False
    symmetry: SymmetryMode = "auto"
    popsize: int | None = None
    sigma0: float = 0.02
    weights: CostWeights = field(default_factory=_cost_weights)
    init: Literal["expert", "base"] = "expert"
    init_budget: int = 600
    init_sigma0: float = 0.2
    expert_noise_deg: float = 6.0
    dagger_rounds: int = 0
    huber_deg: float | None = 5.0
    selection: str = "auto"
    output_margin_deg: float = 0.0
    validate: bool = True
    command: str = ""
