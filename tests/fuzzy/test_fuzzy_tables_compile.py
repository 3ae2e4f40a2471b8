"""The cheaper table compilation of issue 24 gives the same bits by every route.

``FastTables`` keeps its bucket index as runs and writes it out only for
large look-ups; :func:`diff_tables` re-centres many pairs at once. Each
route must return exactly what the direct one does (the tuner's results are
pinned bit for bit in ``tests/tuning/test_tuning_identical.py``).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.fuzzy.defuzzify import (
    ClipTable,
    clip_table,
    diff_table,
    diff_tables,
    fast_tables,
    flush,
)
from pipetrack.steering import PAPER_FIS, load_steering_fis


def _paper_tables() -> list[ClipTable]:
    system = load_steering_fis(PAPER_FIS)
    system.evaluate(np.full((2, len(system.inputs)), 0.5))
    return list(system._layout().mamdani[0].tables().tables)


def test_small_and_large_lookups_find_the_same_intervals() -> None:
    tables = _paper_tables()
    rng = np.random.default_rng(24)
    n = 6000  # one look-up of 6,000 levels writes the bucket index out
    w = rng.random(n) ** rng.integers(1, 40, n)  # levels crowding towards 0, and 1
    w[::7] = 1.0 - w[::7]
    w[:4] = (0.0, 1.0, 2.0**-70, 0.5)  # both ends, a level looked up as 0, the fold
    t = rng.integers(0, len(tables), n)
    small = fast_tables(tables)
    parts = [small(w[i : i + 100], t[i : i + 100]) for i in range(0, n, 100)]
    F_small = np.concatenate([p[0] for p in parts])
    G_small = np.concatenate([p[1] for p in parts])
    large = fast_tables(tables)
    F_large, G_large = large(w, t)
    assert np.array_equal(F_small, F_large)
    assert np.array_equal(G_small, G_large)
    # and both are the tables' own (binary-search) values
    for k, tab in enumerate(tables):
        on = t == k
        F, G = tab(np.where(w[on] < 2.0**-64, 0.0, w[on]))
        assert np.array_equal(F, F_large[on])
        assert np.array_equal(G, G_large[on])


def test_the_written_out_index_is_the_step_function_of_the_runs() -> None:
    tables = _paper_tables()
    fast = fast_tables(tables)
    key = np.arange(fast.start.size)
    runs = fast.run_value[np.searchsorted(fast.run_end, key, side="right")]
    assert np.array_equal(fast.start, runs)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, 10**6), min_size=3, max_size=3), st.integers(2, 5))
def test_diff_tables_is_diff_table_pair_by_pair(seeds: list[int], n_pairs: int) -> None:
    y = np.linspace(0.0, 1.0, 60)
    shapes = [flush(np.random.default_rng(s).random(60)) for s in seeds]
    tabs = [clip_table(y, g) for g in shapes]
    union = clip_table(y, np.maximum(shapes[0], shapes[1]))
    pairs = [(union, tabs[i % 2]) for i in range(n_pairs)] + [(tabs[2], tabs[0])]
    for got, (big, small) in zip(diff_tables(pairs), pairs, strict=True):
        want = diff_table(big, small)
        assert np.array_equal(got.b, want.b)
        assert np.array_equal(got.coef, want.coef)
        assert (got.area, got.moment) == (want.area, want.moment)
        # the definition: F_big - F_small, to rounding (values of order 1)
        w = np.random.default_rng(seeds[0]).random(50)
        F, G = got(w)
        Fb, Gb = big(w)
        Fs, Gs = small(w)
        np.testing.assert_allclose(F, Fb - Fs, rtol=0, atol=1e-12)
        np.testing.assert_allclose(G, Gb - Gs, rtol=0, atol=1e-12)
