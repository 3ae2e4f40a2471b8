"""Things in view that are not the pipe: ropes, fish, divers, shadows, housings, text, bars.

Each draws on a float32 BGR image in [0, 1] in place and returns an
occlusion mask (bool: pixels that hide the pipe) where it hides anything.
"""

from __future__ import annotations

import math
import string

import cv2
import numpy as np

from pipetrack.synth.noise import fractal_noise

__all__ = [
    "draw_diver",
    "draw_fish",
    "draw_housing",
    "draw_letterbox",
    "draw_osd_text",
    "draw_rope",
    "draw_shadow",
]


def _colour(rng: np.random.Generator, mean: np.ndarray, spread: float) -> tuple[float, ...]:
    return tuple(float(v) for v in np.clip(mean * np.exp(rng.normal(0, spread, 3)), 0, 1))


def draw_rope(rng: np.random.Generator, img: np.ndarray) -> None:
    """A slack rope or loose cable: a wiggly thin curve, lighter or darker (no occlusion)."""
    rows, cols = img.shape[:2]
    n = int(rng.integers(4, 9))
    xs = np.sort(rng.uniform(-0.1, 1.1, n)) * cols
    ys = rng.uniform(0, rows, n)
    if rng.random() < 0.5:
        xs, ys = rng.uniform(0, cols, n), np.sort(rng.uniform(-0.1, 1.1, n)) * rows
    t = np.linspace(0, n - 1, 80)
    pts = np.stack([np.interp(t, np.arange(n), xs), np.interp(t, np.arange(n), ys)], 1)
    pts = np.asarray(cv2.GaussianBlur(pts.astype(np.float32), (1, 9), 0)).reshape(-1, 2)
    mean = img.reshape(-1, 3).mean(0) * float(np.exp(rng.normal(0, 0.6)))
    cv2.polylines(img, [np.round(pts).astype(np.int32)], False, _colour(rng, mean, 0.2),
                  int(rng.integers(1, 4)), cv2.LINE_AA)  # fmt: skip


def draw_fish(rng: np.random.Generator, img: np.ndarray, occl: np.ndarray) -> None:
    """A fish: an ellipse with a tail, silvery or dark."""
    rows, cols = img.shape[:2]
    length = rng.uniform(6, 40)
    c = (float(rng.uniform(0, cols)), float(rng.uniform(0, rows)))
    angle = float(rng.uniform(0, 360))
    mean = img.reshape(-1, 3).mean(0) * float(np.exp(rng.normal(0, 0.5)))
    colour = _colour(rng, mean, 0.15)
    body = np.zeros(img.shape[:2], np.uint8)
    axes = (max(1, int(length / 2)), max(1, int(length * rng.uniform(0.15, 0.3))))
    cv2.ellipse(body, (int(c[0]), int(c[1])), axes, angle, 0, 360, 1, -1)
    a = math.radians(angle)
    tail = np.array([c[0] - math.cos(a) * length * 0.5, c[1] - math.sin(a) * length * 0.5])
    n = np.array([-math.sin(a), math.cos(a)]) * length * 0.2
    back = tail - np.array([math.cos(a), math.sin(a)]) * length * 0.25
    tri = np.round(np.array([tail, back + n, back - n])).astype(np.int32)
    cv2.fillPoly(body, [tri], 1)
    sel = body > 0
    img[sel] = colour
    occl |= sel


def draw_diver(rng: np.random.Generator, img: np.ndarray, occl: np.ndarray) -> None:
    """A diver-like figure: dark torso and limbs, a pale tank or mask, large."""
    rows, cols = img.shape[:2]
    size = rng.uniform(0.2, 0.6) * rows
    c = np.array([rng.uniform(0, cols), rng.uniform(0, rows)])
    a = rng.uniform(0, math.pi)
    d = np.array([math.cos(a), math.sin(a)])
    body = np.zeros(img.shape[:2], np.uint8)

    def p(v: np.ndarray) -> tuple[int, int]:
        return int(v[0]), int(v[1])

    cv2.ellipse(body, p(c), (int(size * 0.35), int(size * 0.13)), math.degrees(a), 0, 360, 1, -1)
    for sgn in (-1, 1):
        n = np.array([-d[1], d[0]]) * sgn
        cv2.line(body, p(c - d * size * 0.3), p(c - d * size * 0.7 + n * size * 0.15), 1,
                 max(2, int(size * 0.08)))  # fmt: skip
        cv2.line(body, p(c + d * size * 0.2), p(c + d * size * 0.3 + n * size * 0.35), 1,
                 max(2, int(size * 0.06)))  # fmt: skip
    cv2.circle(body, p(c + d * size * 0.42), max(2, int(size * 0.09)), 1, -1)
    sel = body > 0
    dark = np.asarray(_colour(rng, np.array([0.08, 0.09, 0.1]), 0.3), np.float32)
    shade = 1 + 0.3 * fractal_noise(rng, img.shape[:2], cells=8, octaves=2)
    img[sel] = np.clip(dark[None, :] * shade[sel][:, None], 0, 1)
    if rng.random() < 0.7:
        tank = np.zeros_like(body)
        cv2.ellipse(
            tank, p(c), (int(size * 0.2), int(size * 0.05)), math.degrees(a), 0, 360, 1, -1
        )
        img[tank > 0] = _colour(rng, np.array([0.6, 0.65, 0.7]), 0.2)
    occl |= sel


