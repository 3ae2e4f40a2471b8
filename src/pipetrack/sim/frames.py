"""The simulator's own frames as training samples for the learned segmenter (issue 19).

:func:`render_sim_sample` draws sample ``index`` of a dataset with seed
``seed``: a development scenario (a random one, or a reseeded built-in one),
a pose of a vehicle following its pipe (along it, a little off it, heading a
little off it) or, for a negative, a pose looking at bare seabed beside it,
the frame :func:`~pipetrack.sim.render.render_frame` renders there with its
exact pipe mask, resized to the dataset's shape.

Never the held-out suites: the random scenarios come from the suite seed
``SIM_SEED_OFFSET + seed``, at least ``SIM_SEED_OFFSET``, above every seed the
named suites of :mod:`pipetrack.tuning.suites` use (all below 1000:
``holdout`` and ``holdout-full`` draw suite seed 202, the other validation
suites 12 and 22), and scenario ``i`` of a suite depends on its suite seed and
``i`` only, so no held-out scenario (layout, seabed, water, noise) is ever
drawn. The built-in scenarios are development ones
(``paper`` and the others the ``builtin`` suite runs, and the harder named
ones), reseeded here, so their seabed, meshes and noise are not the ones
their missions see.

This module knows nothing of :mod:`pipetrack.synth`: :mod:`pipetrack.learn`
mixes both kinds of sample into one dataset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.sim.camera import project, world_to_camera
from pipetrack.sim.pipeline import PipePath, point_at
from pipetrack.sim.random import random_scenarios
from pipetrack.sim.render import render_frame
from pipetrack.sim.scenario import BUILTIN_SCENARIOS, HARD_SCENARIOS, Scenario, builtin_scenario
from pipetrack.sim.vehicle import Pose
from pipetrack.sim.world import World

__all__ = ["SIM_SEED_OFFSET", "SimSample", "render_sim_sample", "sim_scenario"]

#: The random scenarios of a dataset with seed ``s`` come from the suite seed
#: ``SIM_SEED_OFFSET + s``: above every named suite's seed (all below 1000).
SIM_SEED_OFFSET = 1_000_000
#: Share of the simulator samples drawn from a built-in development scenario
#: (the rest from random scenarios, which vary far more).
BUILTIN_SHARE = 0.2
#: Camera sizes ``(width, height)`` a random scenario is rendered at: the
#: tuning suites' 160 x 120, and larger.
RENDER_SIZES_PX = ((160, 120), (320, 240), (640, 480))
#: A following vehicle's pose: lateral offset from the pipe (standard
#: deviation, limit; metres), heading error (degrees) and how far behind the
#: sampled pipe point it is (metres, uniform).
OFFSET_M = (0.12, 0.35)
HEADING_ERROR_DEG = (12.0, 35.0)
BEHIND_M = (0.0, 0.6)
#: A negative's lateral distance from the pipe (metres, uniform) and heading
#: error (degrees, uniform in +-).
NEGATIVE_OFFSET_M = (1.3, 2.6)
NEGATIVE_HEADING_DEG = 40.0
#: Draws of a pose before the last one is kept whatever it shows (the mask
#: and the record then say what it is).
ATTEMPTS = 5
#: A positive shows at least this share of pipe pixels.
MIN_PIPE_SHARE = 0.002
_SALT = 0x51F7


@dataclass(frozen=True, eq=False)
class SimSample:
    """A rendered simulator frame as a training sample.

    Attributes
    ----------
    image
        BGR uint8 ``(rows, cols, 3)``.
    mask
        bool ``(rows, cols)``: the visible pipe (every pipe's facets, less
        objects in front; buried parts absent).
    centreline
        float64 ``(n, 2)``: the tracked pipe's axis as ``(row, col)`` image
        points inside the image (empty when it is out of view).
    params
        The scenario, pose and rendering drawn (JSON-serialisable).
    """

    image: np.ndarray
    mask: np.ndarray
    centreline: np.ndarray
    params: dict[str, Any]


def sim_scenario(seed: int, index: int, *, negative: bool) -> tuple[Scenario, int, dict[str, Any]]:
    """The scenario of sample ``index``, its world seed and what was drawn.

    Negatives always come from random scenarios (their envelopes are wide
    enough to look beside the pipe).
    """
    rng = np.random.default_rng([int(seed), int(index), _SALT, 1])
    names = BUILTIN_SCENARIOS + HARD_SCENARIOS
    if not negative and rng.random() < BUILTIN_SHARE:
        name = names[int(rng.integers(len(names)))]
        world_seed = int(rng.integers(0, 2**31))
        sc = builtin_scenario(name)
        return sc, world_seed, {"scenario": name, "builtin": True, "world_seed": world_seed}
    size = RENDER_SIZES_PX[int(rng.integers(len(RENDER_SIZES_PX)))]
    suite_seed = SIM_SEED_OFFSET + int(seed)
    sc = random_scenarios(1, seed=suite_seed, first=int(index), width_m=7.0, length_m=3.0,
                          image_size_px=size, name_prefix="dataset")[0]  # fmt: skip
    info = {"scenario": sc.name, "builtin": False, "suite_seed": suite_seed,
            "scenario_index": int(index), "world_seed": sc.seed}  # fmt: skip
    return sc, sc.seed, info


def _pose(
    rng: np.random.Generator, path: PipePath, *, negative: bool
) -> tuple[Pose, dict[str, Any]]:
    """A following vehicle's pose near the pipe, or one beside it for a negative."""
    s = float(rng.uniform(0.1, 0.9)) * path.length_m
    xy, tangent = point_at(path, s)
    t = tangent / max(float(np.hypot(*tangent)), 1e-9)
    normal = np.array([t[1], -t[0]])  # to the right of the pipe's direction
    pipe_heading = math.degrees(math.atan2(float(t[0]), float(t[1])))
    if negative:
        side = 1.0 if rng.random() < 0.5 else -1.0
        offset = side * float(rng.uniform(*NEGATIVE_OFFSET_M))
        error = float(rng.uniform(-NEGATIVE_HEADING_DEG, NEGATIVE_HEADING_DEG))
    else:
        offset = float(np.clip(rng.normal(0, OFFSET_M[0]), -OFFSET_M[1], OFFSET_M[1]))
        error = float(np.clip(rng.normal(0, HEADING_ERROR_DEG[0]), -HEADING_ERROR_DEG[1],
                              HEADING_ERROR_DEG[1]))  # fmt: skip
    behind = float(rng.uniform(*BEHIND_M))
    pos = xy + offset * normal - behind * t
    pose = Pose(float(pos[0]), float(pos[1]), pipe_heading + error)
    record = {"x_m": round(pose.x_m, 4), "y_m": round(pose.y_m, 4),
              "heading_deg": round(pose.heading_deg, 3), "offset_m": round(offset, 4),
              "heading_error_deg": round(error, 3), "behind_m": round(behind, 4)}  # fmt: skip
    return pose, record


