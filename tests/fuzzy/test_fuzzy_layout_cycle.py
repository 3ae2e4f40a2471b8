"""An evaluated system is freed as soon as it is dropped, without the cyclic collector (issue 24).

A system keeps its compiled tables (1-2 MB for the steering systems); if
they pointed back at the system strongly, every tuning candidate would wait
for ``gc`` (CPython frees by reference counting at once only what no cycle
holds: https://docs.python.org/3/library/gc.html).
"""

from __future__ import annotations

import gc
import weakref
from collections.abc import Iterator

import numpy as np
import pytest

from pipetrack.steering import PAPER_FIS, load_steering_fis


@pytest.fixture
def no_cyclic_gc() -> Iterator[None]:
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


@pytest.mark.usefixtures("no_cyclic_gc")
def test_an_evaluated_system_is_freed_by_reference_counting() -> None:
    base = load_steering_fis(PAPER_FIS)
    system = base.with_rule_weights([0.9] * len(base.rules))  # a fresh copy, as a tuner makes
    before = system.evaluate(np.full((3, len(system.inputs)), 0.5))
    explained = system.explain(np.full(len(system.inputs), 0.5))
    assert explained is not None
    del explained
    alive = weakref.ref(system)
    del system
    assert alive() is None
    # a copy derived from an evaluated system still evaluates the same once it is gone
    again = base.with_rule_weights([0.9] * len(base.rules))
    assert np.array_equal(again.evaluate(np.full((3, len(again.inputs)), 0.5)), before)
