"""Multi-scale value noise (octaves of smoothly interpolated random grids) and fouling speckle."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["fractal_noise", "speckle"]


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


def speckle(rng: np.random.Generator, shape: tuple[int, int], *, grain_px: float) -> np.ndarray:
    """Fine fouling texture of zero mean, unit deviation: grains, fibres and bright tufts.

    Parameters
    ----------
    rng
        The random generator.
    shape
        ``(rows, cols)`` of the texture; the fibres run along the columns.
    grain_px
        Size of a grain in pixels (about 1 near the camera).

    Returns
    -------
    numpy.ndarray
        float32 ``shape``.
    """
    g = max(0.3, grain_px)
    grains = np.asarray(cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), g))
    white = rng.standard_normal(shape).astype(np.float32)
    fibres = np.asarray(cv2.GaussianBlur(white, (0, 0), sigmaX=3 * g, sigmaY=0.6 * g))
    tufts = (rng.random(shape) < rng.uniform(0.01, 0.06)).astype(np.float32)
    tufts = np.asarray(cv2.GaussianBlur(tufts, (0, 0), 1.2 * g))
    out = grains / (grains.std() + 1e-6) + rng.uniform(0.3, 1.0) * fibres / (fibres.std() + 1e-6)
    out += rng.uniform(0.5, 2.0) * tufts / (tufts.std() + 1e-6)
    return np.asarray((out - out.mean()) / (out.std() + 1e-6), np.float32)
