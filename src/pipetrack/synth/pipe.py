"""A pipe or cable on the ground plane: path, cylinder shading, surface, joints, burial."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from pipetrack.synth.noise import fractal_noise, speckle

__all__ = ["SURFACES", "draw_pipe", "pipe_path", "surface_colour"]

SURFACES = ("steel", "coated", "concrete", "fouled", "cable")


def pipe_path(rng: np.random.Generator, shape: tuple[int, int], *, curved: bool) -> np.ndarray:
    """A dense centreline (n, 2) of ``(x, y)`` ground pixels crossing the canvas.

    A quadratic Bezier through a point near the canvas centre, at a random
    angle (mostly along the canvas's rows, i.e. along the vehicle's track),
    extended well beyond the canvas on both sides.
    """
    rows, cols = shape
    centre = np.array([cols * rng.uniform(0.2, 0.8), rows * rng.uniform(0.25, 0.85)])
    angle = math.pi / 2 + rng.normal(0, 0.35) if rng.random() < 0.5 else rng.uniform(0, math.pi)
    direction = np.array([math.cos(angle), math.sin(angle)])
    normal = np.array([-direction[1], direction[0]])
    half = 1.5 * max(rows, cols)
    bend = rng.normal(0, 0.25) * max(rows, cols) if curved else 0.0
    p0 = centre - half * direction
    p2 = centre + half * direction
    p1 = centre + 2 * bend * normal
    t = np.linspace(0, 1, 400)[:, None]
    out: np.ndarray = (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t**2 * p2
    return out


def _signed_offset(path: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Signed distance (ground pixels) of every pixel from the centreline."""
    rows, cols = shape
    line = np.full(shape, 255, np.uint8)
    pts = np.round(path).astype(np.int32)
    cv2.polylines(line, [pts], False, 0, 1)
    dist = np.asarray(cv2.distanceTransform(line, cv2.DIST_L2, 5), np.float32)
    # one side: the polygon between the curve and a far offset on its left
    d = path[-1] - path[0]
    normal = np.array([-d[1], d[0]]) / (np.linalg.norm(d) + 1e-9)
    far = 4 * max(rows, cols)
    poly = np.concatenate([path, path[::-1] + far * normal])
    side = np.zeros(shape, np.uint8)
    cv2.fillPoly(side, [np.round(poly).astype(np.int32)], 1)
    return np.where(side > 0, dist, -dist)


def surface_colour(rng: np.random.Generator, surface: str, seabed_mean: np.ndarray) -> np.ndarray:
    """Base BGR colour of the pipe: lighter or darker than the seabed, often barely.

    Parameters
    ----------
    rng
        The random generator.
    surface
        One of :data:`SURFACES`.
    seabed_mean
        Mean BGR colour of the seabed around the pipe.

    Returns
    -------
    numpy.ndarray
        float32 BGR in [0.03, 1].
    """
    if surface == "fouled":
        colour = seabed_mean * np.exp(rng.normal(0.25, 0.3)) * np.exp(rng.normal(0, 0.08, 3))
    elif surface == "concrete":
        colour = np.full(3, rng.uniform(0.35, 0.8)) * np.exp(rng.normal(0, 0.05, 3))
    elif surface == "coated":
        palette = [(0.1, 0.1, 0.1), (0.15, 0.45, 0.7), (0.2, 0.5, 0.35), (0.55, 0.55, 0.55)]
        colour = np.asarray(palette[int(rng.integers(len(palette)))]) * np.exp(
            rng.normal(0, 0.2, 3)
        )
    elif surface == "cable":
        palette = [(0.15, 0.45, 0.85), (0.1, 0.7, 0.9), (0.08, 0.08, 0.08), (0.6, 0.6, 0.6)]
        colour = np.asarray(palette[int(rng.integers(len(palette)))]) * np.exp(
            rng.normal(0, 0.2, 3)
        )
    else:  # bare steel
        colour = np.full(3, rng.uniform(0.2, 0.6)) * np.exp(rng.normal(0, 0.08, 3))
    # pull towards the seabed so contrast is often small (at most halfway:
    # beyond that the pipe is invisible and its mask a wrong label)
    pull = float(rng.uniform(0.0, 0.5))
    out: np.ndarray = (1 - pull) * colour + pull * seabed_mean * np.exp(rng.normal(0, 0.2))
    result: np.ndarray = np.clip(out, 0.03, 1.0).astype(np.float32)
    return result


