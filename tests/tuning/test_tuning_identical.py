"""The faster tuner produces exactly what it produced before (issue 24).

The reference, ``data/identity_reference.json``, was written by
``identity_runs.py`` with the code at commit 22a11a0, before the expert's
fit ran on the executor, before the planner's early exit, the layout's weak
reference and the one-thread workers. Every cost, every step size, the
final parameter vector and the files written must match bit for bit, with
one process or with a pool (results never depend on the executor).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from identity_runs import RUNS, summary

REFERENCE = Path(__file__).with_name("data") / "identity_reference.json"


@pytest.fixture(scope="module")
def reference() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(REFERENCE.read_text(encoding="utf-8"))
    return data


@pytest.mark.parametrize(("name", "workers"), [("expert", 2), ("base", 1)])
def test_a_seeded_run_is_bit_identical_to_the_reference(
    name: str, workers: int, reference: dict[str, Any], tmp_path: Path
) -> None:
    assert set(reference) == set(RUNS)
    got = summary(name, tmp_path / name, workers=workers)
    want = reference[name]
    for key in ("fit_generations", "generations", "z", "cost", "initial_cost", "system"):
        assert got[key] == want[key], key
    assert got["files"] == want["files"]
