"""The one-row path walks a plan instead of running generated source (issue 20, point 6).

Reference: the generated-source evaluator it replaced, kept verbatim in
``row_reference.py``. Both are given the same compiled layouts; the outputs,
flags and firing strengths must be the same floats bit for bit (so seeded
missions and tuning runs stay as they were), for every membership function
and operator the path takes, every range policy, NaN rows (both hand them to
the batch path) and the full and lean forms.
"""

from __future__ import annotations

import ast
import dataclasses
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import row_reference
from fuzzy_helpers import random_mamdani

import pipetrack.fuzzy
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable, load
from pipetrack.fuzzy import _scalar as plan_path
from pipetrack.fuzzy.examples import paper_shaped
from pipetrack.fuzzy.inference import compile_system

ROWS = 30
EVERY_MF = ("gaussmf", "gbellmf", "trimf", "trapmf", "pimf", "sigmf", "pwlmf")
OPTIONS: list[dict[str, Any]] = [
    {},
    {"agg_method": "sum"},
    {"imp_method": "prod", "agg_method": "sum"},
    {"and_method": "prod", "or_method": "probor"},
    {"and_method": "einstein_product", "or_method": "bounded_sum"},
    {"and_method": "hamacher_product", "or_method": "normalized_sum", "agg_method": "sum"},
    {"range_policy": "error"},
    {"range_policy": "none"},
]


def _bits(value: Any) -> Any:
    """Floats as their 8 bytes (so -0.0 and 0.0 differ), recursively."""
    if isinstance(value, list | tuple):
        return [_bits(v) for v in value]
    if isinstance(value, float):
        return struct.pack("<d", value)
    return value


def _sugeno(defuzz: str) -> FuzzySystem:
    x = Variable(
        "x", (0.0, 10.0), (Term("lo", "trimf", (0, 0, 10)), Term("hi", "trimf", (0, 10, 10)))
    )
    z = Variable(
        "z", (-100.0, 100.0), (Term("c", "constant", (2.0,)), Term("l", "linear", (1.5, 3.0)))
    )
    rules = (Rule((1,), (1,)), Rule((2,), (2,), 0.5), Rule((-1,), (2,)))
    return FuzzySystem(
        "sug", (x,), (z,), rules, kind="sugeno", imp_method="prod", agg_method="sum",
        defuzz_method=defuzz,
    )  # fmt: skip


def _systems() -> list[FuzzySystem]:
    rng = np.random.default_rng(2024)
    out = [paper_shaped(), _sugeno("wtaver"), _sugeno("wtsum")]
    for k in range(2 * len(OPTIONS)):  # each option twice
        out.append(
            random_mamdani(
                rng,
                negate=True,
                input_mfs=EVERY_MF,
                n_inputs=int(rng.integers(1, 4)),
                n_rules=int(rng.integers(1, 9)),
                **OPTIONS[k % len(OPTIONS)],
            )
        )
    base = load(Path(__file__).parent / "data" / "mamdani_example.fis")  # two outputs
    out += [
        dataclasses.replace(base, imp_method=imp, agg_method=agg, defuzz_method="centroid")  # type: ignore[arg-type]
        for imp, agg in (("min", "max"), ("min", "sum"), ("prod", "sum"))
    ]
    return out


def test_plan_gives_the_generated_evaluators_bits() -> None:
    rng = np.random.default_rng(5)
    checked = 0
    systems = _systems()
    for system in systems:
        layout = compile_system(system)
        assert layout.small_ok, system.name
        lo = np.array([v.range[0] for v in system.inputs])
        hi = np.array([v.range[1] for v in system.inputs])
        X = rng.uniform(lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo), size=(ROWS, len(lo)))
        X[::7] = np.clip(X[::7], lo, hi)
        X[3, 0] = np.nan
        X[5] = lo  # on the range ends and the terms' corners
        for lean in (False, True):
            old = row_reference.compile_row(layout, lean=lean)
            new = plan_path.compile_row(layout, lean=lean)
            for x in X.tolist():
                assert _bits(new(x)) == _bits(old(x)), (system.name, lean, x)
                checked += 1
    assert checked == 2 * ROWS * len(systems)


def test_engine_runs_no_generated_source() -> None:
    # issue 20: no evaluation path builds text and runs it
    banned = {"exec", "eval", "compile"}
    for path in Path(pipetrack.fuzzy.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        calls = {
            node.func.id
            for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        }
        assert not calls & banned, path.name


@pytest.mark.parametrize("weight", [1.0, 0.5])
def test_one_row_matches_the_batch_path_for_each_rule_shape(weight: float) -> None:
    # one clause, two (a if a < b else b), three (min of a tuple), OR of two and of three
    x = Variable(
        "x",
        (0.0, 1.0),
        tuple(Term(f"t{k}", "trimf", (k / 4 - 0.3, k / 4, k / 4 + 0.3)) for k in range(5)),
    )
    y = Variable(
        "y", (0.0, 10.0), tuple(Term(f"o{k}", "gaussmf", (1.5, 2.0 * k + 1)) for k in range(5))
    )
    rules = (
        Rule((1, 0, 0), (1,), weight),
        Rule((2, 3, 0), (2,)),
        Rule((3, 4, 5), (3,), weight),
        Rule((1, -5, 0), (4,), weight, "or"),
        Rule((2, 2, 2), (5,), 1.0, "or"),
    )
    inputs = (x, dataclasses.replace(x, name="x2"), dataclasses.replace(x, name="x3"))
    system = FuzzySystem("shapes", inputs, (y,), rules)
    X = np.random.default_rng(1).uniform(-0.1, 1.1, size=(30, 3))
    batch = system.evaluate_full(X)
    for i, row in enumerate(X):
        one = system.evaluate_full(row)
        assert np.allclose(one.outputs, batch.outputs[i], rtol=0, atol=1e-9)
        assert np.allclose(one.firing, batch.firing[i], rtol=0, atol=1e-15)
