"""Procedural seabed texture: sand, ripples, rocks, weeds, debris; seeded.

The seabed is the plane ``z = 0``; its look is a top-down reflectance
texture (BGR, ``uint8`` = reflectance x 255) covering a rectangle of the
plane. The camera renders it with a homography (:mod:`pipetrack.sim.camera`).
Texel ``(row, col)`` is centred at ``(x0 + (col + 0.5) * res, y0 + (row +
0.5) * res)``: rows run along ``y``, columns along ``x``.

Layers, each scaled by a :class:`~pipetrack.sim.scenario.SeabedSpec` field:

1. sand colour with multi-scale value noise (``variation``) and fine grain;
2. ripples: an asymmetric wave across ``ripple_direction_deg`` with a
   wandering phase and amplitude (``ripple_amplitude``, ``ripple_wavelength_m``);
3. contact shadows along every exposed pipe, sand mounds over buried parts;
4. rocks (irregular polygons with a shadow and a lit top), weed clumps
   (curved strands) and flat debris (rotated rectangles), Poisson counts
   from the per-square-metre densities.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from pipetrack.sim.pipeline import PipePath
from pipetrack.sim.scenario import SeabedSpec

__all__ = ["SeabedTexture", "make_seabed"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SeabedTexture:
    """A top-down reflectance texture of a rectangle of the seabed.

    Attributes
    ----------
    image
        ``(rows, cols, 3)`` BGR ``uint8``, reflectance x 255.
    x0_m, y0_m
        World position of the texture's corner (texel (0, 0)'s outer corner).
    m_per_px
        Texel size.
    """

    image: NDArray[np.uint8]
    x0_m: float
    y0_m: float
    m_per_px: float

    def world_to_texel(self) -> FloatArray:
        """3x3 affine mapping texel coordinates (col, row, 1) to world (x, y, 1)."""
        r = self.m_per_px
        return np.array(
            [[r, 0.0, self.x0_m + 0.5 * r], [0.0, r, self.y0_m + 0.5 * r], [0.0, 0.0, 1.0]]
        )


def _resize_f32(
    src: NDArray[np.float32], size: tuple[int, int], *, interpolation: int
) -> NDArray[np.float32]:
    return np.asarray(cv2.resize(src, size, interpolation=interpolation), dtype=np.float32)


def _value_noise(
    shape: tuple[int, int], cell_px: float, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Smooth noise in [0, 1] with features about ``cell_px`` texels wide."""
    rows = max(2, int(np.ceil(shape[0] / max(cell_px, 1.0))) + 2)
    cols = max(2, int(np.ceil(shape[1] / max(cell_px, 1.0))) + 2)
    small = rng.random((rows, cols), dtype=np.float32)
    return np.asarray(
        cv2.resize(small, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC), dtype=np.float32
    )


def _polyline_px(points_m: FloatArray, x0: float, y0: float, res: float) -> NDArray[np.int32]:
    # OpenCV drawing takes (x, y) = (col, row), here with 4 fractional bits
    pts = np.empty_like(points_m)
    pts[:, 0] = (points_m[:, 0] - x0) / res - 0.5
    pts[:, 1] = (points_m[:, 1] - y0) / res - 0.5
    out: NDArray[np.int32] = np.round(pts * 16).astype(np.int32)
    return out


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Index ranges [a, b] of consecutive True values."""
    out: list[tuple[int, int]] = []
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return out
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def _pipe_marks(
    shape: tuple[int, int],
    pipes: Sequence[tuple[PipePath, bool]],
    x0: float,
    y0: float,
    res: float,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Masks of contact shadows (exposed parts) and mounds (buried parts)."""
    shadow = np.zeros(shape, np.float32)
    mound = np.zeros(shape, np.float32)
    max_d = 0.0
    for path, with_mound in pipes:
        max_d = max(max_d, path.diameter_m)
        buried = path.is_buried(path.s_m)
        thick_shadow = max(1, round(1.5 * path.diameter_m / res))
        thick_mound = max(1, round(2.2 * path.diameter_m / res))
        for a, b in _runs(~buried):
            if b > a:
                pts = _polyline_px(path.points_m[a : b + 1], x0, y0, res)
                cv2.polylines(shadow, [pts], False, 1.0, thick_shadow, cv2.LINE_AA, 4)
        if with_mound:
            for a, b in _runs(buried):
                if b > a:
                    pts = _polyline_px(path.points_m[a : b + 1], x0, y0, res)
                    cv2.polylines(mound, [pts], False, 1.0, thick_mound, cv2.LINE_AA, 4)
    if max_d > 0:
        sigma = max(0.8, 0.35 * max_d / res)
        shadow = np.asarray(cv2.GaussianBlur(shadow, (0, 0), sigma), dtype=np.float32)
        mound = np.asarray(cv2.GaussianBlur(mound, (0, 0), 1.5 * sigma), dtype=np.float32)
    return shadow, mound


