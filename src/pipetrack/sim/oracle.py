"""Perfect perception, for analysis: where the pipe truly is on each step row.

A mission flown with an oracle (``run_mission(..., oracle=...)``) replaces
what perception measured by what the simulator knows, so a study can tell
the errors of perception from those of steering:

``"off"`` (default)
    perception as it is;
``"positions"``
    in every segment perception sees, ``x5`` and ``x6`` become the true
    position of the pipe on that segment's step row (where the centreline
    crosses the row ``k * step_m`` ahead of the capture pose, as a fraction
    of the picture's width there); which segments are seen, and the areas
    ``x1..x4``, stay perception's;
``"full"``
    the same, and every segment whose step row the centreline crosses inside
    the picture is seen (a buried stretch too: the oracle knows the pipe),
    every other segment is not; areas stay perception's (0 in a segment it
    did not see).

The true position is ``0.5 + lateral / (2 w_k)``, with ``w_k`` half the
seabed width the camera sees on row ``k``: the set point that names it in
``"lateral"`` mode is ``180`` times it, so the direct map
``s = 90 (x5 + x6)`` steers exactly onto the pipe. With ``segmentation =
"steps"`` this is what the mean of ``x5`` and ``x6`` estimates
(:func:`pipetrack.vision.step_segments`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import ConfigError

__all__ = [
    "ORACLE_MODES",
    "OracleMode",
    "apply_oracle",
    "check_oracle",
    "pipe_laterals",
    "true_positions",
]

FloatArray = npt.NDArray[np.float64]
OracleMode = Literal["off", "positions", "full"]
#: The oracle modes, in order of how much they replace.
ORACLE_MODES: tuple[str, ...] = ("off", "positions", "full")


def check_oracle(mode: object) -> OracleMode:
    """``mode`` if it is an oracle mode, else a :class:`ConfigError` naming the choices."""
    expected = "one of " + ", ".join(ORACLE_MODES)
    checked: str = _checks.choice("oracle", mode, ORACLE_MODES, expected=expected)
    return checked  # type: ignore[return-value] # one of the modes


def pipe_laterals(
    points_m: FloatArray,
    capture_xy_m: tuple[float, float],
    heading_deg: float,
    step_m: float,
    n_rows: int,
) -> FloatArray:
    """Lateral position of the pipe on each of the rows ahead of a capture pose.

    Row ``k`` (1-based) is the line ``k * step_m`` ahead of the capture
    position, across the capture heading. Where the centreline crosses a row
    more than once, the crossing nearest the previous row's is taken (the
    first row: nearest the vehicle).

    Parameters
    ----------
    points_m
        ``(n, 2)`` centreline points (world x, y).
    capture_xy_m
        Capture position.
    heading_deg
        Capture heading (0 = +y, positive to the right).
    step_m
        Row spacing.
    n_rows
        Rows.

    Returns
    -------
    numpy.ndarray
        Shape (n_rows,): metres to the right of the capture axis, NaN where
        the pipe does not cross that row.
    """
    psi = math.radians(heading_deg)
    fwd = np.array([math.sin(psi), math.cos(psi)])
    right = np.array([math.cos(psi), -math.sin(psi)])
    rel = np.asarray(points_m, dtype=np.float64) - np.asarray(capture_xy_m, dtype=np.float64)
    f = rel @ fwd
    lat = rel @ right
    out = np.full(n_rows, np.nan)
    previous = 0.0
    f0, f1 = f[:-1], f[1:]
    for k in range(1, n_rows + 1):
        d = k * step_m
        hit = (np.minimum(f0, f1) <= d) & (d <= np.maximum(f0, f1)) & (f0 != f1)
        if not np.any(hit):
            continue
        idx = np.flatnonzero(hit)
        t = (d - f0[idx]) / (f1[idx] - f0[idx])
        cand = lat[idx] + t * (lat[idx + 1] - lat[idx])
        previous = float(cand[np.argmin(np.abs(cand - previous))])
        out[k - 1] = previous
    return out


def true_positions(
    points_m: FloatArray,
    capture_xy_m: tuple[float, float],
    heading_deg: float,
    *,
    step_m: float,
    half_widths_m: FloatArray,
) -> FloatArray:
    """The pipe's true position on each step row, as a fraction of the picture's width.

    Parameters
    ----------
    points_m, capture_xy_m, heading_deg, step_m
        As for :func:`pipe_laterals`.
    half_widths_m
        Shape (n,): half the seabed width the camera sees on each row
        (:meth:`pipetrack.sim.CameraModel.ground_half_width_m` of ``k * step_m``).

    Returns
    -------
    numpy.ndarray
        Shape (n,): ``0.5 + lateral / (2 w_k)`` (0 = the picture's left edge,
        1 = its right edge; outside [0, 1] when the pipe crosses the row
        outside the picture), NaN where it does not cross the row.
    """
    w = np.asarray(half_widths_m, dtype=np.float64)
    lat = pipe_laterals(points_m, capture_xy_m, heading_deg, step_m, w.shape[0])
    out: FloatArray = 0.5 + lat / (2.0 * w)
    return out


def apply_oracle(perception: Any, truth: FloatArray, *, mode: OracleMode) -> Any:
    """Perception with its positions (and in ``"full"`` mode its visibility) made exact.

    Parameters
    ----------
    perception
        A :class:`pipetrack.vision.Perception` (a frozen dataclass with
        ``features`` (n, 6), ``visible`` (n,), ``status`` and ``reason``).
    truth
        Shape (n,): :func:`true_positions` of its segments.
    mode
        ``"off"`` (returns ``perception`` itself), ``"positions"`` or
        ``"full"`` (module docstring).

    Returns
    -------
    Perception
        A copy with the replaced values and reason ``"oracle: <mode>"``; in
        ``"full"`` mode the status is ``"found"`` when a segment is seen and
        ``"lost"`` when none is, in ``"positions"`` mode perception's.

    Raises
    ------
    ConfigError
        An unknown mode, or ``truth`` of the wrong length.
    """
    mode = check_oracle(mode)
    if mode == "off":
        return perception
    features = np.array(perception.features, dtype=np.float64)
    visible = np.array(perception.visible, dtype=bool)
    truth = np.asarray(truth, dtype=np.float64)
    if truth.shape != visible.shape:
        raise ConfigError(
            f"oracle: {truth.shape[0]} true positions for {visible.shape[0]} segments"
        )
    crosses = np.isfinite(truth)
    in_picture = crosses & (truth >= 0.0) & (truth <= 1.0)
    if mode == "full":
        visible = in_picture
    exact = visible & crosses
    features[exact, 4] = features[exact, 5] = np.clip(truth[exact], 0.0, 1.0)
    features.setflags(write=False)
    visible.setflags(write=False)
    status = perception.status
    if mode == "full":
        status = "found" if visible.any() else "lost"
    return dataclasses.replace(
        perception,
        features=features,
        visible=visible,
        status=status,
        reason=f"oracle: {mode}",
    )
