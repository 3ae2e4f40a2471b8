"""Agreement with scikit-fuzzy on randomised Mamdani systems.

scikit-fuzzy's control API (``skfuzzy.control``) needs networkx, which the
dev environment lacks, so the reference is the same Mamdani pipeline written
with scikit-fuzzy's primitives, the way its low-level tipping tutorial does
it: membership functions sampled on universes (``skfuzzy.gaussmf`` ...),
crisp inputs fuzzified with ``skfuzzy.interp_membership``, ``np.fmin`` /
``np.fmax`` for AND/OR, implication and aggregation, and
``skfuzzy.defuzz(..., "centroid")`` (exact for the piecewise-linear set
through the samples).

Tolerance. scikit-fuzzy works on samples, pipetrack on exact clip levels of
a piecewise-linear shape. With N = 2001 points on a universe of width R
(h = R / 2000):

* fuzzification by linear interpolation errs by at most h^2 max|mu''| / 8;
  for the Gaussian/bell input terms here (sigma >= 0.08 on [0, 1],
  |mu''| <= 1/sigma^2 ~ 160) that is 5e-6 in a firing strength;
* clipping between samples misses at most a sliver of width h and height
  h |g'| at each kink (two per rule), with |g'| <= 1/8 per unit of y for
  these output terms on [0, 100]: 6 rules x 2 x h^2 / 8 ~ 4e-3 in an area
  of order 10, i.e. ~4e-4 relative, ~4e-5 of the range in the centroid;
* pipetrack's own grid (1001 points) has errors of the same O(h^2) kind
  (measured against exact integrals in ``test_fuzzy_inference.py``).

The tolerance, 1e-4 of the output range, is about twice the sum of these
bounds; the largest difference observed is 1.5e-6 of the range.
"""

from __future__ import annotations

import numpy as np
import pytest
from fuzzy_helpers import random_mamdani

from pipetrack.fuzzy import FuzzySystem, Term

skfuzzy = pytest.importorskip("skfuzzy")

N = 2001
TOL = 1e-4  # of the output range, see the module docstring


def _sample(t: Term, u: np.ndarray) -> np.ndarray:
    p = t.params
    if t.mf == "gaussmf":
        return skfuzzy.gaussmf(u, p[1], p[0])
    if t.mf == "gbellmf":
        return skfuzzy.gbellmf(u, p[0], p[1], p[2])
    if t.mf == "trimf":
        return skfuzzy.trimf(u, list(p))
    if t.mf == "trapmf":
        return skfuzzy.trapmf(u, list(p))
    if t.mf == "pimf":
        return skfuzzy.pimf(u, *p)
    raise AssertionError(t.mf)


def skfuzzy_centroid(system: FuzzySystem, x: np.ndarray) -> float:
    """The Mamdani min/max/centroid pipeline in scikit-fuzzy primitives."""
    mus = []
    for var, v in zip(system.inputs, x, strict=True):
        u = np.linspace(*var.range, N)
        v = float(np.clip(v, *var.range))
        mus.append([float(skfuzzy.interp_membership(u, _sample(t, u), v)) for t in var.terms])
    out = system.outputs[0]
    y = np.linspace(*out.range, N)
    shapes = [_sample(t, y) for t in out.terms]
    agg = np.zeros_like(y)
    for rule in system.rules:
        vals = [
            (1.0 - mus[i][abs(a) - 1]) if a < 0 else mus[i][a - 1]
            for i, a in enumerate(rule.antecedent)
            if a
        ]
        w = (np.min(vals) if rule.connective == "and" else np.max(vals)) * rule.weight
        agg = np.fmax(agg, np.fmin(w, shapes[rule.consequent[0] - 1]))
    return float(skfuzzy.defuzz(y, agg, "centroid"))


def test_membership_functions_agree_with_skfuzzy() -> None:
    u = np.linspace(-1.0, 2.0, 3001)
    for t in [
        Term("a", "gaussmf", (0.2, 0.3)),
        Term("b", "gbellmf", (0.3, 2.5, 0.6)),
        Term("c", "trimf", (0.1, 0.4, 0.9)),
        Term("d", "trapmf", (0.0, 0.2, 0.5, 1.1)),
        Term("e", "pimf", (0.1, 0.3, 0.6, 0.9)),
    ]:
        assert np.allclose(t.evaluate(u), _sample(t, u), atol=1e-12), t.mf


def test_random_mamdani_systems_agree_with_skfuzzy() -> None:
    rng = np.random.default_rng(314159)
    worst = 0.0
    for _ in range(8):
        s = random_mamdani(rng, n_rules=6, output_mfs=("gaussmf", "trimf", "trapmf", "pimf"))
        X = rng.uniform(0.0, 1.0, size=(4, 3))
        ours = s.evaluate(X)[:, 0]
        for x, v in zip(X, ours, strict=True):
            worst = max(worst, abs(v - skfuzzy_centroid(s, x)) / 100.0)
    assert worst < TOL
