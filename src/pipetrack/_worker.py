"""The first thing each worker process of a local pool runs, before numpy loads.

Kept outside every package that imports numpy (``import pipetrack`` does
not), so that unpickling the pool's initializer loads nothing heavy:
OpenBLAS, OpenMP and MKL read their thread counts once, when numpy (or
OpenCV, which imports it) is first imported, so the variables must be set
before that (https://github.com/OpenMathLib/OpenBLAS#setting-the-number-of-threads-using-environment-variables).
A pool's workers are the parallelism; a second level of BLAS threads in each
only competes with them for the cores (issue 24).
"""

from __future__ import annotations

import contextlib
import os
import signal

__all__ = ["ONE_THREAD_ENV", "init_worker", "one_thread_before_numpy"]

#: Thread-count variables of the numerical libraries, each set to one in a worker
#: (a value the user exported is kept).
ONE_THREAD_ENV = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)

#: Blocked while the forkserver starts (see ``pipetrack.tuning.executor``).
BLOCKED_AT_START = frozenset({signal.SIGINT, signal.SIGTERM})


def one_thread_before_numpy() -> bool:
    """Set :data:`ONE_THREAD_ENV` to one in this process, if numpy is not loaded yet.

    For a process that only drives a pool (``pipetrack tune``): its own BLAS
    work is CMA-ES's small eigendecompositions, and a second OpenBLAS thread
    that spins after each of them takes a core from the workers (the expert
    fit ran 40 % slower with it, issue 24). A value the user exported is kept.

    Returns
    -------
    bool
        Whether the variables could still take effect (numpy not yet imported).
    """
    import sys

    if "numpy" in sys.modules:
        return False
    for var in ONE_THREAD_ENV:
        os.environ.setdefault(var, "1")
    return True


def init_worker() -> None:  # pragma: no cover - runs in the worker processes
    """Ignore SIGINT, unblock the start-up signals, one BLAS and one OpenCV thread."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # forked with both blocked: SIGINT is ignored now, and a SIGTERM that came while
    # the worker started ends it here, silently, as it would have then
    signal.pthread_sigmask(signal.SIG_UNBLOCK, BLOCKED_AT_START)
    for var in ONE_THREAD_ENV:
        os.environ.setdefault(var, "1")
    with contextlib.suppress(ImportError):
        import cv2  # imports numpy: after the variables

        cv2.setNumThreads(1)
