"""Make the pictures of docs/tuning.md (run: .venv/bin/python docs/img/make_tuning_images.py).

Writes into docs/img/:

* tuning_convergence.png: the convergence of the run that made
  ``paper_tuned.fis``, read from its report (``--report``, default
  ``pipetrack-out/tune/train/report.json``, what the documented command
  writes); without a report, a quick run on the ``small`` suite is made;
* tuning_paper_paths.png: the paper scenario flown by ``paper.fis`` and by
  ``paper_tuned.fis`` (the paper's Figs. 9 and 10).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from pipetrack.plots.mission import plot_missions
from pipetrack.plots.tuning import save_convergence
from pipetrack.sim import builtin_scenario, run_mission
from pipetrack.steering import PAPER_FIS, PAPER_TUNED_FIS
from pipetrack.tuning import SessionOptions, run_session

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def main() -> None:
    """Write the images."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--report", type=Path, default=ROOT / "pipetrack-out" / "tune" / "train" / "report.json"
    )
    args = parser.parse_args()
    if args.report.is_file():
        history = json.loads(args.report.read_text(encoding="utf-8"))["history"]
        title = "pipetrack tune --suite train (paper_tuned.fis)"
    else:
        with tempfile.TemporaryDirectory() as tmp:
            outcome = run_session(
                SessionOptions(suite="small", budget=8, out_dir=Path(tmp), validate=False)
            )
        history = [r.to_dict() for r in outcome.result.history]
        title = "pipetrack tune --suite small --budget 8"
    save_convergence(history, HERE / "tuning_convergence.png", title=title)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenario = builtin_scenario("paper")
    systems = [("paper.fis (untuned)", PAPER_FIS)]
    if PAPER_TUNED_FIS.is_file():
        systems.append(("paper_tuned.fis", PAPER_TUNED_FIS))
    results = [run_mission(scenario, fis=path) for _, path in systems]
    titles = [
        f"{name}: worst drift {r.summary['max_abs_drift_cm']:.1f} cm"
        for (name, _), r in zip(systems, results, strict=True)
    ]
    fig = plot_missions(results, titles=titles)
    fig.savefig(HERE / "tuning_paper_paths.png", dpi=110)
    plt.close(fig)
    print("wrote", HERE / "tuning_convergence.png", "and", HERE / "tuning_paper_paths.png")


if __name__ == "__main__":
    main()
