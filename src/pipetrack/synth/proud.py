"""A large pipe standing proud of the seabed, seen obliquely from the side (drawn in image space).

The ground-plane pipe of :mod:`pipetrack.synth.pipe` is a band painted on
the seabed. Close inspection footage more often shows a cylinder lying on
the seabed and crossing the view at a shallow angle from one side: 30-60 %
of the frame, its near end beyond the frame's bottom corner, its upper edge
a sharp silhouette against the seabed behind it, which recedes into the
water's haze above it. :func:`draw_proud_pipe` paints that cylinder over an
already warped seabed image, before light and water, and returns its
coverage, its axis and the range of its pixels (the range of the seabed
where it rests), so that the water fades it with the seabed.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from pipetrack.synth.noise import fractal_noise, speckle
from pipetrack.synth.pipe import surface_colour

__all__ = ["PROUD_ANGLE_DEG", "PROUD_SURFACES", "PROUD_WIDTH", "draw_proud_pipe"]

#: Diameter at the near end, as a share of the image rows.
PROUD_WIDTH = (0.25, 0.75)
#: Angle of the axis to the image rows: from a shallow crossing to a pipe
#: running away into the distance.
PROUD_ANGLE_DEG = (3.0, 85.0)
#: Surfaces and their probabilities: fouled (pale growth in fine speckle, the
#: look of hydroid and sediment cover), concrete, coated, bare steel.
PROUD_SURFACES = (("fouled", 0.6), ("concrete", 0.2), ("coated", 0.1), ("steel", 0.1))


def _axis(rng: np.random.Generator, shape: tuple[int, int]) -> dict[str, Any]:
    """Near end, direction, length and diameters of the axis (image ``(x, y)`` pixels)."""
    rows, cols = shape
    side = 1.0 if rng.random() < 0.5 else -1.0  # +1: the near end at the left
    angle = math.radians(rng.uniform(*PROUD_ANGLE_DEG))
    w_near = float(rng.uniform(*PROUD_WIDTH) * rows)
    start_x = cols / 2 - side * cols * rng.uniform(0.3, 0.8)
    start = np.array([start_x, rows * rng.uniform(0.75, 1.25)])
    d = np.array([side * math.cos(angle), -math.sin(angle)])
    span = math.hypot(rows, cols)
    ends_in_view = bool(rng.random() < 0.25)
    length = span * (rng.uniform(0.5, 0.9) if ends_in_view else 3.0)
    # perspective: a steep axis runs away from the camera and narrows more
    shrink = float(rng.uniform(0.2, 0.8) * (0.4 + 0.6 * math.sin(angle)))
    return {"start": start, "d": d, "length": length, "ends_in_view": ends_in_view,
            "w_near": w_near, "w_far": w_near * (1 - shrink), "span": span}  # fmt: skip


def draw_proud_pipe(  # over 80 lines: a flat drawing of the cylinder in layer order
    rng: np.random.Generator,
    image: np.ndarray,
    range_rel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Paint a proud pipe on ``image`` and its range into ``range_rel`` (both in place).

    Parameters
    ----------
    rng
        The random generator.
    image
        float32 BGR ``(rows, cols, 3)`` in [0, 1]: the warped seabed.
    range_rel
        float32 ``(rows, cols)`` range of every pixel relative to the
        nearest row; the pipe's pixels get the range of the seabed they rest on.

    Returns
    -------
    tuple
        float32 coverage in [0, 1], the axis as ``(n, 2)`` ``(x, y)`` image
        points (from the near end), and the parameters drawn.
    """
    rows, cols = image.shape[:2]
    ax = _axis(rng, (rows, cols))
    d = ax["d"]
    n = np.array([d[1], -d[0]]) * (1.0 if d[0] > 0 else -1.0)  # the side up the image
    if n[1] > 0:
        n = -n
    yy, xx = np.mgrid[0:rows, 0:cols].astype(np.float32)
    rx, ry = xx - ax["start"][0], yy - ax["start"][1]
    along = rx * d[0] + ry * d[1]
    across = rx * n[0] + ry * n[1]
    frac = np.clip(along / ax["span"], 0.0, 1.5)
    half = np.maximum(1.0, 0.5 * (ax["w_near"] + (ax["w_far"] - ax["w_near"]) * frac))
    u = across / half  # -1 lower edge .. +1 upper edge (the silhouette)
    body = np.abs(u) < 1.0
    if ax["ends_in_view"]:
        body &= along <= ax["length"]
    edge = np.clip((1.0 - np.abs(u)) * half + 0.5, 0.0, 1.0)
    cover = np.where(body, edge, 0.0).astype(np.float32)
    cap = np.zeros((rows, cols), bool)
    cap_k = 0.0
    if ax["ends_in_view"]:  # the end face, an ellipse seen obliquely
        cap_k = float(rng.uniform(0.15, 0.6))
        frac_end = min(ax["length"] / ax["span"], 1.5)
        h_end = max(1.0, 0.5 * (ax["w_near"] + (ax["w_far"] - ax["w_near"]) * frac_end))
        e = ((along - ax["length"]) / (cap_k * h_end)) ** 2 + (across / h_end) ** 2
        cap = (e < 1.0) & (along > ax["length"])
        cover = np.maximum(cover, np.clip((1.0 - e) * cap_k * h_end, 0, 1) * cap)
    seabed = image.reshape(-1, 3).mean(axis=0)
    surface = str(rng.choice([s for s, _ in PROUD_SURFACES], p=[p for _, p in PROUD_SURFACES]))
    if surface == "fouled":  # pale growth over a tint of the seabed
        colour = seabed * np.exp(rng.normal(0.35, 0.25)) * np.exp(rng.normal(0, 0.06, 3))
        colour = np.clip(colour, 0.03, 1.0).astype(np.float32)
    else:
        colour = surface_colour(rng, surface, seabed)
    light = float(rng.normal(0.5, 0.45))  # mostly from above: the upper side brighter
    ambient = float(rng.uniform(0.3, 0.75))
    uc = np.clip(u, -0.999, 0.999)
    facing = uc * math.sin(light) + np.sqrt(1 - uc**2) * math.cos(light)
    shade = ambient + (1 - ambient) * np.clip(facing, 0, 1)
    # texture in the pipe's own coordinates, so it shrinks with range as the pipe does
    scale = ax["w_near"] / (2 * half)
    t_rows = int(ax["w_near"]) + 4
    span_px = int(min(ax["length"] + ax["w_near"], 3 * ax["span"]) * 2) + 4
    grain = float(rng.uniform(0.5, 1.5))
    amp = {"fouled": rng.uniform(0.15, 0.4), "concrete": rng.uniform(0.05, 0.15)}.get(
        surface, rng.uniform(0.02, 0.08)
    )
    tex = speckle(rng, (t_rows, span_px), grain_px=grain)
    tex += 0.5 * fractal_noise(rng, (t_rows, span_px), cells=rng.uniform(4, 12), octaves=3)
    map_x = np.clip(along * scale + span_px / 4, 0, span_px - 1).astype(np.float32)
    map_y = np.clip((u + 1) / 2 * ax["w_near"], 0, t_rows - 1).astype(np.float32)
    tex_img = np.asarray(cv2.remap(tex, map_x, map_y, cv2.INTER_LINEAR))
    pipe = colour[None, None, :] * (shade * (1 + amp * tex_img))[..., None]
    if cap.any():
        face = colour * float(np.exp(rng.normal(0, 0.3)))
        pipe[cap] = face[None, :] * (1 + 0.5 * amp * tex_img[cap])[:, None]
    pipe = np.clip(pipe, 0.0, 1.0)
    # contact shadow on the seabed below the lower edge
    below = -across - half
    k_shadow = float(rng.uniform(0.0, 0.6))
    reach = float(rng.uniform(0.05, 0.3)) * 2 * half
    beside = (along <= ax["length"]) if ax["ends_in_view"] else np.ones_like(body)
    shadow = np.where((below > 0) & beside, np.exp(-np.clip(below, 0, None) / reach), 0.0)
    image *= (1 - k_shadow * shadow)[..., None].astype(np.float32)
    image[:] = image * (1 - cover[..., None]) + pipe * cover[..., None]
    # range: that of the seabed under the lower edge
    low_y = np.clip(ax["start"][1] + along * d[1] - half * n[1], 0, rows - 1).astype(int)
    column = np.ascontiguousarray(range_rel[:, cols // 2])
    inside = cover > 0
    range_rel[inside] = column[low_y[inside]]
    t = np.linspace(-ax["span"], ax["length"], 600)[:, None]
    axis_xy = ax["start"][None, :] + t * d[None, :]
    params = {
        "surface": surface,
        "width_near_px": round(ax["w_near"], 2),
        "width_far_px": round(ax["w_far"], 2),
        "angle_deg": round(math.degrees(math.atan2(-d[1], abs(d[0]))), 2),
        "ends_in_view": ax["ends_in_view"],
        "bgr": [round(float(v), 3) for v in colour],
        "light_rad": round(light, 3),
        "texture_amp": round(float(amp), 3),
        "grain_px": round(grain, 2),
        "shadow": round(k_shadow, 3),
    }
    return cover, axis_xy, params
