"""Path plots of simulated missions, like the paper's Figs. 9-10.

Each plot shows the working envelope, the pipeline (buried stretches
dashed), the +-tolerance band around it, the vehicle's path step by step,
the points where images were captured and, when the mission stopped at the
pipe's end, the line across the end where the last step was cut. The title
gives the worst drift and why the mission ended. matplotlib is imported
inside the functions (Agg backend).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from pipetrack.sim.result import MissionResult

__all__ = ["plot_mission", "plot_missions", "save_figure"]


def _band(points_m: np.ndarray, half_width_m: float) -> np.ndarray:
    """Polygon of the band within ``half_width_m`` of a polyline (offset curves)."""
    d = np.gradient(points_m, axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    normal = np.column_stack([d[:, 1], -d[:, 0]])
    left = points_m - half_width_m * normal
    right = points_m + half_width_m * normal
    out: np.ndarray = np.vstack([left, right[::-1]])
    return out


def plot_mission(  # over 80 lines: a plotting routine, one figure panel by panel
    result: MissionResult,
    *,
    ax: Any = None,
    title: str | None = None,
    show_band: bool = True,
    show_distractors: bool = True,
) -> Any:
    """Plot one mission's path over the pipeline.

    Parameters
    ----------
    result
        A :class:`pipetrack.sim.MissionResult`.
    ax
        Axes to draw on; ``None`` makes a new figure.
    title
        Axes title; ``None`` = scenario, FIS, worst drift and why the mission ended.
    show_band
        Draw the +-tolerance band around the pipeline.
    show_distractors
        Draw distractor pipes (grey).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pipetrack.sim.pipeline import make_path, point_at
    from pipetrack.sim.result import STOP_REASONS

    spec = result.spec
    env = spec.envelope
    if ax is None:
        aspect = env.length_m / env.width_m
        fig, ax = plt.subplots(
            figsize=(4.2 + 0.6, min(9.0, 4.2 * aspect) + 0.6), layout="constrained"
        )
    else:
        fig = ax.figure
    cm = 100.0
    ax.add_patch(
        matplotlib.patches.Rectangle(
            (0, 0), env.width_m * cm, env.length_m * cm, fill=False, ec="0.3", lw=1.2
        )
    )
    path = make_path(
        spec.pipeline.points_m, shape=spec.pipeline.shape, gaps_m=spec.pipeline.gaps_m
    )
    pts = path.points_m
    tol_m = env.tolerance_cm / 100.0
    if show_band:
        band = _band(pts, tol_m) * cm
        ax.fill(
            band[:, 0],
            band[:, 1],
            color="tab:green",
            alpha=0.18,
            lw=0,
            label=f"+-{env.tolerance_cm:g} cm",
        )
    buried = path.is_buried(path.s_m)
    exposed = np.where(buried, np.nan, 1.0)[:, None] * pts
    hidden = np.where(buried, 1.0, np.nan)[:, None] * pts
    ax.plot(exposed[:, 0] * cm, exposed[:, 1] * cm, color="tab:green", lw=2.0, label="pipeline")
    if np.any(buried):
        ax.plot(
            hidden[:, 0] * cm,
            hidden[:, 1] * cm,
            color="tab:green",
            lw=1.5,
            ls="--",
            label="buried",
        )
    if show_distractors:
        for i, d in enumerate(spec.distractors):
            dp = make_path(d.points_m, shape=d.shape)
            ax.plot(
                dp.points_m[:, 0] * cm,
                dp.points_m[:, 1] * cm,
                color="0.5",
                lw=1.5,
                label="distractor" if i == 0 else None,
            )
    if result.stop_reason == "end_of_pipe":
        # the line across the pipe's end, where the mission stopped
        end_xy, tangent = point_at(path, path.length_m)
        across = np.array([tangent[1], -tangent[0]]) * 1.5 * tol_m
        tick = np.array([end_xy - across, end_xy + across]) * cm
        ax.plot(tick[:, 0], tick[:, 1], color="k", lw=1.6, label="pipe's end: mission stops")
    start = spec.vehicle.start_m
    xs = [start[0]] + [s.x_m for s in result.steps]
    ys = [start[1]] + [s.y_m for s in result.steps]
    ax.plot(
        np.array(xs) * cm,
        np.array(ys) * cm,
        "-o",
        color="tab:blue",
        ms=3.5,
        lw=1.4,
        label="vehicle path",
    )
    out = [s for s in result.steps if not s.within_tolerance]
    if out:
        ax.plot(
            [s.x_m * cm for s in out],
            [s.y_m * cm for s in out],
            "x",
            color="tab:red",
            ms=7,
            mew=1.8,
            label="out of tolerance",
        )
    if result.images:
        ax.plot(
            [im.x_m * cm for im in result.images],
            [im.y_m * cm for im in result.images],
            "^",
            color="tab:orange",
            ms=8,
            mec="k",
            mew=0.6,
            label="image captured",
        )
    ax.set_aspect("equal")
    ax.set_xlim(-5, env.width_m * cm + 5)
    ax.set_ylim(-5, env.length_m * cm + 5)
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")
    if title is None:
        worst = result.summary.max_abs_drift_cm
        worst_txt = "n/a" if worst is None else f"{worst:.1f} cm"
        why = STOP_REASONS.get(result.stop_reason, result.stop_reason)
        title = f"{result.scenario} - {result.fis.split('/')[-1]}\nmax |drift| {worst_txt}, {why}"
    ax.set_title(title, fontsize=10)
    ax.legend(loc="best", fontsize=7, framealpha=0.8)
    ax.grid(alpha=0.25)
    return fig


def plot_missions(
    results: Sequence[MissionResult],
    *,
    titles: Sequence[str] | None = None,
    ncols: int | None = None,
) -> Any:
    """Several path plots side by side (e.g. untuned vs tuned, Figs. 9 and 10).

    Parameters
    ----------
    results
        The missions.
    titles
        One title per mission; ``None`` = the default titles.
    ncols
        Columns; ``None`` = all in one row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(results)
    cols = n if ncols is None else max(1, ncols)
    rows = int(np.ceil(n / cols)) if n else 1
    fig, axes = plt.subplots(
        rows, cols, figsize=(4.4 * cols, 5.2 * rows), layout="constrained", squeeze=False
    )
    for i, ax in enumerate(axes.flat):
        if i < n:
            plot_mission(results[i], ax=ax, title=None if titles is None else titles[i])
        else:
            ax.set_visible(False)
    return fig


def save_figure(fig: Figure, path: str | Path, *, dpi: int = 120) -> Path:
    """Write a figure to an image file and close it (frees matplotlib's memory).

    Parameters
    ----------
    fig
        The figure.
    path
        Where (the extension names the format: ``.png``, ``.pdf``, ...).
    dpi
        Resolution.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import matplotlib.pyplot as plt

    out = Path(path)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
