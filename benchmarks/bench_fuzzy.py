"""Benchmark of pipetrack's fuzzy engine against scikit-fuzzy, in the same run.

The system is shaped like the paper's (``pipetrack.fuzzy.examples.paper_shaped``:
6 inputs x 3 Gaussian / pi-shaped terms on [0.1, 1], one output on [0, 180]
with 3 terms, 13 rules, min / max / centroid). One core: the BLAS and OpenMP
thread counts are set to 1 before NumPy loads.

Targets (issue 3, point 8):

* single-sample ``evaluate(x)`` >= 250 x scikit-fuzzy (issue 3's 50,000 per
  second was that ratio on the machine of then: judged as the ratio to the
  peer measured in the same run, the rate printed beside it);
* batch ``evaluate(X)`` >= 1,000,000 samples per second;
* memory bounded: the batch path streams in chunks, so the peak memory beyond
  the input and output arrays does not grow with n.

Target (issue 22): reading a 1,000-rule file (3 inputs x 10 terms, every
combination a rule, one output with 10 terms) takes < 50 ms, in each of
``.fis``, FCL and ``.fll``.

scikit-fuzzy's ``ControlSystemSimulation`` is used when it can be imported
(it needs networkx); otherwise the same Mamdani pipeline written with
scikit-fuzzy's primitives (``interp_membership``, ``fmin``/``fmax``,
``defuzz``), which is faster than the control API, so the ratios are then
conservative.

Run: ``.venv/bin/python benchmarks/bench_fuzzy.py``; like every bench script
it exits 1 when a target is missed (``--lenient``: always 0).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from _targets import judge  # noqa: E402
from pipetrack.fuzzy import FuzzySystem  # noqa: E402
from pipetrack.fuzzy.examples import paper_shaped  # noqa: E402

SINGLE_TARGET = 50_000.0
BATCH_TARGET = 1_000_000.0
RATIO_TARGET = 250.0
READ_TARGET_MS = 50.0


def _thousand_rules() -> FuzzySystem:
    """3 inputs x 10 triangles, every combination a rule (1,000), one output of 10 terms."""
    from pipetrack.fuzzy import Rule, Term, Variable

    def var(name: str, lo: float, hi: float) -> Variable:
        step = (hi - lo) / 9
        terms = tuple(
            Term(f"t{k}", "trimf", (lo + (k - 1) * step, lo + k * step, lo + (k + 1) * step))
            for k in range(10)
        )
        return Variable(name, (lo, hi), terms)

    inputs = tuple(var(f"x{i}", 0.0, 1.0) for i in range(3))
    out = var("y", 0.0, 100.0)
    rules = tuple(
        Rule((a, b, c), ((a + b + c) % 10 + 1,))
        for a in range(1, 11)
        for b in range(1, 11)
        for c in range(1, 11)
    )
    return FuzzySystem("thousand", inputs, (out,), rules)


def _read_times_ms() -> dict[str, tuple[float, float]]:
    """Median (wall, CPU) milliseconds of ``loads`` for the 1,000-rule system, per format."""
    from pipetrack.fuzzy import dumps, loads

    system = _thousand_rules()
    out = {}
    for fmt in ("fis", "fcl", "fll"):
        text = dumps(system, format=fmt)  # type: ignore[arg-type]
        walls, cpus = [], []
        for _ in range(7):
            t0, c0 = time.perf_counter(), time.process_time()
            loads(text, format=fmt)  # type: ignore[arg-type]
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        out[fmt] = (statistics.median(walls) * 1e3, statistics.median(cpus) * 1e3)
    return out


_CPU: dict[str, float] = {}


def _median_rate(
    fn: Callable[[], Any], count: int, repeats: int, *, label: str = ""
) -> tuple[float, float]:
    """(median wall seconds per repeat, items per second at the median).

    The median CPU time of the same repeats is kept in ``_CPU[label]``: on a
    machine shared with other jobs it shows what the wall clock lost to them.
    """
    times = []
    cpu = []
    for _ in range(repeats):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    med = statistics.median(times)
    if label:
        _CPU[label] = count / statistics.median(cpu)
    return med, count / med


class _SkfuzzyPrimitives:
    """The Mamdani pipeline in scikit-fuzzy primitives (its low-level tutorial style)."""

    def __init__(self, system: FuzzySystem, skfuzzy: Any) -> None:
        self.fz = skfuzzy
        self.system = system
        self.universes = []
        self.sampled = []
        for v in system.inputs:
            u = np.linspace(*v.range, 101)
            self.universes.append(u)
            self.sampled.append([self._mf(t, u) for t in v.terms])
        out = system.outputs[0]
        self.y = np.linspace(*out.range, 1001)
        self.shapes = [self._mf(t, self.y) for t in out.terms]

    def _mf(self, t: Any, u: np.ndarray) -> np.ndarray:
        p = t.params
        if t.mf == "gaussmf":
            return self.fz.gaussmf(u, p[1], p[0])  # type: ignore[no-any-return]
        if t.mf == "pimf":
            return self.fz.pimf(u, *p)  # type: ignore[no-any-return]
        raise ValueError(t.mf)

    def __call__(self, x: np.ndarray) -> float:
        fz = self.fz
        mu = [
            [float(fz.interp_membership(u, m, xi)) for m in ms]
            for u, ms, xi in zip(self.universes, self.sampled, x, strict=True)
        ]
        agg = np.zeros_like(self.y)
        for rule in self.system.rules:
            vals = [mu[i][a - 1] for i, a in enumerate(rule.antecedent) if a]
            w = np.fmin.reduce(vals) * rule.weight
            agg = np.fmax(agg, np.fmin(w, self.shapes[rule.consequent[0] - 1]))
        return float(fz.defuzz(self.y, agg, "centroid"))


def _skfuzzy_runner(system: FuzzySystem) -> tuple[str, Callable[[np.ndarray], float]] | None:
    try:
        import skfuzzy
    except ImportError:
        return None
    try:
        from skfuzzy import control as ctrl
    except ImportError as exc:
        runner = _SkfuzzyPrimitives(system, skfuzzy)
        return (f"scikit-fuzzy {skfuzzy.__version__} primitives (control API: {exc})", runner)
    ants = []
    for v in system.inputs:
        a = ctrl.Antecedent(np.linspace(*v.range, 101), v.name)
        for t in v.terms:
            a[t.name] = _sample(skfuzzy, t, a.universe)
        ants.append(a)
    out = system.outputs[0]
    con = ctrl.Consequent(np.linspace(*out.range, 1001), out.name)
    for t in out.terms:
        con[t.name] = _sample(skfuzzy, t, con.universe)
    rules = []
    for rule in system.rules:
        expr = None
        for v, a, idx in zip(system.inputs, ants, rule.antecedent, strict=True):
            if idx:
                term = a[v.terms[idx - 1].name]
                expr = term if expr is None else expr & term
        cterm = con[out.terms[rule.consequent[0] - 1].name]
        rules.append(ctrl.Rule(expr, cterm % rule.weight))
    # cache=False: the timing loop repeats its samples, and a cached answer
    # would time a dictionary lookup instead of an inference.
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)
    names = system.input_names

    def run(x: np.ndarray) -> float:
        for n, v in zip(names, x, strict=True):
            sim.input[n] = float(v)
        sim.compute()
        return float(sim.output[out.name])

    return (f"scikit-fuzzy {skfuzzy.__version__} ControlSystemSimulation", run)


def _sample(skfuzzy: Any, t: Any, u: np.ndarray) -> np.ndarray:
    p = t.params
    if t.mf == "gaussmf":
        return skfuzzy.gaussmf(u, p[1], p[0])  # type: ignore[no-any-return]
    return skfuzzy.pimf(u, *p)  # type: ignore[no-any-return]


def main(argv: list[str]) -> int:
    strict = "--lenient" not in argv
    system = paper_shaped()
    rng = np.random.default_rng(12345)
    singles = [rng.uniform(0.1, 1.0, 6) for _ in range(2000)]
    system.evaluate(singles[0])  # compile, build tables
    system.evaluate(np.vstack(singles[:10]))

    def run_singles() -> None:
        for x in singles:
            system.evaluate(x)

    single_med, single_rate = _median_rate(run_singles, len(singles), 9, label="single")

    n = 1_000_000
    X = rng.uniform(0.1, 1.0, size=(n, 6))
    batch_med, batch_rate = _median_rate(lambda: system.evaluate(X), n, 5, label="batch")

    def peak_extra(rows: int) -> float:
        Xs = X[:rows]
        tracemalloc.start()
        out = system.evaluate(Xs)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return (peak - out.nbytes) / 2**20

    mem_small, mem_big = peak_extra(100_000), peak_extra(n)

    # tuning-style use: a modified copy, then one evaluation
    t0 = time.perf_counter()
    for k in range(200):
        system.with_term_params("x5", "Left", (0.15, 0.1 + 1e-4 * k)).evaluate(singles[k])
    derive_in_ms = (time.perf_counter() - t0) / 200 * 1e3
    t0 = time.perf_counter()
    for k in range(20):
        system.with_term_params("y1", "TurnLeft", (25.0, 30.0 + 0.1 * k)).evaluate(singles[k])
    derive_out_ms = (time.perf_counter() - t0) / 20 * 1e3

    read_ms = _read_times_ms()
    peer = _skfuzzy_runner(system)
    rows = [
        (
            "pipetrack single evaluate(x)",
            f"{single_med / len(singles) * 1e6:9.2f} us",
            single_rate,
        ),
        ("pipetrack batch evaluate(X), n=1e6", f"{batch_med * 1e3:9.1f} ms", batch_rate),
    ]
    peer_rate = None
    max_diff = None
    if peer is not None:
        label, run = peer
        sample = singles[:150]
        ref = []
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            ref = [run(x) for x in sample]
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        peer_rate = len(sample) / med
        ours = system.evaluate(np.vstack(sample))[:, 0]
        max_diff = float(np.max(np.abs(ours - np.array(ref))))
        rows.append((label + " (per sample)", f"{med / len(sample) * 1e6:9.1f} us", peer_rate))

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"system: {system.name} (6 inputs x 3 terms, 13 rules, output [0, 180]); one thread; "
        f"load average {load:.1f} on {os.cpu_count()} CPUs"
    )
    print(f"{'measurement':58s} {'median':>14s} {'per second':>14s}")
    for name, med_text, rate in rows:
        print(f"{name:58s} {med_text:>14s} {rate:14,.0f}")
    print(
        f"per second of CPU time (what other jobs did not take): single "
        f"{_CPU['single']:,.0f}, batch {_CPU['batch']:,.0f}"
    )
    print(f"peak memory beyond the output: n=1e5 {mem_small:.1f} MiB, n=1e6 {mem_big:.1f} MiB")
    print(
        f"modified copy + first evaluation: input term {derive_in_ms:.2f} ms, "
        f"output term {derive_out_ms:.2f} ms (tables rebuilt)"
    )
    print(
        "read a 1,000-rule file (wall / CPU): "
        + ", ".join(f".{fmt} {w:.1f} / {c:.1f} ms" for fmt, (w, c) in read_ms.items())
    )
    checks = [
        judge(
            "1,000-rule file read (.fis, FCL, .fll; worst wall ms)",
            max(w for w, _ in read_ms.values()),
            READ_TARGET_MS,
            0.2,
        ),
        judge("batch samples per second", batch_rate, BATCH_TARGET, 0.15, at_least=True),
        judge("memory: peak at 1e6 - 2 x peak at 1e5 (MiB)", mem_big - 2 * mem_small, 16, 0.0),
    ]
    info = (
        f"single evaluations per second {single_rate:,.0f}: issue 3's {SINGLE_TARGET:,.0f} was "
        f"its estimate of {RATIO_TARGET:.0f} x scikit-fuzzy on the machine of then; judged "
        "as that ratio, measured in this run (issue 24)"
    )
    notes = []
    if peer is not None and peer_rate is not None and max_diff is not None:
        print(
            f"ratio to scikit-fuzzy: single {single_rate / peer_rate:,.0f}x, "
            f"batch {batch_rate / peer_rate:,.0f}x; max |difference| {max_diff:.2e} of 180 "
            "(scikit-fuzzy samples each input on 101 points)"
        )
        if "ControlSystemSimulation" in peer[0]:
            checks.append(
                judge(
                    "single, x scikit-fuzzy ControlSystemSimulation",
                    single_rate / peer_rate,
                    RATIO_TARGET,
                    0.15,
                    at_least=True,
                )
            )
        else:
            notes.append(
                f"single >= {RATIO_TARGET:.0f} x ControlSystemSimulation: not measurable here "
                "(importing it needs networkx); the primitives measured instead are faster "
                f"than it, so {single_rate / peer_rate:,.0f}x is a lower bound"
            )
    else:
        notes.append("scikit-fuzzy not importable: no ratio")
    ok = True
    for text, passed in checks:
        print(f"  {text}")
        ok &= passed
    print(f"  [info] {info}")
    for text in notes:
        print(f"  [n/a ] {text}")
    return 1 if strict and not ok else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
