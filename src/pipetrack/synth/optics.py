"""Light, water and camera effects.

Lamps, caustics, veiling light, backscatter, marine snow, colour casts,
vignetting, white balance, blur, noise and JPEG artefacts.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from pipetrack.synth.noise import fractal_noise

__all__ = ["apply_camera", "apply_light", "apply_water"]


def apply_light(rng: np.random.Generator, img: np.ndarray) -> dict[str, Any]:
    """Lamp hot spots, an illumination gradient and sun caustics (in place)."""
    rows, cols = img.shape[:2]
    yy, xx = np.mgrid[0:rows, 0:cols].astype(np.float32)
    gain = np.ones((rows, cols), np.float32)
    params: dict[str, Any] = {}
    n_lamps = int(rng.choice([0, 1, 1, 2]))
    for _ in range(n_lamps):
        cy, cx = rng.uniform(0.2, 1.1) * rows, rng.uniform(-0.1, 1.1) * cols
        s = rng.uniform(0.15, 0.6) * cols
        gain += rng.uniform(0.2, 0.8) * np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * s * s))
    params["lamps"] = n_lamps
    a = rng.uniform(0, 2 * math.pi)
    grad = ((xx / cols - 0.5) * math.cos(a) + (yy / rows - 0.5) * math.sin(a)) * rng.uniform(
        0, 0.8
    )
    gain *= np.exp(grad)
    if rng.random() < 0.12:
        ridge = 1 - np.abs(fractal_noise(rng, (rows, cols), cells=rng.uniform(5, 12), octaves=2))
        caustic = np.clip(ridge, 0, None) ** 6 * rng.uniform(0.15, 0.5)
        gain *= 1 + caustic
        params["caustics"] = True
    img *= gain[..., None]
    return params


def apply_water(
    rng: np.random.Generator, img: np.ndarray, range_rel: np.ndarray
) -> dict[str, Any]:
    """Attenuation towards the veiling light with range, backscatter and marine snow (in place).

    ``range_rel`` is the range relative to the nearest row (1 at the bottom
    of a nadir view, growing towards the top of an oblique one), per pixel.
    """
    rows, cols = img.shape[:2]
    # veiling light: blue-green, sometimes yellow-green (turbid coastal)
    hue = rng.random()
    if hue < 0.75:  # blue to green-blue
        b = rng.uniform(0.35, 0.85)
        veil = np.array([b, b * rng.uniform(0.7, 1.3), rng.uniform(0.0, 0.3) * b])
    elif hue < 0.9:  # yellow-green, turbid
        veil = np.array([rng.uniform(0.25, 0.5), rng.uniform(0.5, 0.8), rng.uniform(0.3, 0.55)])
    else:
        veil = np.full(3, rng.uniform(0.3, 0.6)) * np.exp(rng.normal(0, 0.1, 3))
    veil *= rng.uniform(0.5, 1.2)
    # per-channel attenuation: red fades first
    beta = np.array([rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.5), rng.uniform(0.8, 2.5)])
    beta *= rng.uniform(0.5, 1.5)
    t = np.exp(-beta[None, None, :] * range_rel[..., None] * 1.2).astype(np.float32)
    img[:] = img * t + veil[None, None, :].astype(np.float32) * (1 - t)
    # backscatter: low-frequency haze
    haze = np.clip(fractal_noise(rng, (rows, cols), cells=2, octaves=2) * 0.5 + 0.5, 0, 1)
    img += (haze * rng.uniform(0, 0.15))[..., None] * veil[None, None, :].astype(np.float32)
    # marine snow
    n_snow = int(rng.choice(np.array([0, rng.integers(0, 60), rng.integers(50, 400)])))
    snow = np.zeros((rows, cols), np.float32)
    for _ in range(n_snow):
        c = (int(rng.integers(0, cols)), int(rng.integers(0, rows)))
        cv2.circle(snow, c, int(rng.choice([0, 0, 1, 1, 2])), float(rng.uniform(0.2, 1.0)), -1)
    if n_snow:
        snow = np.asarray(cv2.GaussianBlur(snow, (0, 0), rng.uniform(0.5, 1.2)))
        img += snow[..., None] * 0.6
    return {
        "veil_bgr": [round(float(v), 3) for v in veil],
        "beta": [round(float(v), 3) for v in beta],
        "snow": n_snow,
    }


def apply_camera(rng: np.random.Generator, img: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
    """Vignetting, white balance, blur, noise and JPEG; returns BGR uint8 and the parameters."""
    rows, cols = img.shape[:2]
    yy, xx = np.mgrid[0:rows, 0:cols].astype(np.float32)
    r2 = ((xx - cols / 2) / (cols / 2)) ** 2 + ((yy - rows / 2) / (rows / 2)) ** 2
    vig = float(rng.choice([0.0, rng.uniform(0.1, 0.6), rng.uniform(0.5, 0.95)]))
    img *= (1 - vig * np.clip(r2 / 2, 0, 1) ** rng.uniform(1, 3))[..., None]
    wb = np.exp(rng.normal(0, 0.1, 3)).astype(np.float32)
    exposure = float(np.exp(rng.normal(0, 0.2)))
    img *= wb[None, None, :] * exposure
    gamma = float(rng.uniform(0.7, 1.4))
    img[:] = (np.tanh(np.clip(img, 0, None) * 1.2) / math.tanh(1.2)) ** gamma  # soft highlights
    params: dict[str, Any] = {"vignetting": round(vig, 3), "wb": [round(float(v), 3) for v in wb]}
    if rng.random() < 0.6:
        sigma = float(rng.uniform(0.3, 2.0))
        img[:] = cv2.GaussianBlur(img, (0, 0), sigma)
        params["blur_sigma"] = round(sigma, 2)
    if rng.random() < 0.2:
        k = int(rng.integers(3, 9))
        kern = np.zeros((k, k), np.float32)
        cv2.line(kern, (0, int(rng.integers(0, k))), (k - 1, int(rng.integers(0, k))), 1.0, 1)
        img[:] = cv2.filter2D(img, -1, kern / kern.sum())
        params["motion_px"] = k
    noise = float(rng.uniform(0.0, 0.05))
    img += rng.normal(0, noise, img.shape).astype(np.float32)
    out = np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)
    params["noise"] = round(noise, 3)
    if rng.random() < 0.6:
        quality = int(rng.integers(15, 90))
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, quality])
        if ok:
            out = np.asarray(cv2.imdecode(buf, cv2.IMREAD_COLOR))
        params["jpeg_quality"] = quality
    return out, params
