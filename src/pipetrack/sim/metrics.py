"""Former home of the mission's records, summary, files and plot (kept for imports).

Split by job (issue 20): the records are in :mod:`pipetrack.sim.records`,
the summary in :mod:`pipetrack.sim.summary`, the files in
:mod:`pipetrack.sim.output`, the result objects in :mod:`pipetrack.sim.result`
and the plots in :mod:`pipetrack.plots.mission`. Every name this module had
is re-exported here.
"""

from __future__ import annotations

from pipetrack.sim.records import CSV_COLUMNS, ImageRecord, StepRecord, step_caption
from pipetrack.sim.result import STOP_REASONS, MissionResult, MissionResults
from pipetrack.sim.summary import PAPER_MS_PER_IMAGE, MissionSummary, summarize

__all__ = [
    "CSV_COLUMNS",
    "PAPER_MS_PER_IMAGE",
    "STOP_REASONS",
    "ImageRecord",
    "MissionResult",
    "MissionResults",
    "MissionSummary",
    "StepRecord",
    "step_caption",
    "summarize",
]
