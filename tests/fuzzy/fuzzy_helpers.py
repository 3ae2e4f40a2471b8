"""Reference implementations and generators for the fuzzy-engine tests.

The reference evaluates a system the slow, obvious way: loops over rules,
memberships from :meth:`Term.evaluate`, and the defuzzified value from
``scipy.integrate.quad`` on the exact aggregated set (no grid). The engine
is compared against it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise

import numpy as np
from scipy import integrate, optimize

from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable, membership


def _mu(term: Term):
    """Scalar membership of a term (the pure-Python twin, tested against the vector form)."""
    fn = membership.SCALAR[term.mf]
    p = term.params
    return lambda v: fn(v, *p)


def reference_firing(system: FuzzySystem, x: Sequence[float]) -> np.ndarray:
    """Firing strength of every rule (times its weight), by loops."""
    out = []
    for rule in system.rules:
        vals = []
        for var, a, v in zip(system.inputs, rule.antecedent, x, strict=True):
            if a == 0:
                continue
            lo, hi = var.range
            v = min(max(v, lo), hi)
            mu = float(var.terms[abs(a) - 1].evaluate(v))
            vals.append(1.0 - mu if a < 0 else mu)
        if rule.connective == "and":
            f = min(vals) if system.and_method == "min" else math.prod(vals)
        elif system.or_method == "max":
            f = max(vals)
        else:
            f = 0.0
            for v in vals:
                f = f + v - f * v
        out.append(f * rule.weight)
    return np.array(out)


class ReferenceSet:
    """The exact aggregated output set of one output, as a scalar function."""

    def __init__(self, system: FuzzySystem, firing: np.ndarray, o: int) -> None:
        out = system.outputs[o]
        self.imp = system.imp_method
        self.agg = system.agg_method
        self.parts = []
        for r, rule in enumerate(system.rules):
            c = rule.consequent[o]
            if c:
                self.parts.append((float(firing[r]), _mu(out.terms[abs(c) - 1]), c < 0))

    def shape(self, i: int, y: float) -> float:
        _, g, neg = self.parts[i]
        v = g(y)
        return 1.0 - v if neg else v

    def part(self, i: int, y: float) -> float:
        w = self.parts[i][0]
        v = self.shape(i, y)
        return min(w, v) if self.imp == "min" else w * v

    def __call__(self, y: float) -> float:
        vals = [self.part(i, y) for i in range(len(self.parts))]
        if not vals:
            return 0.0
        if self.agg == "max":
            return max(vals)
        if self.agg == "sum":
            return sum(vals)
        acc = 0.0
        for v in vals:
            acc = acc + v - acc * v
        return acc

    def kinks(self, lo: float, hi: float) -> list[float]:
        """Where the set may kink: a shape meets its clip level, two parts cross."""
        y = np.linspace(lo, hi, 4001)
        n = len(self.parts)
        S = np.array([[self.shape(i, v) for v in y] for i in range(n)])
        W = np.array([w for w, _, _ in self.parts])[:, None]
        P = np.minimum(W, S) if self.imp == "min" else W * S
        pts: list[float] = []

        def roots(vals: np.ndarray, f) -> None:
            idx = np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)
            pts.extend(optimize.brentq(f, y[k], y[k + 1], xtol=1e-14) for k in idx)

        for i in range(n):
            roots(S[i] - W[i], lambda v, i=i: self.shape(i, v) - self.parts[i][0])
            for j in range(i + 1, n):
                roots(P[i] - P[j], lambda v, i=i, j=j: self.part(i, v) - self.part(j, v))
        return pts


def _points(system: FuzzySystem, o: int) -> list[float]:
    out = system.outputs[o]
    pts: set[float] = set()
    for t in out.terms:
        bp, _ = membership.breakpoints(t.mf, t.params)
        pts.update(bp)
    return list(pts)


def reference_centroid(system: FuzzySystem, x: Sequence[float], o: int = 0) -> float:
    """Centroid of the exact aggregated set by adaptive quadrature (NaN if empty).

    The range is split at the terms' breakpoints and at every kink of the set
    (clip levels, crossings), so each piece is smooth and ``quad`` converges.
    """
    firing = reference_firing(system, x)
    mu = ReferenceSet(system, firing, o)
    lo, hi = system.outputs[o].range
    edges = sorted({lo, hi, *(p for p in _points(system, o) + mu.kinks(lo, hi) if lo < p < hi)})
    area = 0.0
    moment = 0.0
    for a, b in pairwise(edges):
        area += integrate.quad(mu, a, b, epsabs=1e-14, epsrel=1e-10, limit=100)[0]
        moment += integrate.quad(lambda y: y * mu(y), a, b, epsabs=1e-14, epsrel=1e-10, limit=100)[
            0
        ]
    return moment / area if area > 0 else math.nan


def random_mamdani(
    rng: np.random.Generator,
    *,
    n_inputs: int = 3,
    n_terms: int = 3,
    n_out_terms: int = 3,
    n_rules: int = 6,
    input_mfs: Sequence[str] = ("gaussmf", "gbellmf"),
    output_mfs: Sequence[str] = ("gaussmf", "trimf", "trapmf", "pimf", "gbellmf"),
    negate: bool = False,
    or_rules: bool = True,
    **options: object,
) -> FuzzySystem:
    """A random but valid Mamdani system on [0, 1] inputs and a [0, 100] output."""

    def term(name: str, mf: str, lo: float, hi: float) -> Term:
        w = hi - lo
        c = rng.uniform(lo, hi)
        if mf == "gaussmf":
            return Term(name, mf, (rng.uniform(0.08, 0.3) * w, c))
        if mf == "gbellmf":
            return Term(name, mf, (rng.uniform(0.1, 0.3) * w, rng.uniform(1.0, 3.0), c))
        if mf == "trimf":
            a, b, d = np.sort(rng.uniform(lo - 0.2 * w, hi + 0.2 * w, 3))
            return Term(name, mf, (a, b, d))
        if mf in ("trapmf", "pimf"):
            a, b, c2, d = np.sort(rng.uniform(lo - 0.2 * w, hi + 0.2 * w, 4))
            return Term(name, mf, (a, b, c2, d))
        if mf == "sigmf":
            return Term(name, mf, (rng.choice([-1, 1]) * rng.uniform(5, 30) / w, c))
        if mf == "pwlmf":
            xs = np.sort(rng.uniform(lo, hi, 4))
            ys = rng.uniform(0, 1, 4)
            return Term(name, mf, tuple(v for pair in zip(xs, ys, strict=True) for v in pair))
        raise ValueError(mf)

    inputs = tuple(
        Variable(
            f"in{i}",
            (0.0, 1.0),
            tuple(term(f"t{j}", str(rng.choice(input_mfs)), 0.0, 1.0) for j in range(n_terms)),
        )
        for i in range(n_inputs)
    )
    output = Variable(
        "out",
        (0.0, 100.0),
        tuple(term(f"o{j}", str(rng.choice(output_mfs)), 0.0, 100.0) for j in range(n_out_terms)),
    )
    rules = []
    for _ in range(n_rules):
        ante = [0] * n_inputs
        used = rng.choice(n_inputs, size=rng.integers(1, n_inputs + 1), replace=False)
        for i in used:
            t = int(rng.integers(1, n_terms + 1))
            ante[i] = -t if negate and rng.random() < 0.3 else t
        cons = int(rng.integers(1, n_out_terms + 1))
        if negate and rng.random() < 0.2:
            cons = -cons
        conn = "or" if or_rules and rng.random() < 0.3 else "and"
        rules.append(Rule(tuple(ante), (cons,), float(rng.uniform(0.3, 1.0)), conn))  # type: ignore[arg-type]
    return FuzzySystem("random", inputs, (output,), tuple(rules), **options)  # type: ignore[arg-type]
