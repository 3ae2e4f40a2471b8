"""Running batches and tuning on a Dask cluster: ``--scheduler ADDRESS`` or ``local:N``.

:func:`dask_executor` connects to a running Dask scheduler (or starts a
local cluster of N worker processes on the loopback interface) and yields a
:class:`DaskExecutor`, whose ordered ``map`` is what the tuner
(:func:`pipetrack.tuning.tune`) and survey batches
(:func:`pipetrack.analysis.batch.run_batch`) need. ``dask[distributed]`` is
the optional extra ``[distributed]``, imported only when a cluster is used.
See ``docs/scaling.md``.
"""

from pipetrack.cluster.dask_executor import (
    LOCAL_PREFIX,
    DaskExecutor,
    dask_executor,
    parse_scheduler,
)

__all__ = ["LOCAL_PREFIX", "DaskExecutor", "dask_executor", "parse_scheduler"]
