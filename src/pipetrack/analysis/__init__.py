"""Run perception and steering over footage: ``pipetrack.analyze``.

:func:`analyze` opens any frame source (image, folder, glob, video file,
camera, stream; see :mod:`pipetrack.io`) and yields one :class:`FrameResult`
per frame: perception's features and status, the controller's five set
points, timings, or the error of a frame that could not be read. The run's
:class:`Summary` counts frames found and lost, lost intervals and stage
times (median, p95). :class:`ResultWriter` writes records (JSON Lines, CSV)
and annotated frames; :func:`stop_on_signals` makes Ctrl-C and SIGTERM end
a run cleanly. ``pipetrack analyze`` is a thin layer on these; see
``docs/analyze.md``.

This package imports NumPy, OpenCV, :mod:`pipetrack.io`,
:mod:`pipetrack.vision` and :mod:`pipetrack.steering` only.
"""

from pipetrack.analysis.interrupt import stop_on_signals
from pipetrack.analysis.output import (
    RecordFormat,
    ResultWriter,
    default_summary_path,
    record_format_for,
)
from pipetrack.analysis.realtime import FramePrefetcher, Grabbed, LatestFrameGrabber
from pipetrack.analysis.records import (
    CSV_COLUMNS,
    RECORD_KEYS,
    TIMING_KEYS,
    FrameRecord,
    RecordFormatError,
    read_records,
)
from pipetrack.analysis.results import FrameResult, error_image, make_record
from pipetrack.analysis.run import DECODE_CHOICES, Analysis, DecodeChoice, analyze
from pipetrack.analysis.summary import (
    LostInterval,
    Summary,
    SummaryBuilder,
    TimingStats,
    write_summary,
)

__all__ = [
    "CSV_COLUMNS",
    "DECODE_CHOICES",
    "RECORD_KEYS",
    "TIMING_KEYS",
    "Analysis",
    "DecodeChoice",
    "FramePrefetcher",
    "FrameRecord",
    "FrameResult",
    "Grabbed",
    "LatestFrameGrabber",
    "LostInterval",
    "RecordFormat",
    "RecordFormatError",
    "ResultWriter",
    "Summary",
    "SummaryBuilder",
    "TimingStats",
    "analyze",
    "default_summary_path",
    "error_image",
    "make_record",
    "read_records",
    "record_format_for",
    "stop_on_signals",
    "write_summary",
]
