"""Plain records shared by the simulator and footage analysis.

:class:`FrameRecord` is one image's perception and decision (status,
timestamp, timings, features, set points, ...); the simulator's
:class:`pipetrack.sim.ImageRecord` subclasses it with the capture pose.
:class:`RunSummary` is the base of both run summaries
(:class:`pipetrack.sim.MissionSummary`, :class:`pipetrack.analysis.Summary`).

This package imports the standard library, :mod:`pipetrack.errors` and
:mod:`pipetrack._checks` only, so every layer that makes or reads records
can use it.
"""

from pipetrack.records.frame import (
    CSV_COLUMNS,
    RECORD_KEYS,
    STATUSES,
    TIMING_KEYS,
    FrameRecord,
    RecordFormatError,
    Status,
)
from pipetrack.records.summary import RunSummary

__all__ = [
    "CSV_COLUMNS",
    "RECORD_KEYS",
    "STATUSES",
    "TIMING_KEYS",
    "FrameRecord",
    "RecordFormatError",
    "RunSummary",
    "Status",
]
