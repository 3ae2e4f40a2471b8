"""Figures of a closed-loop run through MAVLink (``pipetrack vehicle-sim``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from pipetrack.vehicle.simulated import ClosedLoopResult

__all__ = ["plot_closed_loop"]


def plot_closed_loop(result: ClosedLoopResult, *, pipe_xy_m: Any = None) -> Figure:
    """The vehicle's path over the pipe (from above) and its drift along the pipe.

    Parameters
    ----------
    result
        The run.
    pipe_xy_m
        ``(n, 2)`` centreline points to draw under the path, or ``None``.

    Returns
    -------
    matplotlib.figure.Figure
        Left: x (cm) against y (m), pipe and vehicle; right: drift (cm)
        against y with the tolerance band.
    """
    import matplotlib.pyplot as plt
    import numpy as np

    moving = result.moving() or result.track
    x = np.array([p.x_m for p in moving])
    y = np.array([p.y_m for p in moving])
    drift = np.array([p.drift_cm for p in moving])
    fig, (ax_path, ax_drift) = plt.subplots(1, 2, figsize=(10, 5), constrained_layout=True)
    if pipe_xy_m is not None:
        pipe = np.asarray(pipe_xy_m, dtype=float)
        ax_path.plot(100 * pipe[:, 0], pipe[:, 1], color="0.4", lw=4, alpha=0.6, label="pipe")
    ax_path.plot(100 * x, y, color="tab:blue", lw=1.5, label="vehicle")
    if x.size:  # at least +-15 cm around the path: a straight run is not a zoomed wiggle
        mid, half = 50 * (x.min() + x.max()), max(15.0, 60 * (x.max() - x.min()))
        lo, hi = ax_path.get_xlim()
        ax_path.set_xlim(min(lo, mid - half), max(hi, mid + half))
    ax_path.set_xlabel("x (cm)")
    ax_path.set_ylabel("y (m)")
    ax_path.set_title(f"{result.scenario}: path through MAVLink")
    ax_path.legend(loc="best")
    tol = result.tolerance_cm
    ax_drift.axhspan(-tol, tol, color="tab:green", alpha=0.12, label=f"+-{tol:g} cm")
    ax_drift.plot(y, drift, color="tab:blue", lw=1.2, label="drift")
    ax_drift.axhline(0, color="0.5", lw=0.8)
    ax_drift.set_xlabel("y (m)")
    ax_drift.set_ylabel("drift (cm)")
    summary = result.summary()
    ax_drift.set_title(f"max |drift| {summary['max_abs_drift_cm']} cm ({summary['stop_reason']})")
    ax_drift.legend(loc="best")
    return fig
