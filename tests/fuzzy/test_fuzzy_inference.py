"""Inference: accuracy against exact integrals, operators, policies, paths.

The accuracy target (issue 3, point 2): at the default resolution the
centroid is within 1e-4 of the output range of the exact integral. The
reference is ``scipy.integrate.quad`` on the exact aggregated set
(``fuzzy_helpers.reference_centroid``), split at the terms' breakpoints.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from fuzzy_helpers import random_mamdani, reference_centroid, reference_firing
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import FuzzyError
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable, load
from pipetrack.fuzzy.examples import paper_shaped, tipper
from pipetrack.fuzzy.inference import SMALL_BATCH

TOL = 1e-4  # of the output range


@pytest.mark.parametrize(
    ("imp", "agg"),
    [("min", "max"), ("min", "sum"), ("prod", "sum"), ("prod", "max"), ("min", "probor")],
)
def test_centroid_matches_exact_integral(imp: str, agg: str) -> None:
    rng = np.random.default_rng(20240503)
    worst = 0.0
    for _ in range(4):
        s = random_mamdani(rng, n_rules=6, negate=True, imp_method=imp, agg_method=agg)
        X = rng.uniform(-0.1, 1.1, size=(4, 3))
        got = s.evaluate(X)[:, 0]
        for x, g in zip(X, got, strict=True):
            ref = reference_centroid(s, x)
            if math.isnan(ref):
                continue
            worst = max(worst, abs(g - ref) / 100.0)
    assert worst < TOL


def test_paper_shaped_centroid_accuracy() -> None:
    s = paper_shaped()
    rng = np.random.default_rng(7)
    X = rng.uniform(0.1, 1.0, size=(6, 6))
    got = s.evaluate(X)[:, 0]
    ref = np.array([reference_centroid(s, x) for x in X])
    assert np.max(np.abs(got - ref)) / 180.0 < TOL


def test_tiny_firing_strengths_still_exact() -> None:
    # Clip levels of 1e-9 .. 1e-3: the tables are exact at every level.
    s = random_mamdani(np.random.default_rng(3), n_rules=4, input_mfs=("gaussmf",))
    for level in (1e-9, 1e-6, 1e-3):
        s2 = s.with_rule_weights([level] * len(s.rules))
        x = np.full(3, 0.5)
        assert abs(s2.evaluate(x)[0, 0] - reference_centroid(s2, x)) / 100 < TOL


def test_firing_strengths_match_reference() -> None:
    rng = np.random.default_rng(11)
    for and_m, or_m in [("min", "max"), ("prod", "probor")]:
        s = random_mamdani(rng, negate=True, and_method=and_m, or_method=or_m)
        X = rng.uniform(0, 1, size=(20, 3))
        ev = s.evaluate_full(X)
        ref = np.array([reference_firing(s, x) for x in X])
        assert np.allclose(ev.firing, ref, atol=1e-12)


@pytest.mark.parametrize("method", ["bisector", "mom", "som", "lom"])
def test_other_defuzzifiers_against_dense_reference(method: str) -> None:
    # Reference: the same definition on a 200,001-point grid of the exact set.
    s = random_mamdani(np.random.default_rng(5), n_rules=5, defuzz_method=method)
    y = np.linspace(0, 100, 200_001)
    X = np.random.default_rng(6).uniform(0, 1, size=(5, 3))
    got = s.evaluate(X)[:, 0]
    for x, g in zip(X, got, strict=True):
        firing = reference_firing(s, x)
        mu = np.zeros_like(y)
        for r, rule in enumerate(s.rules):
            term = s.outputs[0].terms[abs(rule.consequent[0]) - 1]
            mu = np.maximum(mu, np.minimum(firing[r], term.evaluate(y)))
        if method == "bisector":
            cum = np.cumsum(mu)
            ref = y[np.searchsorted(cum, cum[-1] / 2)]
        else:
            top = np.flatnonzero(mu >= mu.max() * (1 - 1e-12))
            ref = {"mom": y[top].mean(), "som": y[top[0]], "lom": y[top[-1]]}[method]
            if method == "mom" and np.any(np.diff(top) > 1):
                continue  # several plateaus: "mean of maximum" depends on the grid
        # grid methods: within one output grid cell (100 / 1000)
        assert abs(g - ref) <= 0.1 + 1e-9


def test_tipper_hand_computed() -> None:
    # service = 5 (good = 1, poor = excellent = exp(-25/4.5)), food = 5 (neither).
    # Rule 2 fires at 1: "average" trimf [10 15 20], symmetric -> centroid 15;
    # rules 1 and 3 fire at exp(-5.5556) = 0.00387 (OR with 0), symmetric about 15.
    s = tipper()
    assert s.evaluate([5.0, 5.0])[0, 0] == pytest.approx(15.0, abs=1e-9)


def _sugeno(defuzz: str) -> FuzzySystem:
    x = Variable(
        "x", (0.0, 10.0), (Term("lo", "trimf", (0, 0, 10)), Term("hi", "trimf", (0, 10, 10)))
    )
    y = Variable(
        "y", (0.0, 10.0), (Term("lo", "trimf", (0, 0, 10)), Term("hi", "trimf", (0, 10, 10)))
    )
    z = Variable(
        "z", (-100.0, 100.0), (Term("c", "constant", (2.0,)), Term("l", "linear", (1.0, 2.0, 3.0)))
    )
    rules = (Rule((1, 0), (1,)), Rule((2, 2), (2,), 0.5))
    return FuzzySystem(
        "sug", (x, y), (z,), rules, kind="sugeno", imp_method="prod", agg_method="sum",
        defuzz_method=defuzz,
    )  # fmt: skip


def test_sugeno_hand_computed() -> None:
    # x = 4, y = 6: lo(x) = 0.6, hi(x) = 0.4, hi(y) = 0.6.
    # rule 1: w = 0.6, z = 2; rule 2: w = 0.5 * min(0.4, 0.6) = 0.2, z = 4 + 12 + 3 = 19.
    wtaver = _sugeno("wtaver").evaluate([4.0, 6.0])[0, 0]
    assert wtaver == pytest.approx((0.6 * 2 + 0.2 * 19) / 0.8, abs=1e-12)
    wtsum = _sugeno("wtsum").evaluate([4.0, 6.0])[0, 0]
    assert wtsum == pytest.approx(0.6 * 2 + 0.2 * 19, abs=1e-12)


# ----------------------------------------------------------------- policies


def _gap_system(**opts: object) -> FuzzySystem:
    # input term "mid" covers only [4, 6]: outside it no rule fires
    x = Variable("x", (0.0, 10.0), (Term("mid", "trimf", (4, 5, 6)),))
    y = Variable("y", (0.0, 100.0), (Term("a", "trimf", (60, 80, 100)),))
    return FuzzySystem("gap", (x,), (y,), (Rule((1,), (1,)),), **opts)  # type: ignore[arg-type]


def test_no_rule_fires_gives_default_and_flag() -> None:
    s = _gap_system()
    ev = s.evaluate_full([[1.0], [5.0]])
    assert ev.outputs[0, 0] == 50.0  # MATLAB: the range midpoint
    assert not ev.fired[0, 0]
    assert ev.fired[1, 0]
    assert ev.outputs[1, 0] == pytest.approx(80.0)
    s_nan = _gap_system(no_fire_value=(float("nan"),))
    ev = s_nan.evaluate_full([[1.0]])
    assert math.isnan(ev.outputs[0, 0])
    assert not ev.fired[0, 0]
    assert _gap_system(no_fire_value=(7.0,)).evaluate([1.0])[0, 0] == 7.0
    # the same on the batch path
    big = s_nan.evaluate_full(np.full((SMALL_BATCH + 3, 1), 1.0))
    assert np.all(np.isnan(big.outputs))
    assert not big.fired.any()


def test_nan_input_error_policy_names_input_and_row() -> None:
    s = paper_shaped()
    X = np.full((3, 6), 0.5)
    X[2, 4] = np.nan
    with pytest.raises(FuzzyError, match=r"input 'x5' is NaN in row 2"):
        s.evaluate(X)
    with pytest.raises(FuzzyError, match=r"'x5' is NaN in row 0"):
        s.evaluate(X[2])


def test_nan_input_ignore_policy_drops_the_clause() -> None:
    base = paper_shaped()
    s = FuzzySystem(base.name, base.inputs, base.outputs, base.rules, nan_policy="ignore")
    x = np.array([0.5, 0.5, 0.5, 0.5, 0.2, np.nan])
    ev = s.evaluate_full(x)
    # expected: every clause on x6 ignored -> x5-only rules (min over remaining clauses)
    ref = []
    for rule in s.rules:
        vals = [
            float(v.terms[a - 1].evaluate(xi))
            for v, a, xi in zip(s.inputs, rule.antecedent, x, strict=True)
            if a and not np.isnan(xi)
        ]
        ref.append(min(vals) * rule.weight if vals else 0.0)
    assert np.allclose(ev.firing[0], ref)
    assert ev.nan_inputs[0].tolist() == [False] * 5 + [True]
    # a rule with only NaN clauses does not fire
    x_all = np.array([0.5, 0.5, 0.5, 0.5, np.nan, np.nan])
    ev = s.evaluate_full(x_all)
    for r, rule in enumerate(s.rules):
        if not any(rule.antecedent[:4]):
            assert ev.firing[0, r] == 0.0


def test_out_of_range_clip_and_error() -> None:
    s = paper_shaped()
    x = np.array([0.5, 0.5, 0.5, 0.5, -3.0, 0.5])
    clipped = np.array([0.5, 0.5, 0.5, 0.5, 0.1, 0.5])
    ev = s.evaluate_full(x)
    assert ev.outputs[0, 0] == s.evaluate(clipped)[0, 0]
    assert ev.clipped[0].tolist() == [False] * 4 + [True, False]
    strict = FuzzySystem(s.name, s.inputs, s.outputs, s.rules, range_policy="error")
    with pytest.raises(FuzzyError, match=r"'x5' = -3 in row 0 is outside its range \[0.1, 1\]"):
        strict.evaluate(x)
    X = np.full((9, 6), 0.5)
    X[7, 4] = 2.0
    with pytest.raises(FuzzyError, match="row 7"):
        strict.evaluate(X)


# --------------------------------------------------------- paths and shapes


def test_small_batch_path_agrees_with_batch_path() -> None:
    rng = np.random.default_rng(99)
    every = ("gaussmf", "gbellmf", "trimf", "trapmf", "pimf", "sigmf", "pwlmf")
    for opts in [
        {},
        {"agg_method": "sum"},
        {"imp_method": "prod", "agg_method": "sum"},
        {"and_method": "prod", "or_method": "probor"},
        {"range_policy": "error"},
    ]:
        s = random_mamdani(rng, negate=True, input_mfs=every, **opts)  # type: ignore[arg-type]
        lo = 0.0 if opts.get("range_policy") == "error" else -0.2
        X = rng.uniform(lo, 1.0 - lo, size=(40, 3))
        batch = s.evaluate_full(X)
        for i in range(0, 40, 3):
            one = s.evaluate_full(X[i])
            assert np.allclose(one.outputs, batch.outputs[i], rtol=0, atol=1e-9)
            assert np.array_equal(one.fired, batch.fired[i : i + 1])
            assert np.allclose(one.firing, batch.firing[i], atol=1e-14)
            assert np.array_equal(one.clipped, batch.clipped[i : i + 1])
    for defuzz in ("wtaver", "wtsum"):
        sug = _sugeno(defuzz)
        X = rng.uniform(0, 10, size=(20, 2))
        assert np.allclose(sug.evaluate(X), np.vstack([sug.evaluate(x) for x in X]), atol=1e-12)


def test_two_outputs_small_and_batch_paths_agree() -> None:
    base = load(Path(__file__).parent / "data" / "mamdani_example.fis")
    for opts in [
        {"imp_method": "min", "agg_method": "max", "defuzz_method": "centroid"},
        {"imp_method": "min", "agg_method": "sum", "defuzz_method": "centroid"},
        {"imp_method": "prod", "agg_method": "sum", "defuzz_method": "centroid"},
    ]:
        s = dataclasses.replace(base, **opts)  # type: ignore[arg-type]
        X = np.random.default_rng(4).uniform(-0.1, 10.0, size=(30, 2)) * [0.11, 1.0]
        batch = s.evaluate_full(X)
        for i in range(30):
            one = s.evaluate_full(X[i])
            assert np.allclose(one.outputs, batch.outputs[i], atol=1e-9)
            assert np.array_equal(one.fired[0], batch.fired[i])
            assert np.allclose(s.evaluate(X[i]), batch.outputs[i], atol=1e-9)


def test_names_never_reach_generated_code() -> None:
    # The small-batch path is built from numbers and indices only (no source
    # text since issue 20); odd (but valid) names must not matter to it.
    odd = "os.system(1); __import__"
    base = tipper()
    s = FuzzySystem(
        odd,
        tuple(
            Variable(
                f"{v.name} {odd}",
                v.range,
                tuple(Term(f"{t.name}{odd}", t.mf, t.params) for t in v.terms),
            )
            for v in base.inputs
        ),
        base.outputs,
        base.rules,
    )
    assert s.evaluate([2.0, 1.0])[0, 0] == base.evaluate(np.array([[2.0, 1.0]] * 9))[0, 0]


def test_pickle_drops_the_compiled_cache() -> None:
    # tuning sends systems to worker processes: a used system must pickle
    s = paper_shaped()
    x = np.full(6, 0.4)
    before = s.evaluate(x)
    s.evaluate(np.full((10, 6), 0.4))
    back = pickle.loads(pickle.dumps(s))
    assert back == s
    assert back._cache == {}
    assert back.evaluate(x)[0, 0] == before[0, 0]
    assert copy.deepcopy(s).evaluate(x)[0, 0] == before[0, 0]


def test_chunking_does_not_change_results() -> None:
    s = paper_shaped()
    X = np.random.default_rng(1).uniform(0.1, 1, size=(10_000, 6))
    full = s.evaluate(X)
    assert full.shape == (10_000, 1)
    assert np.allclose(full[5000:5010], s.evaluate(X[5000:5010]), atol=1e-12)


def test_shapes_and_errors() -> None:
    s = paper_shaped()
    assert s.evaluate(np.full(6, 0.5)).shape == (1, 1)
    assert s.evaluate(np.zeros((0, 6))).shape == (0, 1)
    with pytest.raises(FuzzyError, match=r"expected \(6,\) or \(n, 6\)"):
        s.evaluate(np.zeros((2, 5)))
    with pytest.raises(FuzzyError, match="not numeric"):
        s.evaluate([["a"] * 6])
    assert s.input_names == ("x1", "x2", "x3", "x4", "x5", "x6")
    assert s.output_names == ("y1",)


def test_explain_matches_evaluate() -> None:
    s = paper_shaped()
    x = np.array([0.3, 0.7, 0.2, 0.9, 0.35, 0.55])
    ex = s.explain(x)
    assert ex.outputs[0] == pytest.approx(s.evaluate(x)[0, 0], abs=1e-9)
    assert [m.shape for m in ex.memberships] == [(3,)] * 6
    assert ex.memberships[0][0] == pytest.approx(float(s.inputs[0].terms[0].evaluate(0.3)))
    assert np.allclose(ex.firing, reference_firing(s, x))
    y, agg = ex.grids[0], ex.aggregated[0]
    assert np.allclose(agg, ex.rule_sets[0].max(axis=0))
    assert np.trapezoid(agg * y, y) / np.trapezoid(agg, y) == pytest.approx(
        ex.outputs[0], abs=0.02
    )
    sug = _sugeno("wtaver").explain([4.0, 6.0])
    assert sug.rule_values[:, 0].tolist() == pytest.approx([2.0, 19.0])


def test_with_term_params_and_rule_weights() -> None:
    s = paper_shaped()
    x = np.array([0.5, 0.5, 0.5, 0.5, 0.3, 0.5])
    before = s.evaluate(x)
    s2 = s.with_term_params("y1", "TurnLeft", (25.0, 40.0))
    assert s2.outputs[0].terms[0].params == (25.0, 40.0)
    assert s.outputs[0].terms[0].params == (25.0, 30.0)  # the original is untouched
    assert s2.evaluate(x)[0, 0] != before[0, 0]
    assert abs(s2.evaluate(x)[0, 0] - reference_centroid(s2, x)) / 180 < TOL
    s3 = s.with_term_params("x5", "Left", (0.2, 0.1))
    assert abs(s3.evaluate(x)[0, 0] - reference_centroid(s3, x)) / 180 < TOL
    w = [0.5] * 13
    s4 = s.with_rule_weights(w)
    assert [r.weight for r in s4.rules] == w
    with pytest.raises(FuzzyError, match="expected 13"):
        s.with_rule_weights([1.0])
    with pytest.raises(FuzzyError, match="sigma != 0"):
        s.with_term_params("x1", "Small", (0.0, 0.1))
    with pytest.raises(FuzzyError, match="no variable 'nope'"):
        s.with_term_params("nope", "Small", (0.1, 0.1))
    with pytest.raises(FuzzyError, match="no term 'Huge'"):
        s.with_term_params("x1", "Huge", (0.1, 0.1))


def test_derived_system_reuses_output_tables_correctly() -> None:
    s = paper_shaped()
    s.evaluate(np.full((10, 6), 0.5))  # build tables
    s2 = s.with_term_params("x1", "Small", (0.2, 0.1))
    layout = s2._layout()
    assert layout.mamdani[0].tables() is s._layout().mamdani[0].tables()
    s3 = s2.with_term_params("y1", "TurnLeft", (20.0, 30.0))
    assert s3._layout().mamdani[0].tables() is not s._layout().mamdani[0].tables()


# ------------------------------------------------------------- properties


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.lists(st.floats(-0.5, 1.5), min_size=3, max_size=3))
def test_crisp_output_inside_output_range(seed: int, x: list[float]) -> None:
    s = random_mamdani(np.random.default_rng(seed), negate=True)
    ev = s.evaluate_full(np.array(x))
    assert 0.0 <= ev.outputs[0, 0] <= 100.0


def _symmetric_system() -> FuzzySystem:
    # terms mirror about the centre of each range; rules map mirrored inputs
    # to mirrored outputs, so out(mirror(x)) = mirror(out(x))
    x = Variable(
        "x",
        (-1.0, 1.0),
        (Term("neg", "gaussmf", (0.4, -1)), Term("zero", "pimf", (-0.6, -0.1, 0.1, 0.6)),
         Term("pos", "gaussmf", (0.4, 1))),
    )  # fmt: skip
    v = Variable(
        "v",
        (-1.0, 1.0),
        (Term("neg", "trapmf", (-2, -1, -0.5, 0)), Term("pos", "trapmf", (0, 0.5, 1, 2))),
    )
    y = Variable(
        "y",
        (0.0, 180.0),
        (Term("L", "gaussmf", (25, 40)), Term("S", "trimf", (60, 90, 120)),
         Term("R", "gaussmf", (25, 140))),
    )  # fmt: skip
    rules = (
        Rule((1, 0), (1,)),
        Rule((3, 0), (3,)),
        Rule((2, 0), (2,), 0.8),
        Rule((1, 2), (2,), 0.5),
        Rule((3, 1), (2,), 0.5),
        Rule((0, 1), (1,), 0.3),
        Rule((0, 2), (3,), 0.3),
    )
    return FuzzySystem("sym", (x, v), (y,), rules)


@settings(max_examples=30, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1))
def test_symmetric_terms_give_symmetric_answers(a: float, b: float) -> None:
    s = _symmetric_system()
    out = s.evaluate(np.array([[a, b], [-a, -b]]))[:, 0]
    assert out[0] - 90.0 == pytest.approx(-(out[1] - 90.0), abs=1e-6)