def _centreline(world: World, pose: Pose) -> np.ndarray:
    """The tracked pipe's visible axis points ``(row, col)`` in the rendered image."""
    path = world.path
    pts = np.column_stack([path.points_m, np.full(len(path.points_m), path.diameter_m / 2)])
    cam = world.camera
    c = world_to_camera(pts, x_m=pose.x_m, y_m=pose.y_m, heading_deg=pose.heading_deg,
                        camera=cam)  # fmt: skip
    keep = (c[:, 2] > 0.05) & (c[:, 2] < world.scenario.camera.max_range_m)
    keep &= ~path.is_buried(path.s_m)
    uv = project(c[keep], cam) if keep.any() else np.zeros((0, 2))
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width_px - 1)
    inside &= (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height_px - 1)
    out: np.ndarray = uv[inside][:, ::-1]
    return out


def render_sim_sample(
    seed: int,
    index: int,
    *,
    shape: tuple[int, int],
    negatives: float,
) -> SimSample:
    """Render simulator sample ``index`` of the dataset with seed ``seed``.

    Parameters
    ----------
    seed, index
        The sample is a function of ``(seed, index)`` only (integers >= 0).
    shape
        ``(rows, cols)`` of the sample (the render is area-resized to it).
    negatives
        Probability that the pose looks at bare seabed beside the pipe.

    Returns
    -------
    SimSample
        The image, the exact mask, the tracked pipe's centreline and the
        parameters (``source = "sim"``, the scenario, the pose).

    Raises
    ------
    ConfigError
        If ``seed``, ``index`` or ``negatives`` is out of range.
    """
    for name, v in (("seed", seed), ("index", index)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ConfigError(f"{name}: expected an integer >= 0, got {v!r}")
    if not 0.0 <= float(negatives) <= 1.0:
        raise ConfigError(f"negatives: expected a fraction in [0, 1], got {negatives!r}")
    rows, cols = int(shape[0]), int(shape[1])
    rng = np.random.default_rng([int(seed), int(index), _SALT, 2])
    negative = bool(rng.random() < negatives)
    sc, world_seed, params = sim_scenario(seed, index, negative=negative)
    world = World.from_scenario(sc, seed=world_seed)
    want_px = MIN_PIPE_SHARE * sc.camera.width_px * sc.camera.height_px
    for _ in range(ATTEMPTS):
        pose, params["pose"] = _pose(rng, world.path, negative=negative)
        frame_index = int(rng.integers(0, 2**31))
        image, mask = render_frame(world, pose, frame_index=frame_index, with_mask=True)
        if (not mask.any()) if negative else (mask.sum() >= want_px):
            break
    centreline = _centreline(world, pose)
    h, w = mask.shape
    out = np.asarray(cv2.resize(image, (cols, rows), interpolation=cv2.INTER_AREA), np.uint8)
    share = cv2.resize(mask.astype(np.float32), (cols, rows), interpolation=cv2.INTER_AREA)
    small = np.asarray(share) > 0.5
    if centreline.size:
        centreline = (centreline + 0.5) * np.array([rows / h, cols / w]) - 0.5
    params.update({"source": "sim", "seed": int(seed), "index": int(index),
                   "render_px": [w, h], "frame_index": frame_index,
                   "negative": not bool(small.any())})  # fmt: skip
    return SimSample(image=out, mask=small, centreline=centreline, params=params)
