"""Perception methods in the closed loop, on development suites (never ``holdout``).

Flies the shipped ``paper_tuned.fis`` on each named suite with every
scenario's perception method set (``[perception.options] method``), and
prints the suite figures per method: how the default method was chosen
(docs/vision.md, *The default method*). Not part of ``make bench`` (about 4
minutes on 2 cores for the defaults).

Usage::

    python benchmarks/methods_closed_loop.py [--methods threshold,hybrid,lines]
        [--suites paper,train-select] [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

from pipetrack.steering.fis import load_steering_fis
from pipetrack.tuning.cost import evaluate_suite
from pipetrack.tuning.executor import process_pool
from pipetrack.tuning.report import suite_figures
from pipetrack.tuning.suites import named_suite

#: Suites a method may be chosen on: development data only.
DEVELOPMENT_SUITES = ("paper", "small", "train", "train-select", "builtin")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="threshold,hybrid,lines")
    parser.add_argument("--suites", default="paper,train-select")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    suites = args.suites.split(",")
    for name in suites:
        if name not in DEVELOPMENT_SUITES:
            print(f"--suites: {name!r} is not a development suite {DEVELOPMENT_SUITES}")
            return 2
    fis = load_steering_fis("paper_tuned")
    with process_pool(args.workers) as pool:
        for name in suites:
            base = named_suite(name)
            for method in args.methods.split(","):
                scenarios = tuple(
                    s.updated({"perception": {"options": {"method": method}}})
                    for s in base.scenarios
                )
                suite = dataclasses.replace(base, scenarios=scenarios)
                start = time.perf_counter()
                scores = evaluate_suite([fis], suite, pool)[0]
                f = suite_figures(scores, suite=name, system=method)
                worst = max(s.max_abs_drift_cm for s in scores)
                print(
                    f"{name:14s} {method:10s} within {f.within_tolerance_pct:5.1f} %  "
                    f"steps {f.steps_within_pct:5.1f} %  mean worst error "
                    f"{f.mean_max_error_cm:6.2f} cm  worst drift {worst:6.2f} cm  "
                    f"lost {f.lost_events}  ({time.perf_counter() - start:.0f} s)",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
