"""Seabed textures on the ground plane: sand (with ripples), mud, gravel, rock, seagrass, shell.

Every function draws on a float32 BGR canvas in [0, 1] of the ground plane
(before the camera's perspective) and returns the parameters it drew.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from pipetrack.synth.noise import fractal_noise

__all__ = ["SEABED_TYPES", "draw_seabed", "draw_seagrass"]

SEABED_TYPES = ("sand", "ripples", "mud", "gravel", "rock", "seagrass", "shell")

#: Base colours (BGR) of bare sediments before the water's colour cast.
_SEDIMENT_BGR = {
    "sand": (0.55, 0.68, 0.75),
    "ripples": (0.55, 0.66, 0.72),
    "mud": (0.40, 0.46, 0.50),
    "gravel": (0.48, 0.52, 0.55),
    "rock": (0.42, 0.46, 0.48),
    "seagrass": (0.30, 0.45, 0.40),
    "shell": (0.60, 0.66, 0.70),
}


def _jitter(
    rng: np.random.Generator, bgr: tuple[float, float, float], amount: float
) -> np.ndarray:
    base = np.asarray(bgr, np.float32)
    return np.clip(base * np.exp(rng.normal(0.0, amount, 3)).astype(np.float32), 0.02, 1.0)


def _ripples(rng: np.random.Generator, shape: tuple[int, int], wavelength_px: float) -> np.ndarray:
    """Sand ripples: warped, asymmetric bands in [-1, 1] (dark troughs negative)."""
    rows, cols = shape
    angle = rng.uniform(0, math.pi)
    yy, xx = np.mgrid[0:rows, 0:cols].astype(np.float32)
    warp = fractal_noise(rng, shape, cells=3, octaves=3) * rng.uniform(0.5, 2.5)
    phase = (xx * math.cos(angle) + yy * math.sin(angle)) * (2 * math.pi / wavelength_px) + warp
    wave = np.sin(phase + 0.5 * np.sin(phase))  # sharper crests, broad troughs
    return np.asarray(wave, np.float32)


def draw_seabed(
    rng: np.random.Generator, shape: tuple[int, int], *, kind: str, scale: float
) -> tuple[np.ndarray, dict[str, Any]]:
    """A seabed of type ``kind`` on a ground canvas of ``shape``.

    Parameters
    ----------
    rng
        The random generator.
    shape
        ``(rows, cols)`` of the ground canvas.
    kind
        One of :data:`SEABED_TYPES`.
    scale
        Ground pixels per image pixel near the camera (texture sizes follow it).

    Returns
    -------
    tuple
        float32 ``(rows, cols, 3)`` BGR image in [0, 1], and its parameters.
    """
    rows, cols = shape
    base = _jitter(rng, _SEDIMENT_BGR[kind], 0.25)
    brightness = float(rng.uniform(0.5, 1.3))
    img = np.empty((rows, cols, 3), np.float32)
    img[:] = base * brightness
    params: dict[str, Any] = {"kind": kind, "bgr": [round(float(v), 3) for v in base * brightness]}
    # multi-scale texture: coarse patches, medium mottling, fine grain
    amp = float(rng.uniform(0.04, 0.18))
    tex = (
        fractal_noise(rng, shape, cells=rng.uniform(2, 5), octaves=3) * amp
        + fractal_noise(rng, shape, cells=rng.uniform(12, 30), octaves=3) * amp * 0.6
        + rng.standard_normal(shape).astype(np.float32) * amp * 0.25
    )
    img *= (1.0 + tex)[..., None]
    params["texture_amp"] = round(amp, 3)
    hue = fractal_noise(rng, shape, cells=3, octaves=2)
    tint = rng.normal(0.0, 0.06, 3).astype(np.float32)
    img *= 1.0 + hue[..., None] * tint
    if kind == "ripples" or (kind == "sand" and rng.random() < 0.4):
        wavelength = float(rng.uniform(8, 40) * scale)
        depth = float(rng.uniform(0.1, 0.45))
        img *= (1.0 + depth * 0.5 * _ripples(rng, shape, wavelength))[..., None]
        params["ripples"] = {"wavelength_px": round(wavelength, 1), "depth": round(depth, 3)}
    if kind == "mud":
        n = int(rng.integers(0, 30))
        for _ in range(n):  # burrows and pits
            c = (int(rng.integers(0, cols)), int(rng.integers(0, rows)))
            cv2.circle(
                img, c, int(rng.integers(1, 4) * scale), tuple(float(v) for v in base * 0.5), -1
            )
    if kind in ("gravel", "shell"):
        n = int(rng.integers(200, 1200) / max(scale, 0.5))
        size = (1.0, 3.0) if kind == "shell" else (1.0, 5.0)
        for _ in range(n):
            c = (int(rng.integers(0, cols)), int(rng.integers(0, rows)))
            r = max(1, int(rng.uniform(*size) * scale))
            k = float(rng.uniform(0.5, 1.6)) if kind == "gravel" else float(rng.uniform(1.1, 1.8))
            colour = tuple(float(v) for v in np.clip(base * brightness * k, 0, 1))
            axes = (r, max(1, int(r * rng.uniform(0.5, 1.0))))
            cv2.ellipse(img, c, axes, float(rng.uniform(0, 180)), 0, 360, colour, -1)
        img = np.asarray(cv2.GaussianBlur(img, (0, 0), 0.6 * scale))
    if kind == "rock":
        bumps = fractal_noise(rng, shape, cells=rng.uniform(3, 8), octaves=4)
        gy, gx = np.gradient(bumps)
        light = float(rng.uniform(0, 2 * math.pi))
        shade = 1.0 + 2.5 * (gx * math.cos(light) + gy * math.sin(light)) / max(scale, 0.5)
        rockmask = (bumps > rng.uniform(-0.5, 0.5)).astype(np.float32)
        rockmask = np.asarray(cv2.GaussianBlur(rockmask, (0, 0), 1.5))
        img *= (1.0 + rockmask * (np.clip(shade, 0.4, 1.6) - 1.0) - 0.15 * (1 - rockmask))[
            ..., None
        ]
    if kind == "seagrass":
        params["seagrass"] = draw_seagrass(
            rng, img, density=float(rng.uniform(0.4, 1.0)), scale=scale
        )
    return np.clip(img, 0.0, 1.0), params


def draw_seagrass(
    rng: np.random.Generator,
    img: np.ndarray,
    *,
    density: float,
    scale: float,
    region: np.ndarray | None = None,
) -> dict[str, Any]:
    """Draw seagrass blades (thin curved strokes, dark and pale greens) on ``img`` in place.

    Parameters
    ----------
    rng
        The random generator.
    img
        float32 BGR canvas, modified in place.
    density
        In [0, 1]: share of the canvas covered by tufts.
    scale
        Ground pixels per image pixel near the camera.
    region
        Optional bool mask where tufts may root (``None``: anywhere).

    Returns
    -------
    dict
        The parameters drawn.
    """
    rows, cols = img.shape[:2]
    n = int(density * rows * cols / (18.0 * scale) ** 2 * 6)
    lean = float(rng.uniform(0, 2 * math.pi))
    lean_spread = float(rng.uniform(0.2, 1.2))
    dark = _jitter(rng, (0.15, 0.22, 0.2), 0.25)
    pale = _jitter(rng, (0.4, 0.5, 0.48), 0.25)
    length = float(rng.uniform(15, 90) * scale)
    for _ in range(n):
        r0, c0 = float(rng.uniform(0, rows)), float(rng.uniform(0, cols))
        if region is not None and not region[int(r0), int(c0)]:
            continue
        a = lean + rng.normal(0, lean_spread)
        curl = rng.normal(0, 0.08)
        seg = length * rng.uniform(0.4, 1.2) / 6
        pts = []
        r, c = r0, c0
        for _ in range(7):
            pts.append((c, r))
            r += seg * math.sin(a)
            c += seg * math.cos(a)
            a += curl
        t = float(rng.random())
        colour = tuple(float(v) for v in dark * (1 - t) + pale * t)
        thick = max(1, round(rng.uniform(0.6, 1.8) * scale))
        cv2.polylines(
            img, [np.round(np.asarray(pts)).astype(np.int32)], False, colour, thick, cv2.LINE_AA
        )
    return {"density": round(density, 3), "blades": n, "length_px": round(length, 1)}
