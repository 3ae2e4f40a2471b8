"""``FuzzySystem.evaluate_fired``: ``evaluate_full``'s outputs and flags, for less (issue 24)."""

from __future__ import annotations

import numpy as np
import pytest
from fuzzy_helpers import random_mamdani

from pipetrack.fuzzy.examples import paper_shaped


@pytest.mark.parametrize("n_rows", [1, 5, 16, 17, 300])  # the one-row path, and the batch path
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_same_outputs_and_flags_as_evaluate_full(n_rows: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    system = random_mamdani(rng, nan_policy="ignore")
    X = rng.uniform(-0.2, 1.2, (n_rows, len(system.inputs)))
    X[rng.random(X.shape) < 0.05] = np.nan  # NaN rows go to the batch path
    outputs, fired = system.evaluate_fired(X)
    full = system.evaluate_full(X)
    assert outputs.dtype == np.float64
    assert fired.dtype == np.bool_
    assert outputs.tobytes() == full.outputs.tobytes()
    np.testing.assert_array_equal(fired, full.fired)
    assert outputs.shape == fired.shape == (n_rows, len(system.outputs))


def test_the_paper_system_on_one_sample() -> None:
    system = paper_shaped()
    x = np.full(len(system.inputs), 0.5)
    outputs, fired = system.evaluate_fired(x)
    assert outputs.tobytes() == system.evaluate_full(x).outputs.tobytes()
    assert fired.tolist() == system.evaluate_full(x).fired.tolist()