def draw_pipe(  # over 80 lines: a flat drawing of the pipe in layer order
    rng: np.random.Generator,
    img: np.ndarray,
    path: np.ndarray,
    *,
    width_px: float,
    surface: str,
    scale: float,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Draw the pipe on ``img`` (float32 BGR ground canvas) in place.

    Parameters
    ----------
    rng
        The random generator.
    img
        The ground canvas, modified in place.
    path
        Centreline from :func:`pipe_path`.
    width_px
        Diameter in ground pixels.
    surface
        One of :data:`SURFACES`.
    scale
        Ground pixels per image pixel near the camera.

    Returns
    -------
    tuple
        float32 coverage in [0, 1] of the visible pipe (burial removed), and
        the parameters drawn.
    """
    shape = img.shape[:2]
    radius = width_px / 2
    u = np.clip(_signed_offset(path, shape), -1e4, 1e4) / radius  # -1..1 across the pipe
    inside = np.abs(u) < 1.0
    coverage = np.clip((1.0 - np.abs(u)) * radius + 0.5, 0.0, 1.0).astype(np.float32)
    seabed_mean = img.reshape(-1, 3).mean(axis=0)
    colour = surface_colour(rng, surface, seabed_mean)
    # cylinder shading: a light from above at an angle, ambient term
    light = float(rng.normal(0, 0.6))
    ambient = float(rng.uniform(0.35, 0.8))
    uc = np.clip(u, -0.999, 0.999)
    nz = np.sqrt(1 - uc**2)
    shade = ambient + (1 - ambient) * np.clip(uc * math.sin(light) + nz * math.cos(light), 0, 1)
    params: dict[str, Any] = {
        "surface": surface,
        "width_px": round(float(width_px), 2),
        "bgr": [round(float(v), 3) for v in colour],
        "light_rad": round(light, 3),
        "ambient": round(ambient, 3),
    }
    pipe = colour[None, None, :] * shade[..., None]
    if surface in ("fouled", "concrete") or rng.random() < 0.3:
        amp = {"fouled": 0.35, "concrete": 0.12}.get(surface, 0.08) * float(rng.uniform(0.5, 1.5))
        if surface == "fouled" and rng.random() < 0.6:  # fine pale speckle of hydroids, silt
            tex = speckle(rng, shape, grain_px=float(rng.uniform(0.5, 1.5)) * max(scale, 0.5))
            params["speckle"] = True
        else:
            tex = fractal_noise(rng, shape, cells=rng.uniform(20, 60) / max(scale, 0.5), octaves=3)
            tex += 0.5 * rng.standard_normal(shape).astype(np.float32)
        pipe = pipe * (1.0 + amp * tex)[..., None]
        params["texture_amp"] = round(amp, 3)
    if surface == "fouled":  # growth patches of another colour
        growth = np.clip(fractal_noise(rng, shape, cells=rng.uniform(6, 20), octaves=3), 0, None)
        tint = np.exp(rng.normal(0.1, 0.25, 3)).astype(np.float32)
        pipe = pipe * (1 + (tint - 1)[None, None, :] * np.clip(growth, 0, 1)[..., None])
    if surface == "steel" and rng.random() < 0.5:  # specular streak
        spec = np.exp(-(((uc - rng.uniform(-0.5, 0.5)) / 0.12) ** 2)) * rng.uniform(0.1, 0.5)
        pipe = pipe + spec[..., None]
    # field joints and anodes: bands across the pipe at a regular pitch
    if surface != "cable" and rng.random() < 0.5:
        pitch = float(rng.uniform(3, 12) * width_px)
        band_w = float(rng.uniform(0.1, 0.5) * width_px)
        k = np.exp(rng.normal(0, 0.4)) * np.exp(rng.normal(0, 0.1, 3))
        seg = np.diff(path, axis=0)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        bands = np.zeros(shape, np.uint8)
        for s in np.arange(rng.uniform(0, pitch), arc[-1], pitch):
            i = int(np.searchsorted(arc, s))
            i = min(max(i, 1), len(path) - 1)
            d = path[i] - path[i - 1]
            d = d / (np.linalg.norm(d) + 1e-9)
            n = np.array([-d[1], d[0]]) * width_px
            a = np.round(path[i] - n).astype(int)
            b = np.round(path[i] + n).astype(int)
            cv2.line(bands, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, max(1, int(band_w)))
        pipe = np.where(bands[..., None] > 0, pipe * k.astype(np.float32), pipe)
        params["joints"] = {"pitch_px": round(pitch, 1), "band_px": round(band_w, 1)}
    # burial: sediment covers one side to a depth that wanders; sometimes fully
    visible = coverage.copy()
    if rng.random() < 0.35:
        depth = float(rng.uniform(0.1, 1.2))
        wander = fractal_noise(rng, shape, cells=rng.uniform(2, 6), octaves=2)
        level = -1.0 + depth * (1.0 + 0.6 * wander)
        side = 1.0 if rng.random() < 0.5 else -1.0
        visible *= np.clip((side * u - level) * radius * 0.5, 0.0, 1.0)
        params["burial"] = round(depth, 3)
    pipe = np.clip(pipe, 0.0, 1.0)
    alpha = visible[..., None]
    img[:] = img * (1 - alpha) + pipe * alpha
    # a faint scour shadow or sediment rim along the pipe
    if rng.random() < 0.5:
        gap = np.clip((np.abs(u) - 1.0) * radius / max(2.0, 0.3 * radius), -8.0, 8.0)
        rim = np.exp(-(gap**2))
        rim = np.where(inside, 0.0, rim).astype(np.float32)
        k_rim = float(rng.uniform(-0.3, 0.15))
        img[:] = np.clip(img * (1 + k_rim * rim[..., None]), 0, 1)
    return visible, params
