"""The learned segmenter at run time: an ONNX U-Net run by OpenCV's ``cv2.dnn`` (no PyTorch).

:func:`segment_learned` gives the network's pipe probability per pixel and
its confidence that a pipe is in view at all (the presence head);
:func:`perceive_learned` turns them into the same :class:`~.perceive.Perception`
as the threshold method: the probability map, resized to the working
resolution and cut at 0.5, goes through the same opening and closing, the
same region selection (the largest region and its collinear continuations,
no shape checks: the network has judged the shape) and the same (5, 6)
features. The status uses the presence probability ``p``: ``"lost"`` when
``p < 0.5`` or no region is kept, ``"low_confidence"`` when ``p <
learned_confidence`` (or the pipe is in fewer than two segments, or a second
region is at least half as large), else ``"found"``.

``method="auto"`` (``auto_order="threshold-first"``, the default) keeps the
threshold method's result where it is ``"found"``; otherwise it runs the
network and keeps the learned result where the network is confident either
way (``p >= learned_confidence`` or ``p <= 1 - learned_confidence``), else
the threshold method's. ``auto_order="learned-first"`` runs the network on
every frame and the threshold method only where the network is unsure.

The shipped model is ``pipetrack/data/segmenter.onnx``; the JSON beside it
records how it was made (``docs/vision.md``, *The learned method*).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import cv2
import numpy as np

from pipetrack.errors import ConfigError, SourceError
from pipetrack.vision.band import BandOptions, fit_band
from pipetrack.vision.image import downscale_gray, to_gray
from pipetrack.vision.morphology import filter_mask
from pipetrack.vision.overlay import to_bgr8
from pipetrack.vision.regions import ComponentStats, select_region

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.vision.perceive import Perception, VisionOptions

__all__ = [
    "INPUT_SHAPE",
    "LearnedOutput",
    "load_segmenter",
    "perceive_learned",
    "segment_learned",
    "shipped_model",
    "straighten_region",
]

#: ``(rows, cols)`` the network takes; its mask comes out at half of it.
INPUT_SHAPE = (144, 192)
_MODEL_NAME = "segmenter.onnx"


class LearnedOutput(NamedTuple):
    """The network's answer for one frame.

    Attributes
    ----------
    probability
        float32 ``(rows, cols)`` pipe probability at the network's output
        resolution (half of :data:`INPUT_SHAPE`).
    presence
        Probability in [0, 1] that a pipe is in view.
    """

    probability: np.ndarray
    presence: float


def shipped_model() -> Path:
    """Path of the shipped ONNX model (``pipetrack/data/segmenter.onnx``)."""
    return Path(__file__).resolve().parent.parent / "data" / _MODEL_NAME


@lru_cache(maxsize=4)
def load_segmenter(path: str | None = None) -> cv2.dnn.Net:
    """The ONNX network at ``path`` (``None``: the shipped one), loaded once.

    Raises
    ------
    SourceError
        If the file is missing or OpenCV cannot read it.
    """
    file = shipped_model() if path is None else Path(path)
    if not file.is_file():
        raise SourceError(f"model: no ONNX file at {file}")
    try:
        net = cv2.dnn.readNetFromONNX(str(file))
    except cv2.error as exc:
        raise SourceError(f"model: OpenCV cannot read {file} as ONNX: {exc}") from exc
    return net


def segment_learned(
    image: np.ndarray, *, model: str | None = None, color_order: str = "bgr"
) -> LearnedOutput:
    """Run the network on one frame.

    Parameters
    ----------
    image
        The frame (any image :func:`pipetrack.vision.perceive` accepts).
    model
        Path of an ONNX model exported by ``pipetrack vision train``;
        ``None``: the shipped model.
    color_order
        ``"bgr"`` (default) or ``"rgb"`` for colour input.

    Returns
    -------
    LearnedOutput
        The probability map and the presence probability.

    Raises
    ------
    ImageError
        If the image is not accepted.
    SourceError
        If the model cannot be loaded.
    """
    if color_order not in ("bgr", "rgb"):
        raise ConfigError(f"color_order: expected 'bgr' or 'rgb', got {color_order!r}")
    bgr = to_bgr8(image, color_order=color_order)
    rows, cols = INPUT_SHAPE
    small = cv2.resize(bgr, (cols, rows), interpolation=cv2.INTER_AREA)
    blob = cv2.dnn.blobFromImage(small, scalefactor=1.0 / 255.0)
    net = load_segmenter(model)
    net.setInput(blob)
    logits, presence = net.forward(["mask", "presence"])
    prob = 1.0 / (1.0 + np.exp(-np.asarray(logits, np.float32)[0, 0]))
    p = 1.0 / (1.0 + math.exp(-float(np.asarray(presence).ravel()[0])))
    return LearnedOutput(prob.astype(np.float32), p)


def perceive_learned(image: np.ndarray, options: VisionOptions) -> Perception:
    """:func:`~pipetrack.vision.perceive` with ``method="learned"`` or ``"auto"``.

    Parameters
    ----------
    image
        The frame.
    options
        The options (``method``, ``model``, ``learned_confidence``,
        ``auto_order`` and the mask, region, band and segment options are
        used).

    Returns
    -------
    Perception
        The learned result; with ``method="auto"`` the threshold method's
        where it is ``"found"`` (``auto_order="threshold-first"``) or where
        the network is unsure.
    """
    from pipetrack.vision.perceive import run_perception

    t_start = time.perf_counter()
    threshold: Perception | None = None
    if options.method == "auto" and options.learned.auto_order == "threshold-first":
        threshold = run_perception(image, options.updated(method="threshold"))
        if threshold.status == "found":
            return threshold
    out = segment_learned(
        image, model=options.learned.model, color_order=options.input.color_order
    )
    sure = (
        out.presence >= options.learned.learned_confidence
        or out.presence <= 1 - options.learned.learned_confidence
    )
    if options.method == "auto" and not sure:
        if threshold is None:
            threshold = run_perception(image, options.updated(method="threshold"))
        note = f"auto: network unsure (presence {out.presence:.2f}), threshold method"
        reason = f"{threshold.reason}; {note}" if threshold.reason else note
        timings = dict(threshold.timings_ms)
        timings["total"] = (time.perf_counter() - t_start) * 1e3
        return replace(threshold, reason=reason, confidence=out.presence, timings_ms=timings)
    return _perception(image, options, out, t_start)


def straighten_region(
    kept: np.ndarray,
    stats: ComponentStats,
    work: np.ndarray,
    options: BandOptions,
    *,
    area_scale: float,
) -> tuple[np.ndarray, ComponentStats]:
    """The kept region replaced by its band (:func:`~pipetrack.vision.band.fit_band`).

    Parameters
    ----------
    kept
        uint8 0/1 ``(rows, cols)``: the kept region at the working size.
    stats
        Its :class:`~pipetrack.vision.regions.ComponentStats`.
    work
        uint8 ``(rows, cols)``: the working gray picture.
    options
        The :class:`~pipetrack.vision.band.BandOptions`.
    area_scale
        Input pixels per working pixel (for ``kept_area_px``).

    Returns
    -------
    tuple
        The band (uint8 0/1) and the stats with its area and box; the
        region and stats unchanged when no band explains it. The elongation,
        the other regions and what was rejected stay those of the labelling.
    """
    band = fit_band(kept.view(bool), work, options)
    if band is None:
        return kept, stats
    new = band.view(np.uint8)
    px = float(cv2.countNonZero(new))
    old_px = float(cv2.countNonZero(kept))
    if px == 0 or old_px == 0:
        return kept, stats
    bx, by, bw, bh = cv2.boundingRect(new)
    return new, replace(
        stats,
        kept_area_px=px * area_scale,
        kept_area_frac=stats.kept_area_frac * px / old_px,
        bbox=(by, bx, by + bh, bx + bw),
    )


def _perception(
    image: np.ndarray, options: VisionOptions, out: LearnedOutput, t_start: float
) -> Perception:
    """The :class:`Perception` of the network's output (see the module docstring)."""
    from pipetrack.vision.perceive import _region_result, _status_learned

    gray = to_gray(image, color_order=options.input.color_order)
    in_rows, in_cols = gray.shape
    work, scale = downscale_gray(gray, max_width_px=options.input.max_width_px)
    rows, cols = work.shape
    t_net = time.perf_counter()
    prob = cv2.resize(out.probability, (cols, rows), interpolation=cv2.INTER_LINEAR)
    mask = (
        np.where(prob >= 0.5, np.uint8(255), np.uint8(0))
        if out.presence >= 0.5
        else np.zeros((rows, cols), np.uint8)
    )
    filtered = filter_mask(mask, open_px=options.mask.open_px, close_px=options.mask.close_px)
    t_morph = time.perf_counter()
    kept, stats = select_region(
        filtered,
        label_downscale=options.region.label_downscale,
        shape_checks=False,
        min_area_frac=options.region.min_area_frac,
        min_elongation=options.region.min_elongation,
        area_scale=scale * scale,
        join_collinear=options.recovery.join_collinear,
    )
    t_label = time.perf_counter()
    if options.band_fit.straighten and stats.bbox is not None:
        kept, stats = straighten_region(
            kept, stats, work, options.band_fit, area_scale=scale * scale
        )
    t_band = time.perf_counter()
    timings = {
        "convert": (t_net - t_start) * 1e3,  # includes the network
        "threshold": 0.0,
        "morphology": (t_morph - t_net) * 1e3,
        "label": (t_label - t_morph) * 1e3,
        "straighten": (t_band - t_label) * 1e3,
        "retry": 0.0,
    }
    return _region_result(
        kept,
        stats,
        work,
        options,
        decide=lambda st, vis: _status_learned(st, vis, out.presence, options),
        method="learned",
        band_on="probability",
        scale=scale,
        in_shape=(in_rows, in_cols),
        timings_ms=timings,
        t_start=t_start,
        confidence=out.presence,
    )
