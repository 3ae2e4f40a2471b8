"""Benchmark: the tuned steering system against the untuned one, and a small tuning run.

Targets (issue 6, point 8), measured in the same run:

1. on the paper scenario (Tables 1-2) the tuned system's worst drift is at
   most 2 cm (the paper's own tuned system: 7.7 cm; untuned: 22 cm);
2. on the held-out suite ``holdout`` (200 random scenarios: straight pipes
   at up to +-45 deg, bends, S-curves, gaps, Jerlov I to 5C, 20 % dim light;
   never seen in tuning) at least 95 % of missions keep every step within
   8 cm, and the tuned system beats the untuned one on every summary figure
   (``pipetrack.tuning.report.FIGURES``; a tie where both are at the best
   possible value, e.g. 0 lost events, counts as not worse);
3. a small tuning run, ``pipetrack tune --suite small --budget 3 --init-budget 150
   --no-validate`` (a short expert warm start included), finishes in under 2
   minutes on 2 cores;
4. (issue 24) the peak resident memory of this process, over the flights
   and the small run, stays under 600 MB.

The systems are the shipped ``paper.fis`` and ``paper_tuned.fis``. The tuned
system also flies ``holdout`` with the simulator's oracle (the true pipe
position, then position and visibility, in place of perception's), which
shows how much of its misses perception causes (docs/tuning.md), and the
non-fuzzy baseline ``direct.fis`` flies it as perceived. Missions
run through a process pool on every CPU; this process, like ``pipetrack
tune``'s, runs one BLAS thread. Timings are single measurements
(a tuning run is itself thousands of missions).

Run alone with ``.venv/bin/python benchmarks/bench_tuning.py``.
"""

from __future__ import annotations

import os

# as pipetrack tune does: this process drives the pool, one BLAS thread (issue 24)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import resource
import sys
import tempfile
import time
from pathlib import Path

from pipetrack.steering import PAPER_FIS, PAPER_TUNED_FIS, load_steering_fis
from pipetrack.tuning import (
    SessionOptions,
    compare_figures,
    evaluate_suite,
    named_suite,
    process_pool,
    run_session,
    suite_figures,
)

PAPER_TUNED_WORST_CM = 7.7  # the paper's Table 2
SMALL_RUN_LIMIT_S = 120.0
SMALL_INIT_BUDGET = 150
SMALL_COMMAND = "pipetrack tune --suite small --budget 3 --init-budget 150 --no-validate"
#: Issue 24's goal for a tuning run's peak memory (it climbed to 1.6 GB while layouts and
#: systems held each other in reference cycles).
PEAK_MEMORY_LIMIT_MB = 600.0


def _peak_rss_mb() -> float:
    """Peak resident memory (MB) of this process.

    The pool's workers are the forkserver's children, not this process's, so
    ``RUSAGE_CHILDREN`` does not see them; the 1.6 GB of issue 24 was the
    tuning process itself (candidates' tables held by reference cycles).
    """
    scale = 1.0 if sys.platform == "darwin" else 1024.0  # ru_maxrss: bytes there, else kB
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale / 1e6


