"""Multi-scale value noise (octaves of smoothly interpolated random grids)."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["fractal_noise"]


def fractal_noise(
    rng: np.random.Generator,
    shape: tuple[int, int],
    *,
    cells: float = 4.0,
    octaves: int = 4,
    persistence: float = 0.5,
) -> np.ndarray:
    """Fractal value noise of zero mean and unit standard deviation.

    Parameters
    ----------
    rng
        The random generator (consumed).
    shape
        ``(rows, cols)`` of the result.
    cells
        Grid cells across the longer side at the coarsest octave.
    octaves
        Number of octaves; each doubles the frequency.
    persistence
        Amplitude ratio between successive octaves.

    Returns
    -------
    numpy.ndarray
        float32 ``shape``.
    """
    rows, cols = shape
    longest = max(rows, cols)
    out = np.zeros(shape, np.float32)
    amp = 1.0
    for octave in range(octaves):
        n = cells * 2.0**octave
        grid_r = max(2, round(n * rows / longest) + 2)
        grid_c = max(2, round(n * cols / longest) + 2)
        grid = rng.standard_normal((grid_r, grid_c)).astype(np.float32)
        out += amp * np.asarray(cv2.resize(grid, (cols, rows), interpolation=cv2.INTER_CUBIC))
        amp *= persistence
    std = float(out.std())
    return (out - float(out.mean())) / (std if std > 1e-6 else 1.0)
