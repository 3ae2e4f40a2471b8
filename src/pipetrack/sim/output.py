"""A mission's files: ``steps.csv``, ``summary.json`` and the path plot ``path.png``.

The column names are :data:`pipetrack.sim.CSV_COLUMNS`; the summary's keys
are those of :class:`pipetrack.sim.MissionSummary`. The plot itself is drawn
by :func:`pipetrack.plots.mission.plot_mission` (matplotlib is imported only
when a plot is written).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pipetrack import _checks
from pipetrack.sim.records import CSV_COLUMNS, StepRecord

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim.result import MissionResult

__all__ = ["steps_csv", "write_mission"]


def steps_csv(steps: Sequence[StepRecord]) -> str:
    """Per-step records as CSV text (columns :data:`~pipetrack.sim.CSV_COLUMNS`).

    Parameters
    ----------
    steps
        The records, in order.

    Returns
    -------
    str
        A header line and one line per step; floats written with 6
        significant digits.
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for s in steps:
        writer.writerow(
            {
                k: (f"{v:.6g}" if isinstance(v, float) and not isinstance(v, bool) else v)
                for k, v in s.row().items()
            }
        )
    return buf.getvalue()


def write_mission(
    result: MissionResult, out_dir: str | Path, *, plot: bool = True
) -> dict[str, Path]:
    """Write ``steps.csv``, ``summary.json`` and (optionally) ``path.png``.

    Parameters
    ----------
    result
        The mission.
    out_dir
        Folder (created).
    plot
        Also write the path plot (imports matplotlib).

    Returns
    -------
    dict
        ``{"csv": ..., "json": ..., "plot": ...}`` paths written.
    """
    folder = _checks.path("out_dir", out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {"csv": folder / "steps.csv", "json": folder / "summary.json"}
    paths["csv"].write_text(steps_csv(result.steps), encoding="utf-8")
    paths["json"].write_text(result.to_json() + "\n", encoding="utf-8")
    if plot:
        from pipetrack.plots.mission import save_figure

        paths["plot"] = save_figure(result.plot(), folder / "path.png")
    return paths