def main() -> int:
    """Run the benchmark; exit status 1 if a target is missed."""
    if not PAPER_TUNED_FIS.is_file():
        print(f"missing {PAPER_TUNED_FIS}: ship a tuned system first (docs/tuning.md)")
        return 1
    untuned = load_steering_fis(PAPER_FIS)
    tuned = load_steering_fis(PAPER_TUNED_FIS)
    verdicts: list[tuple[str, bool, str]] = []
    with process_pool() as pool:
        t0 = time.perf_counter()
        paper = evaluate_suite([untuned, tuned], named_suite("paper"), pool)
        holdout = named_suite("holdout")
        scores = evaluate_suite([untuned, tuned], holdout, pool)
        fly_s = time.perf_counter() - t0
        oracle = {
            mode: evaluate_suite([tuned], holdout, pool, oracle=mode)[0]
            for mode in ("positions", "full")
        }
        baseline = evaluate_suite([load_steering_fis("direct")], holdout, pool)[0]

    before_p, after_p = paper[0][0], paper[1][0]
    print("paper scenario (Tables 1-2), drift per step, cm:")
    print(f"  {'step':>4} {'pipe x':>7} {'untuned':>8} {'tuned':>7}")
    for b, a in zip(before_p.table, after_p.table, strict=True):
        print(f"  {b[0]:>4} {b[1]:>7.1f} {b[3]:>+8.1f} {a[3]:>+7.1f}")
    worst = after_p.max_abs_drift_cm
    print(
        f"  worst drift: untuned {before_p.max_abs_drift_cm:.2f} cm, tuned {worst:.2f} cm, "
        f"paper's tuned {PAPER_TUNED_WORST_CM} cm (ratio tuned/paper "
        f"{worst / PAPER_TUNED_WORST_CM:.2f})"
    )
    verdicts.append(("paper scenario worst drift <= 2 cm", worst <= 2.0, f"{worst:.2f} cm"))

    fb = suite_figures(scores[0], suite=holdout.name, system="paper.fis")
    fa = suite_figures(scores[1], suite=holdout.name, system="paper_tuned.fis")
    print(
        f"\nheld-out suite {holdout.name} ({fb.missions} missions, flown in {fly_s:.0f} s "
        "with the paper scenario):"
    )
    print(f"  {'figure':<34} {'untuned':>9} {'tuned':>9} {'tuned/untuned':>14}")
    beats = True
    for c in compare_figures(fb, fa):
        ratio = c.after / c.before if c.before else float("nan")
        print(f"  {c.label:<34} {c.before:>9.2f} {c.after:>9.2f} {ratio:>14.2f}  {c.verdict}")
        ideal = 100.0 if c.key.endswith("_pct") else 0.0
        beats &= c.verdict == "better" or (c.verdict == "equal" and c.before == ideal)
    dim = [sc.light.ambient < 0.1 for sc in holdout.scenarios]
    for label, keep in (("dim (lamp only)", True), ("not dim", False)):
        idx = [i for i, d in enumerate(dim) if d == keep]
        pct = [
            100.0 * sum(scores[k][i].within_tolerance for i in idx) / max(len(idx), 1)
            for k in (0, 1)
        ]
        print(
            f"  within tolerance, {label} ({len(idx)} missions): untuned {pct[0]:.1f} %, "
            f"tuned {pct[1]:.1f} %"
        )
    print(
        "  where the tuned system's misses come from (pipetrack.sim.oracle: the true pipe in "
        "place of perception's measurements), and the non-fuzzy baseline:"
    )
    for label, row in (
        ("tuned, as perceived", scores[1]),
        ("tuned, positions exact (oracle='positions')", oracle["positions"]),
        ("tuned, positions and visibility exact (oracle='full')", oracle["full"]),
        ("direct.fis (s = 90 (x5 + x6)), as perceived", baseline),
    ):
        pct = 100.0 * sum(s.within_tolerance for s in row) / len(row)
        print(f"    {label:<54} {pct:5.1f} % within tolerance")
    verdicts.append(
        (
            ">= 95 % of held-out missions within 8 cm",
            fa.within_tolerance_pct >= 95.0,
            f"{fa.within_tolerance_pct:.1f} % (untuned {fb.within_tolerance_pct:.1f} %)",
        )
    )
    verdicts.append(("tuned beats untuned on every figure", beats, "see table"))

    with tempfile.TemporaryDirectory() as tmp:
        options = SessionOptions(
            suite="small",
            budget=3,
            init_budget=SMALL_INIT_BUDGET,
            out_dir=Path(tmp),
            validate=False,
            command=SMALL_COMMAND,
        )
        t0 = time.perf_counter()
        outcome = run_session(options)
        small_s = time.perf_counter() - t0
    r = outcome.result
    print(
        f"\nsmall tuning run ({SMALL_COMMAND}: {len(named_suite('small'))} missions, "
        f"3 generations, {r.evaluations} candidates, a {SMALL_INIT_BUDGET}-generation expert "
        f"warm start): {small_s:.1f} s, cost "
        f"{r.initial_cost:.3g} -> {r.cost:.3g}"
    )
    verdicts.append(("small tuning run < 2 min", small_s < SMALL_RUN_LIMIT_S, f"{small_s:.1f} s"))
    own_mb = _peak_rss_mb()
    print(
        f"peak memory (resident) of this process, the flights and the small run: {own_mb:.0f} MB"
    )
    verdicts.append(
        (
            f"peak memory < {PEAK_MEMORY_LIMIT_MB:.0f} MB (issue 24)",
            own_mb < PEAK_MEMORY_LIMIT_MB,
            f"{own_mb:.0f} MB",
        )
    )

    print("\ntargets:")
    for name, ok, value in verdicts:
        print(f"  [{'PASS' if ok else 'FAIL'}] {name}: {value}")
    return 0 if all(ok for _, ok, _ in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
