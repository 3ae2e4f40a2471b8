"""Tuning fuzzy steering systems: closed-loop simulation or expert demonstrations.

The paper "trains" its fuzzy system but does not say how; pipetrack makes
it a reproducible command (``pipetrack tune``, see ``docs/tuning.md``):

* :mod:`~pipetrack.tuning.parameters`: which numbers are tuned, with
  constraints that keep every candidate a valid system (and, optionally,
  mirror-symmetric: the mirror itself is :mod:`pipetrack.fuzzy.symmetry`,
  re-exported here);
* :mod:`~pipetrack.tuning.cost`: the documented closed-loop cost over a
  suite of simulated missions;
* :mod:`~pipetrack.tuning.suites`: named training and held-out validation
  suites, and suite TOML files;
* :mod:`~pipetrack.tuning.executor`: the pluggable parallel map (a local
  process pool by default; a Dask ``client.get_executor()`` fits);
* :mod:`~pipetrack.tuning.cmaes`: the CMA-ES tuner, seeded and resumable;
* :mod:`~pipetrack.tuning.checkpoint`: a checkpoint after every generation;
* :mod:`~pipetrack.tuning.demonstrations`: the demonstrations CSV format
  and its reading and writing;
* :mod:`~pipetrack.tuning.fit`: the fit to demonstrations (the objective);
* :mod:`~pipetrack.tuning.dagger`: recording demonstrations from the
  simulated geometric expert (:mod:`pipetrack.sim.pilot`, re-exported here
  as ``GeometricExpert``), also by labelling another system's flights (DAgger);
* :mod:`~pipetrack.tuning.report`: before/after figures and the paper's tables;
* :mod:`~pipetrack.tuning.options`: the session's options (the standard
  library only: ``pipetrack tune``'s options are made from them);
* :mod:`~pipetrack.tuning.session`: the whole session the CLI runs (it
  writes files and draws nothing: :meth:`TuningResult.plot
  <pipetrack.tuning.cmaes.TuningResult.plot>`).

The names below load their modules on first use, so importing
:mod:`pipetrack.tuning.options` stays light.

>>> from pipetrack.fuzzy import load                          # doctest: +SKIP
>>> from pipetrack.tuning import ParameterSpace, SuiteObjective, named_suite, tune
>>> space = ParameterSpace.from_system(load("paper.fis"))     # doctest: +SKIP
>>> result = tune(space, SuiteObjective(named_suite("small")), budget=5)  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.fuzzy.symmetry import (
        STEERING_MIRROR,
        MirrorSymmetry,
        is_mirror_symmetric,
        mirror_system,
        symmetric_universes,
    )
    from pipetrack.sim.pilot import GeometricExpert
    from pipetrack.tuning.checkpoint import Checkpoint, load_checkpoint, save_checkpoint
    from pipetrack.tuning.cmaes import (
        GenerationRecord,
        Objective,
        TuningResult,
        default_popsize,
        tune,
    )
    from pipetrack.tuning.cost import (
        CostWeights,
        MissionScore,
        SuiteObjective,
        evaluate_suite,
        mission_cost,
        score_mission,
        suite_costs,
    )
    from pipetrack.tuning.dagger import (
        ExpertRecording,
        record_expert,
        record_learner,
        relabel_flight,
    )
    from pipetrack.tuning.demonstrations import (
        DemonstrationError,
        Demonstrations,
        load_demonstrations,
        write_demonstrations,
    )
    from pipetrack.tuning.executor import (
        MapExecutor,
        SerialExecutor,
        batched_map,
        default_workers,
        make_executor,
        process_pool,
    )
    from pipetrack.tuning.fit import DemonstrationObjective
    from pipetrack.tuning.options import SessionOptions
    from pipetrack.tuning.parameters import ParameterSpace, Slot
    from pipetrack.tuning.report import (
        SuiteFigures,
        TuningReport,
        compare_figures,
        format_paper_table,
        format_side_by_side,
        suite_figures,
        write_report,
    )
    from pipetrack.tuning.session import SessionOutcome, round_system, run_session
    from pipetrack.tuning.suites import (
        SUITE_NAMES,
        Suite,
        SuiteError,
        check_disjoint,
        load_suite,
        named_suite,
        resolve_suite,
        selection_suite_for,
        validation_suite_for,
    )

__all__ = [
    "STEERING_MIRROR",
    "SUITE_NAMES",
    "Checkpoint",
    "CostWeights",
    "DemonstrationError",
    "DemonstrationObjective",
    "Demonstrations",
    "ExpertRecording",
    "GenerationRecord",
    "GeometricExpert",
    "MapExecutor",
    "MirrorSymmetry",
    "MissionScore",
    "Objective",
    "ParameterSpace",
    "SerialExecutor",
    "SessionOptions",
    "SessionOutcome",
    "Slot",
    "Suite",
    "SuiteError",
    "SuiteFigures",
    "SuiteObjective",
    "TuningReport",
    "TuningResult",
    "batched_map",
    "check_disjoint",
    "compare_figures",
    "default_popsize",
    "default_workers",
    "evaluate_suite",
    "format_paper_table",
    "format_side_by_side",
    "is_mirror_symmetric",
    "load_checkpoint",
    "load_demonstrations",
    "load_suite",
    "make_executor",
    "mirror_system",
    "mission_cost",
    "named_suite",
    "process_pool",
    "record_expert",
    "record_learner",
    "relabel_flight",
    "resolve_suite",
    "round_system",
    "run_session",
    "save_checkpoint",
    "score_mission",
    "selection_suite_for",
    "suite_costs",
    "suite_figures",
    "symmetric_universes",
    "tune",
    "validation_suite_for",
    "write_demonstrations",
    "write_report",
]

#: public name -> the module that defines it (imported on first use)
_WHERE = {
    "MirrorSymmetry": "pipetrack.fuzzy.symmetry",
    "STEERING_MIRROR": "pipetrack.fuzzy.symmetry",
    "is_mirror_symmetric": "pipetrack.fuzzy.symmetry",
    "mirror_system": "pipetrack.fuzzy.symmetry",
    "symmetric_universes": "pipetrack.fuzzy.symmetry",
    "GeometricExpert": "pipetrack.sim.pilot",
    "Checkpoint": "pipetrack.tuning.checkpoint",
    "load_checkpoint": "pipetrack.tuning.checkpoint",
    "save_checkpoint": "pipetrack.tuning.checkpoint",
    "GenerationRecord": "pipetrack.tuning.cmaes",
    "Objective": "pipetrack.tuning.cmaes",
    "TuningResult": "pipetrack.tuning.cmaes",
    "default_popsize": "pipetrack.tuning.cmaes",
    "tune": "pipetrack.tuning.cmaes",
    "CostWeights": "pipetrack.tuning.cost",
    "MissionScore": "pipetrack.tuning.cost",
    "SuiteObjective": "pipetrack.tuning.cost",
    "evaluate_suite": "pipetrack.tuning.cost",
    "mission_cost": "pipetrack.tuning.cost",
    "score_mission": "pipetrack.tuning.cost",
    "suite_costs": "pipetrack.tuning.cost",
    "ExpertRecording": "pipetrack.tuning.dagger",
    "record_expert": "pipetrack.tuning.dagger",
    "record_learner": "pipetrack.tuning.dagger",
    "relabel_flight": "pipetrack.tuning.dagger",
    "DemonstrationError": "pipetrack.tuning.demonstrations",
    "Demonstrations": "pipetrack.tuning.demonstrations",
    "load_demonstrations": "pipetrack.tuning.demonstrations",
    "write_demonstrations": "pipetrack.tuning.demonstrations",
    "MapExecutor": "pipetrack.tuning.executor",
    "SerialExecutor": "pipetrack.tuning.executor",
    "batched_map": "pipetrack.tuning.executor",
    "default_workers": "pipetrack.tuning.executor",
    "make_executor": "pipetrack.tuning.executor",
    "process_pool": "pipetrack.tuning.executor",
    "DemonstrationObjective": "pipetrack.tuning.fit",
    "SessionOptions": "pipetrack.tuning.options",
    "ParameterSpace": "pipetrack.tuning.parameters",
    "Slot": "pipetrack.tuning.parameters",
    "SuiteFigures": "pipetrack.tuning.report",
    "TuningReport": "pipetrack.tuning.report",
    "compare_figures": "pipetrack.tuning.report",
    "format_paper_table": "pipetrack.tuning.report",
    "format_side_by_side": "pipetrack.tuning.report",
    "suite_figures": "pipetrack.tuning.report",
    "write_report": "pipetrack.tuning.report",
    "SessionOutcome": "pipetrack.tuning.session",
    "round_system": "pipetrack.tuning.session",
    "run_session": "pipetrack.tuning.session",
    "SUITE_NAMES": "pipetrack.tuning.suites",
    "Suite": "pipetrack.tuning.suites",
    "SuiteError": "pipetrack.tuning.suites",
    "check_disjoint": "pipetrack.tuning.suites",
    "load_suite": "pipetrack.tuning.suites",
    "named_suite": "pipetrack.tuning.suites",
    "resolve_suite": "pipetrack.tuning.suites",
    "selection_suite_for": "pipetrack.tuning.suites",
    "validation_suite_for": "pipetrack.tuning.suites",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
        globals()[name] = value  # once
        return value
    raise AttributeError(f"module 'pipetrack.tuning' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