def draw_shadow(rng: np.random.Generator, img: np.ndarray) -> None:
    """A soft dark shadow (a vehicle's, a rock's), often elongated (no occlusion)."""
    rows, cols = img.shape[:2]
    blob = np.zeros((rows, cols), np.float32)
    axes = (int(rng.uniform(0.05, 0.5) * cols), int(rng.uniform(0.03, 0.3) * rows))
    cv2.ellipse(blob, (int(rng.uniform(0, cols)), int(rng.uniform(0, rows))), axes,
                float(rng.uniform(0, 180)), 0, 360, 1.0, -1)  # fmt: skip
    blob = np.asarray(cv2.GaussianBlur(blob, (0, 0), rng.uniform(3, 20)))
    img *= (1 - rng.uniform(0.2, 0.6) * blob)[..., None]


def draw_housing(rng: np.random.Generator, img: np.ndarray, occl: np.ndarray) -> None:
    """A dark band of the vehicle's housing at one side, with a curved soft edge."""
    rows, cols = img.shape[:2]
    width = rng.uniform(0.03, 0.25) * cols
    bow = rng.normal(0, 0.05) * cols if rng.random() < 0.6 else 0.0
    yy = np.linspace(-1, 1, rows, dtype=np.float32)[:, None]
    xx = np.arange(cols, dtype=np.float32)[None, :]
    edge = width + bow * (1 - yy**2) + rng.normal(0, 0.03) * cols * yy
    side = int(rng.integers(0, 4))
    dist = {0: xx, 1: cols - 1 - xx}.get(side, xx)
    if side >= 2:  # a band at the top or bottom instead
        yyr = np.arange(rows, dtype=np.float32)[:, None]
        dist = yyr if side == 2 else rows - 1 - yyr
        edge = rng.uniform(0.03, 0.15) * rows + np.zeros((1, cols), np.float32)
    inside = np.clip((edge - dist) / rng.uniform(1, 6), 0, 1)
    if rng.random() < 0.5:  # a dark shade of the water's own cast, as a lens's rim shows it
        mean = img.reshape(-1, 3).mean(0) * float(rng.uniform(0.1, 0.45))
        base = np.asarray(_colour(rng, mean, 0.15), np.float32)
    else:
        base = np.asarray(_colour(rng, np.array([0.12, 0.14, 0.12]), 0.4), np.float32)
    colour = base * (1 + 0.2 * np.sin(np.linspace(0, 3, rows))[:, None, None])
    img[:] = img * (1 - inside[..., None]) + colour * inside[..., None]
    occl |= inside > 0.5


def draw_osd_text(rng: np.random.Generator, img: np.ndarray, occl: np.ndarray) -> None:
    """On-screen display text: depth, date and time, heading (white or yellow)."""
    rows, cols = img.shape[:2]
    colour = (1.0, 1.0, 1.0) if rng.random() < 0.7 else (0.2, 0.9, 1.0)
    chars = string.ascii_uppercase + string.digits + ":.-/ "
    for _ in range(int(rng.integers(1, 4))):
        text = "".join(
            chars[int(i)] for i in rng.integers(0, len(chars), int(rng.integers(5, 20)))
        )
        scale = float(rng.uniform(0.25, 0.5))
        org = (
            int(rng.uniform(0, cols * 0.6)),
            int(rng.choice([rng.uniform(8, 20), rows - rng.uniform(3, 12)])),
        )
        layer = np.zeros((rows, cols), np.uint8)
        cv2.putText(layer, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, 1, 1, cv2.LINE_AA)
        sel = layer > 0
        img[sel] = colour
        occl |= sel


def draw_letterbox(rng: np.random.Generator, img: np.ndarray, occl: np.ndarray) -> None:
    """Black bars at the top and bottom (or at the sides)."""
    rows, cols = img.shape[:2]
    level = float(rng.uniform(0.0, 0.08))
    if rng.random() < 0.6:
        bar = int(rng.uniform(0.05, 0.15) * rows)
        img[:bar] = level
        img[rows - bar :] = level
        occl[:bar] = True
        occl[rows - bar :] = True
    else:
        bar = int(rng.uniform(0.05, 0.15) * cols)
        img[:, :bar] = level
        img[:, cols - bar :] = level
        occl[:, :bar] = True
        occl[:, cols - bar :] = True
