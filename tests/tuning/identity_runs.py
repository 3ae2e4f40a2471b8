"""Small seeded tuning runs whose every number is compared bit for bit (issue 24).

``python tests/tuning/identity_runs.py OUT.json`` writes :func:`summary` of
each run of :data:`RUNS`; ``tests/tuning/data/identity_reference.json`` was
written so by the code at commit 22a11a0 (before issue 24's speed-ups: the
expert's fit on the executor, the planner's early exit, the layout without a
reference cycle, one BLAS thread per worker), with ``--workers 1``. Those
changes must not move a single bit of what a run produces.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

#: name -> SessionOptions keywords (besides the shared ones of :func:`summary`)
RUNS: dict[str, dict[str, Any]] = {
    # recording the expert (plan_steps), its fit (600 -> 12 generations), the closed loop
    "expert": {"init": "expert", "init_budget": 12, "budget": 2},
    # the closed loop from the base with the default "plan" guidance (plan_steps)
    "base": {"init": "base", "budget": 2, "sigma0": 0.2},
}


def _hex(values: Any) -> list[str]:
    return [float(v).hex() for v in values]


def summary(name: str, out_dir: Path, *, workers: int) -> dict[str, Any]:
    """Run ``RUNS[name]`` into ``out_dir`` and return every number it produced, exactly."""
    from pipetrack.fuzzy import dumps
    from pipetrack.tuning.session import SessionOptions, run_session

    fit: list[list[str]] = []
    loop: list[list[str]] = []
    options = SessionOptions(
        suite="tiny",
        workers=workers,
        popsize=4,
        seed=3,
        out_dir=out_dir,
        validate=False,
        **RUNS[name],
    )
    outcome = run_session(
        options,
        on_generation=lambda r: loop.append(_hex([r.best_cost, r.median_cost, r.sigma])),
        on_fit_generation=lambda r: fit.append(_hex([r.best_cost, r.median_cost, r.sigma])),
    )
    result = outcome.result
    files = {
        f: (out_dir / f).read_text(encoding="utf-8")
        for f in ("init.fis", "expert.csv")
        if (out_dir / f).is_file()
    }
    return {
        "z": _hex(result.z),
        "cost": float(result.cost).hex(),
        "initial_cost": float(result.initial_cost).hex(),
        "fit_generations": fit,
        "generations": loop,
        "system": dumps(result.system, format="fis"),
        "files": files,
    }


if __name__ == "__main__":  # pragma: no cover - writes the reference
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        ref = {n: summary(n, Path(tmp) / n, workers=1) for n in RUNS}
    Path(sys.argv[1]).write_text(json.dumps(ref, indent=1, sort_keys=True) + "\n")
