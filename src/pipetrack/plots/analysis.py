"""Figures of footage analysis and perception: a run's summary, one frame's overlay.

matplotlib is imported inside the functions (Agg backend), so the result
objects' ``plot()`` methods (:meth:`pipetrack.analysis.Analysis.plot`,
:meth:`pipetrack.analysis.FrameResult.plot`,
:meth:`pipetrack.vision.Perception.plot`) load it only when called.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from pipetrack.analysis.summary import Summary

__all__ = ["plot_image", "plot_summary"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_image(image: np.ndarray, *, title: str | None = None, ax: Any = None) -> Figure:
    """Show a BGR (or gray) image, e.g. a perception overlay.

    Parameters
    ----------
    image
        ``uint8`` (H, W, 3) BGR or (H, W) gray.
    title
        Axes title.
    ax
        Axes to draw on; ``None`` makes a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    if ax is None:
        h, w = image.shape[:2]
        fig, ax = plt.subplots(figsize=(6.0, 6.0 * h / max(w, 1)), layout="constrained")
    else:
        fig = ax.figure
    a = np.asarray(image)
    if a.ndim == 3:
        ax.imshow(a[..., ::-1])  # BGR -> RGB
    else:
        ax.imshow(a, cmap="gray", vmin=0, vmax=255)
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)
    out: Figure = fig
    return out


def plot_summary(summary: Summary) -> Figure:
    """An analysis run at a glance: frames by status, lost intervals, stage times.

    Parameters
    ----------
    summary
        The run's :class:`pipetrack.analysis.Summary`.

    Returns
    -------
    matplotlib.figure.Figure
        Left: records by status; middle: the lost intervals on the time axis;
        right: median and 95th percentile of each stage's time.
    """
    plt = _pyplot()
    fig, (ax_n, ax_t, ax_ms) = plt.subplots(1, 3, figsize=(12, 3.6), layout="constrained")
    counts = {
        "found": summary.frames_found,
        "low conf.": summary.frames_low_confidence,
        "lost": summary.frames_lost,
        "error": summary.frames_failed,
        "dropped": summary.frames_dropped,
    }
    ax_n.bar(list(counts), list(counts.values()), color="tab:blue")
    ax_n.set_ylabel("frames")
    ax_n.set_title(f"{summary.records} records, stopped by {summary.stopped_by}", fontsize=9)
    t0 = summary.first_timestamp_s or 0.0
    t1 = summary.last_timestamp_s if summary.last_timestamp_s is not None else t0
    ax_t.hlines(0, t0, max(t1, t0 + 1e-9), color="tab:green", lw=6, label="tracked")
    for i, lost in enumerate(summary.lost_intervals):
        ax_t.hlines(
            0,
            lost.start_s,
            max(lost.end_s, lost.start_s + 1e-3),
            color="tab:red",
            lw=6,
            label="lost" if i == 0 else None,
        )
    ax_t.set_yticks([])
    ax_t.set_xlabel("time (s)")
    ax_t.set_title(f"{len(summary.lost_intervals)} lost interval(s)", fontsize=9)
    ax_t.legend(loc="upper right", fontsize=7)
    stages = [k for k, v in summary.timings_ms.items() if v.count]
    x = np.arange(len(stages))
    med = [summary.timings_ms[k].median_ms or 0.0 for k in stages]
    p95 = [summary.timings_ms[k].p95_ms or 0.0 for k in stages]
    ax_ms.bar(x - 0.2, med, width=0.4, label="median")
    ax_ms.bar(x + 0.2, p95, width=0.4, label="p95")
    ax_ms.set_xticks(x, stages, fontsize=8)
    ax_ms.set_ylabel("ms")
    ax_ms.legend(fontsize=7)
    ax_ms.set_title(summary.source, fontsize=9)
    out: Figure = fig
    return out
