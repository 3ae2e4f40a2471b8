"""Plots of tuning runs: the convergence of CMA-ES.

matplotlib is imported inside the functions (Agg backend), so importing this
module is cheap and never opens a display.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["plot_convergence", "save_convergence"]


def _get(rec: Any, key: str) -> Any:
    return rec.get(key) if isinstance(rec, Mapping) else getattr(rec, key, None)


def _series(history: Sequence[Any], key: str) -> list[float]:
    out = []
    for rec in history:
        value = _get(rec, key)
        out.append(math.nan if value is None else float(value))
    return out


def plot_convergence(
    history: Sequence[Any],
    *,
    ax: Any = None,
    title: str | None = None,
    log_scale: bool = True,
) -> Any:
    """Cost against generation: best so far, generation best and median, and sigma.

    With a selection suite, also each generation best's selection cost and
    the lowest so far (the candidate the run returns).

    Parameters
    ----------
    history
        :class:`~pipetrack.tuning.cmaes.GenerationRecord` objects, or their
        ``to_dict()`` forms (as in a report's ``history``), generation 0 first.
    ax
        Axes to draw on; ``None`` makes a new figure.
    title
        Axes title; ``None`` = "Tuning convergence".
    log_scale
        Logarithmic cost axis when the costs span more than a factor 20
        (and are all > 0).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
    else:
        fig = ax.figure
    gens = _series(history, "generation")
    best = _series(history, "best_so_far")
    gen_best = _series(history, "best_cost")
    median = _series(history, "median_cost")
    sigma = _series(history, "sigma")
    ax.plot(gens, best, "-", color="C0", lw=2.0, label="best so far")
    ax.plot(gens, gen_best, "o", color="C0", ms=3.5, alpha=0.6, label="generation best")
    ax.plot(gens, median, "--", color="C1", lw=1.2, label="generation median")
    values = best + gen_best + median
    if any(_get(rec, "selection_cost") is not None for rec in history):
        sel = _series(history, "selection_cost")
        ax.plot(gens, sel, "s", color="C3", ms=3.0, alpha=0.7, label="its selection cost")
        picked = _series(history, "selected_so_far")
        ax.plot(gens, picked, "-", color="C3", lw=1.6, label="selected so far (the result)")
        values = values + sel + picked
    values = [v for v in values if math.isfinite(v)]
    low, high = min(values, default=0.0), max(values, default=0.0)
    if log_scale and low > 0.0 and high / low > 20.0:
        ax.set_yscale("log")
    ax.set_xlabel("generation (0 = the starting system)")
    ax.set_ylabel("cost (lower is better)")
    ax.set_title(title or "Tuning convergence")
    ax.grid(True, alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(gens, sigma, ":", color="C2", lw=1.2, label="CMA-ES sigma")
    ax2.set_ylabel("sigma (normalised units)", color="C2")
    ax2.tick_params(axis="y", colors="C2")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=8)
    return fig


def save_convergence(
    history: Sequence[Any], path: str | Path, *, title: str | None = None
) -> Path:
    """Draw :func:`plot_convergence` and write it as a PNG.

    Parameters
    ----------
    history
        As for :func:`plot_convergence`.
    path
        Destination PNG.
    title
        Axes title.

    Returns
    -------
    pathlib.Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plot_convergence(history, title=title)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
