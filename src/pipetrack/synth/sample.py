"""One randomized sea-like sample: :func:`render_sample` -> :class:`SynthSample`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.synth import distractors as dis
from pipetrack.synth.optics import apply_camera, apply_light, apply_water
from pipetrack.synth.pipe import SURFACES, draw_pipe, pipe_path
from pipetrack.synth.proud import draw_proud_pipe
from pipetrack.synth.seabed import SEABED_TYPES, draw_seabed, draw_seagrass

__all__ = ["DEFAULT_SHAPE", "HOUSING", "PROUD", "SynthSample", "render_sample"]

#: ``(rows, cols)`` of a sample by default.
DEFAULT_SHAPE = (192, 256)
_GROUND = 1.5  # ground canvas side / image side
#: Near-edge pipe width as a share of the image width: a close pipe (most
#: real survey and inspection frames, the realset's dev pipes among them)
#: and a far or thin one. Below about 4 px a line is no longer a pipe one
#: can label (nor one the network's half-resolution output can hold).
CLOSE_WIDTH = (0.12, 0.55)
FAR_WIDTH = (0.04, 0.12)
#: Cable width in pixels at the near edge.
CABLE_WIDTH_PX = (4.0, 12.0)
#: Probability of each distractor in a sample. Ropes are rarer than pipes'
#: look-alikes in real footage and, drawn as thin dark lines, they are
#: indistinguishable from a thin cable: too many of them teach the network
#: that thin lines are never pipes.
DISTRACTORS = (("shadow", 0.3), ("rope", 0.06), ("fish", 0.25), ("diver", 0.05))
#: Share of the pipe samples whose pipe stands proud of the seabed in an
#: oblique side view (:mod:`pipetrack.synth.proud`), the rest lying on the
#: ground plane; such a view looks obliquely (tilt at least the second value).
PROUD = (0.4, 0.6)
#: Probability of the dark housing band at one side of the frame (a pipe
#: look-alike the network must learn is not pipe: the realset's close pipes
#: all have one).
HOUSING = 0.4


@dataclass(frozen=True, eq=False)
class SynthSample:
    """A rendered sample.

    Attributes
    ----------
    image
        BGR uint8 ``(rows, cols, 3)``.
    mask
        bool ``(rows, cols)``: the visible pipe (burial, occluders and bars removed).
    centreline
        float64 ``(n, 2)``: the pipe's axis as ``(row, col)`` image points
        inside the image (empty for a negative).
    params
        Every random factor drawn (JSON-serialisable).
    """

    image: np.ndarray
    mask: np.ndarray
    centreline: np.ndarray
    params: dict[str, Any]


def _homography(
    rng: np.random.Generator, ground: tuple[int, int], image: tuple[int, int], *, min_tilt: float
) -> tuple[np.ndarray, float]:
    """Ground canvas -> image: a trapezoid of the ground (wide far, narrow near) onto the image."""
    gr, gc = ground
    rows, cols = image
    tilt = float(rng.choice([0.0, rng.uniform(0, 1), rng.uniform(0.5, 1)]))
    tilt = max(tilt, float(rng.uniform(min_tilt, 1.0))) if min_tilt > 0 else tilt
    near = 1.0 - 0.8 * tilt  # width of the near edge relative to the far edge
    far_w = gc * rng.uniform(0.7, 1.0)
    near_w = far_w * near
    cx = gc / 2 + rng.normal(0, 0.05) * gc
    top = gr * rng.uniform(0.0, 0.15)
    bottom = gr * rng.uniform(0.85, 1.0)
    skew = rng.normal(0, 0.08) * gc  # yaw-like shear
    src = np.array([
        [cx - far_w / 2 + skew, top], [cx + far_w / 2 + skew, top],
        [cx + near_w / 2, bottom], [cx - near_w / 2, bottom],
    ], np.float32)  # fmt: skip
    dst = np.array([[0, 0], [cols, 0], [cols, rows], [0, rows]], np.float32)
    return np.asarray(cv2.getPerspectiveTransform(src, dst)), near


def render_sample(  # over 80 lines: a flat drawing of one sample in layer order
    seed: int,
    index: int,
    *,
    shape: tuple[int, int] = DEFAULT_SHAPE,
    negative: bool | None = None,
    negatives: float = 0.2,
) -> SynthSample:
    """Render sample ``index`` of the dataset with seed ``seed``.

    Parameters
    ----------
    seed, index
        The sample is a function of ``(seed, index)`` only.
    shape
        ``(rows, cols)`` of the image.
    negative
        ``True``: no pipe; ``False``: a pipe; ``None``: drawn with
        probability ``negatives``.
    negatives
        Share of pipe-free samples when ``negative`` is ``None``.

    Returns
    -------
    SynthSample
        The image, the exact mask, the centreline and the parameters.

    Raises
    ------
    ConfigError
        If ``shape`` or ``negatives`` is out of range.
    """
    rows, cols = shape
    if not (32 <= rows <= 2048 and 32 <= cols <= 2048):
        raise ConfigError(f"shape: expected (rows, cols) each in [32, 2048], got {shape!r}")
    if not 0.0 <= negatives <= 1.0:
        raise ConfigError(f"negatives: expected a fraction in [0, 1], got {negatives!r}")
    rng = np.random.default_rng([int(seed), int(index)])
    if negative is None:
        negative = bool(rng.random() < negatives)
    proud = not negative and bool(rng.random() < PROUD[0])
    ground = (int(rows * _GROUND), int(cols * _GROUND))
    H, near = _homography(rng, ground, shape, min_tilt=PROUD[1] if proud else 0.0)
    scale = ground[1] / cols * near  # ground px per image px at the near edge (approx.)
    kind = str(rng.choice(SEABED_TYPES))
    canvas, seabed = draw_seabed(rng, ground, kind=kind, scale=max(scale, 0.3))
    params: dict[str, Any] = {"seed": int(seed), "index": int(index), "negative": negative,
                              "seabed": seabed, "tilt_near_ratio": round(near, 3)}  # fmt: skip
    if rng.random() < 0.25 and kind != "seagrass":  # patches of another bottom
        other = str(rng.choice(SEABED_TYPES))
        patch, _ = draw_seabed(rng, ground, kind=other, scale=max(scale, 0.3))
        from pipetrack.synth.noise import fractal_noise

        blend = np.clip(fractal_noise(rng, ground, cells=3, octaves=2) * 2, 0, 1)[..., None]
        canvas = canvas * (1 - blend) + patch * blend
        params["patch"] = other
    coverage = np.zeros(ground, np.float32)
    path: np.ndarray | None = None
    if not negative and not proud:
        surface = str(rng.choice(SURFACES, p=[0.15, 0.15, 0.2, 0.35, 0.15]))
        lo, hi = CLOSE_WIDTH if rng.random() < 0.6 else FAR_WIDTH  # close: much of the frame
        near_px = math.exp(rng.uniform(math.log(lo * cols), math.log(hi * cols)))
        if surface == "cable":
            near_px = math.exp(rng.uniform(*np.log(CABLE_WIDTH_PX)))
        path = pipe_path(rng, ground, curved=bool(rng.random() < 0.4))
        coverage, pipe = draw_pipe(rng, canvas, path, width_px=near_px * scale,
                                   surface=surface, scale=max(scale, 0.3))  # fmt: skip
        pipe["width_near_px"] = round(near_px, 2)
        params["pipe"] = pipe
    if kind == "seagrass" and rng.random() < 0.5:  # grass over the pipe too
        draw_seagrass(rng, canvas, density=float(rng.uniform(0.1, 0.5)), scale=max(scale, 0.3))
    image = np.asarray(cv2.warpPerspective(canvas, H, (cols, rows), flags=cv2.INTER_AREA,
                                           borderMode=cv2.BORDER_REFLECT), np.float32)  # fmt: skip
    cover = np.asarray(cv2.warpPerspective(coverage, H, (cols, rows), flags=cv2.INTER_LINEAR))
    # range grows towards the top in an oblique view: its inverse is linear in
    # the row, 1 at the bottom and 1 / near at the top
    v = np.linspace(0, 1, rows, dtype=np.float32)[:, None]
    range_rel = np.broadcast_to(1.0 / (near + (1 - near) * v), (rows, cols))
    range_rel = np.ascontiguousarray(range_rel * rng.uniform(0.3, 1.5), np.float32)
    axis_xy: np.ndarray | None = None
    if proud:
        cover, axis_xy, params["pipe"] = draw_proud_pipe(rng, image, range_rel)
        params["pipe"]["proud"] = True
        if kind == "seagrass" and rng.random() < 0.5:  # blades in front of the pipe
            draw_seagrass(rng, image, density=float(rng.uniform(0.1, 0.6)), scale=1.0)
    elif path is not None:
        axis_xy = cv2.perspectiveTransform(path.reshape(-1, 1, 2).astype(np.float64), H)
        axis_xy = axis_xy.reshape(-1, 2)
    params["light"] = apply_light(rng, image)
    occl = np.zeros((rows, cols), bool)
    for name, p in DISTRACTORS:
        if rng.random() < p:
            for _ in range(int(rng.integers(1, 4 if name == "fish" else 2))):
                if name == "shadow":
                    dis.draw_shadow(rng, image)
                elif name == "rope":
                    dis.draw_rope(rng, image)
                elif name == "fish":
                    dis.draw_fish(rng, image, occl)
                else:
                    dis.draw_diver(rng, image, occl)
            params[name] = True
    params["water"] = apply_water(rng, image, range_rel)
    if rng.random() < HOUSING:
        dis.draw_housing(rng, image, occl)
        params["housing"] = True
    if rng.random() < 0.25:
        dis.draw_osd_text(rng, image, occl)
        params["osd"] = True
    if rng.random() < 0.1:
        dis.draw_letterbox(rng, image, occl)
        params["letterbox"] = True
    out, params["camera"] = apply_camera(rng, image)
    mask = (cover > 0.5) & ~occl
    centreline: np.ndarray = np.zeros((0, 2))
    if axis_xy is not None:
        pts = axis_xy
        keep = (
            (pts[:, 0] >= 0) & (pts[:, 0] <= cols - 1) & (pts[:, 1] >= 0) & (pts[:, 1] <= rows - 1)
        )
        centreline = pts[keep][:, ::-1]
    if not mask.any():
        params["negative"] = True
    return SynthSample(image=out, mask=mask, centreline=centreline, params=params)
