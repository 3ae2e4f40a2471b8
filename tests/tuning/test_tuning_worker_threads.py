"""A pool worker runs one thread: no BLAS or OpenCV threads beside the pool's (issue 24).

OpenBLAS sizes its thread pool when it loads, from ``OPENBLAS_NUM_THREADS``
(https://github.com/OpenMathLib/OpenBLAS#setting-the-number-of-threads-using-environment-variables),
so the variable must be set before numpy is imported in the worker; setting
it later leaves one BLAS thread per core in every worker.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pipetrack._worker import ONE_THREAD_ENV
from pipetrack.tuning.executor import process_pool

TASKS = Path("/proc/self/task")


def threads_after_blas(_: int) -> int:
    """Threads of this process after a matrix product."""
    import numpy as np

    a = np.ones((256, 256))
    float((a @ a).sum())  # a product large enough for OpenBLAS to use its threads
    return len(list(TASKS.iterdir()))


@pytest.mark.skipif(not TASKS.is_dir(), reason="counts threads through /proc (Linux)")
def test_pool_workers_run_one_thread_and_the_parent_is_untouched() -> None:
    before = {var: os.environ.get(var) for var in ONE_THREAD_ENV}
    with process_pool(2) as pool:
        counts = list(pool.map(threads_after_blas, range(4)))
    assert counts == [1, 1, 1, 1]
    # the variables were set for the workers only
    assert {var: os.environ.get(var) for var in ONE_THREAD_ENV} == before


_DRIVER = """
import sys
from pipetrack._worker import one_thread_before_numpy
first = one_thread_before_numpy()
import numpy as np
again = one_thread_before_numpy()
a = np.ones((256, 256))
float((a @ a).sum())
import os
print(first, again, len(os.listdir("/proc/self/task")))
"""


@pytest.mark.skipif(not TASKS.is_dir(), reason="counts threads through /proc (Linux)")
def test_the_tuning_process_runs_one_blas_thread_when_set_before_numpy() -> None:
    # pipetrack tune drives the pool: a BLAS thread of its own spins beside the workers
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ONE_THREAD_ENV}
    out = subprocess.run(
        [sys.executable, "-c", _DRIVER], env=env, capture_output=True, text=True, check=True
    )
    # before numpy: set, one thread; once numpy is loaded it is too late and says so
    assert out.stdout.split() == ["True", "False", "1"]
