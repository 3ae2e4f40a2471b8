"""Perception: find the pipeline in a frame and compute the paper's features.

The stateless entry point is :func:`perceive` (one frame in, a
:class:`Perception` out); :class:`Tracker` is a thin stateful wrapper that
uses the last frames (region of interest, band smoothing, and a Kalman filter
on the pipe's axis, :mod:`.axis_filter`). :func:`score_mask`
and :func:`judge` (:mod:`.scoring`) judge a predicted mask against a true
one. See ``docs/vision.md`` for the steps, the choices and the measured
figures.

This package imports only NumPy, OpenCV and :mod:`pipetrack.errors`.
"""

from __future__ import annotations

from pipetrack.vision.axis_filter import AxisFilter, AxisFilterOptions, AxisStep
from pipetrack.vision.features import UNIVERSE
from pipetrack.vision.geometry import (
    CameraGeometry,
    SegmentCut,
    half_segment_edges,
    step_segments,
)
from pipetrack.vision.image import to_gray
from pipetrack.vision.options import (
    FAR_HYSTERESIS,
    GRAY_METHODS,
    METHODS,
    RECOVERIES,
    InputOptions,
    LearnedOptions,
    MaskOptions,
    RecoveryOptions,
    RegionOptions,
    SegmentOptions,
    StatusOptions,
    ThresholdOptions,
    VisionOptions,
)
from pipetrack.vision.perceive import EndPoints, Perception, perceive, perceive_with
from pipetrack.vision.regions import ComponentStats
from pipetrack.vision.scenes import SCENE_PRESETS, Scene, SceneSpec, render_scene
from pipetrack.vision.scoring import Judgement, MaskScore, judge, score_mask
from pipetrack.vision.threshold import AUTO_METHODS
from pipetrack.vision.tracker import TrackedPerception, Tracker

__all__ = [
    "AUTO_METHODS",
    "FAR_HYSTERESIS",
    "GRAY_METHODS",
    "METHODS",
    "RECOVERIES",
    "SCENE_PRESETS",
    "UNIVERSE",
    "AxisFilter",
    "AxisFilterOptions",
    "AxisStep",
    "CameraGeometry",
    "ComponentStats",
    "EndPoints",
    "InputOptions",
    "Judgement",
    "LearnedOptions",
    "MaskOptions",
    "MaskScore",
    "Perception",
    "RecoveryOptions",
    "RegionOptions",
    "Scene",
    "SceneSpec",
    "SegmentCut",
    "SegmentOptions",
    "StatusOptions",
    "ThresholdOptions",
    "TrackedPerception",
    "Tracker",
    "VisionOptions",
    "half_segment_edges",
    "judge",
    "perceive",
    "perceive_with",
    "render_scene",
    "score_mask",
    "step_segments",
    "to_gray",
]