def _rocks(
    tex: NDArray[np.uint8],
    count: int,
    rng: np.random.Generator,
    res: float,
    sand_bgr: FloatArray,
) -> None:
    rows, cols = tex.shape[:2]
    shadow_colour = (255.0 * 0.45 * sand_bgr).tolist()
    for _ in range(count):
        c = np.array([rng.uniform(0, cols), rng.uniform(0, rows)])
        radius = float(np.exp(rng.uniform(np.log(0.012), np.log(0.07)))) / res
        n = int(rng.integers(8, 14))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        rad = radius * rng.uniform(0.65, 1.25, n)
        pts = np.stack([c[0] + rad * np.cos(ang), c[1] + rad * 0.8 * np.sin(ang)], axis=1)
        shade = float(rng.uniform(0.35, 0.75))
        tint = np.array([rng.uniform(0.85, 1.0), rng.uniform(0.9, 1.0), 1.0])
        colour = 255.0 * sand_bgr * shade * tint
        shadow_pts = np.round((pts + radius * 0.25) * 16).astype(np.int32)
        cv2.fillPoly(tex, [shadow_pts], shadow_colour, cv2.LINE_AA, 4)
        cv2.fillPoly(tex, [np.round(pts * 16).astype(np.int32)], colour.tolist(), cv2.LINE_AA, 4)
        lit = c + (pts - c) * 0.55 - radius * 0.15
        cv2.fillPoly(
            tex, [np.round(lit * 16).astype(np.int32)], (colour * 1.25).tolist(), cv2.LINE_AA, 4
        )


def _weeds(tex: NDArray[np.uint8], count: int, rng: np.random.Generator, res: float) -> None:
    rows, cols = tex.shape[:2]
    n_pts = 6
    for _ in range(count):
        c = np.array([rng.uniform(0, cols), rng.uniform(0, rows)])
        base = 255.0 * np.array(
            [rng.uniform(0.06, 0.14), rng.uniform(0.18, 0.32), rng.uniform(0.1, 0.2)]
        )
        k = int(rng.integers(6, 16))
        length = rng.uniform(0.03, 0.12, k) / res
        heading = rng.uniform(0, 2 * np.pi, k)[:, None] + np.cumsum(
            rng.normal(0, 0.35, (k, n_pts - 1)), axis=1
        )
        steps = (length / (n_pts - 1))[:, None]
        start = c + rng.normal(0, 0.008 / res, (k, 2))
        walk = np.stack([np.cos(heading), np.sin(heading)], axis=-1) * steps[..., None]
        pts = np.concatenate([start[:, None], start[:, None] + np.cumsum(walk, axis=1)], axis=1)
        arr = np.round(pts * 16).astype(np.int32)
        thick = np.maximum(1, np.round(rng.uniform(0.003, 0.008, k) / res)).astype(int)
        shade = rng.uniform(0.7, 1.3, k)
        for j in range(k):
            colour = (base * shade[j]).tolist()
            cv2.polylines(tex, [arr[j]], False, colour, int(thick[j]), cv2.LINE_AA, 4)


def _debris(tex: NDArray[np.uint8], count: int, rng: np.random.Generator, res: float) -> None:
    rows, cols = tex.shape[:2]
    palette = 255.0 * np.array([[0.10, 0.18, 0.35], [0.15, 0.15, 0.17], [0.30, 0.32, 0.33]])
    for _ in range(count):
        c = (float(rng.uniform(0, cols)), float(rng.uniform(0, rows)))
        size = (float(rng.uniform(0.03, 0.2) / res), float(rng.uniform(0.02, 0.08) / res))
        box = cv2.boxPoints((c, size, float(rng.uniform(0, 180))))
        colour = palette[int(rng.integers(0, len(palette)))] * rng.uniform(0.8, 1.2)
        cv2.fillPoly(tex, [np.round(box * 16).astype(np.int32)], colour.tolist(), cv2.LINE_AA, 4)


def make_seabed(  # over 80 lines: four numbered texture layers in order
    spec: SeabedSpec,
    *,
    bounds_m: tuple[float, float, float, float],
    m_per_px: float,
    seed: int,
    pipes: Sequence[tuple[PipePath, bool]] = (),
) -> SeabedTexture:
    """Generate a seabed texture.

    Parameters
    ----------
    spec
        The seabed's parameters.
    bounds_m
        ``(x0, y0, x1, y1)`` rectangle of the plane to cover.
    m_per_px
        Texel size.
    seed
        Seed of every random layer (same seed -> same texture).
    pipes
        ``(path, mound)`` of every pipe: contact shadows along exposed parts,
        sand mounds over buried parts where ``mound`` is true.

    Returns
    -------
    SeabedTexture
    """
    x0, y0, x1, y1 = bounds_m
    res = float(m_per_px)
    shape = (max(2, int(np.ceil((y1 - y0) / res))), max(2, int(np.ceil((x1 - x0) / res))))
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EABED]))
    sand_bgr = np.array(spec.sand_rgb[::-1], dtype=np.float64)

    # Smooth fields are built on a grid twice as coarse and resized once.
    cres = 2.0 * res
    cshape = (max(2, (shape[0] + 1) // 2), max(2, (shape[1] + 1) // 2))

    # 1. multi-scale brightness noise and a slow colour drift
    bright = np.zeros(cshape, np.float32)
    weights = ((0.6, 1.0), (0.18, 0.6), (0.05, 0.35))
    for scale_m, w in weights:
        bright += np.float32(w) * (_value_noise(cshape, scale_m / cres, rng) - np.float32(0.5))
    bright *= np.float32(2.0 * spec.variation / sum(w for _, w in weights))
    bright += np.float32(1.0)

    # 2. ripples
    if spec.ripple_amplitude > 0:
        cols = (np.arange(cshape[1], dtype=np.float32) + 0.5) * np.float32(cres) + np.float32(x0)
        rows = (np.arange(cshape[0], dtype=np.float32) + 0.5) * np.float32(cres) + np.float32(y0)
        phi = np.radians(spec.ripple_direction_deg)
        u = cols[None, :] * np.float32(np.cos(phi)) - rows[:, None] * np.float32(np.sin(phi))
        wander = _value_noise(cshape, 0.5 / cres, rng) * np.float32(2 * np.pi * 1.2)
        phase = u * np.float32(2 * np.pi / spec.ripple_wavelength_m) + wander
        profile = np.sin(phase) + np.float32(0.35) * np.sin(np.float32(2.0) * phase)
        amp = np.float32(spec.ripple_amplitude) * (
            np.float32(0.4) + np.float32(1.2) * _value_noise(cshape, 0.8 / cres, rng)
        )
        bright *= np.float32(1.0) + amp * profile.astype(np.float32) / np.float32(1.35)

    # 3. pipe contact shadows and mounds
    if pipes:
        shadow, mound = _pipe_marks(cshape, pipes, x0, y0, cres)
        bright *= np.float32(1.0) - np.float32(0.25) * shadow + np.float32(0.15) * mound

    tint = _resize_f32(
        rng.random((max(2, cshape[0] // 64), max(2, cshape[1] // 64), 3), dtype=np.float32),
        (cshape[1], cshape[0]),
        interpolation=cv2.INTER_CUBIC,
    )
    # fine grain (two texels wide), then one resize to the full texture
    bright *= np.float32(1.0 - 0.3 * spec.variation) + np.float32(
        0.6 * spec.variation
    ) * rng.random(cshape, dtype=np.float32)
    field = (np.float32(0.96) + np.float32(0.08) * tint) * bright[..., None]
    field *= (255.0 * sand_bgr).astype(np.float32)
    coarse = cv2.convertScaleAbs(field)  # saturating round to uint8
    img = np.asarray(
        cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR), dtype=np.uint8
    )

    # 4. objects
    area = (x1 - x0) * (y1 - y0)
    _rocks(img, int(rng.poisson(spec.rocks_per_m2 * area)), rng, res, sand_bgr)
    _weeds(img, int(rng.poisson(spec.weeds_per_m2 * area)), rng, res)
    _debris(img, int(rng.poisson(spec.debris_per_m2 * area)), rng, res)
    return SeabedTexture(image=img, x0_m=float(x0), y0_m=float(y0), m_per_px=res)
