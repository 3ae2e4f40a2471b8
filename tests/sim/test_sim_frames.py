"""Simulator frames as training samples (pipetrack.sim.frames, issue 19)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.sim.frames import SIM_SEED_OFFSET, render_sim_sample, sim_scenario
from pipetrack.tuning.suites import SUITE_NAMES, named_suite

SHAPE = (96, 128)


def test_a_sample_is_a_function_of_seed_and_index() -> None:
    a = render_sim_sample(3, 7, shape=SHAPE, negatives=0.3)
    b = render_sim_sample(3, 7, shape=SHAPE, negatives=0.3)
    c = render_sim_sample(3, 8, shape=SHAPE, negatives=0.3)
    assert np.array_equal(a.image, b.image)
    assert np.array_equal(a.mask, b.mask)
    assert np.array_equal(a.centreline, b.centreline)
    assert a.params == b.params
    assert not np.array_equal(a.image, c.image)


def test_types_shapes_and_the_record() -> None:
    s = render_sim_sample(0, 1, shape=SHAPE, negatives=0.0)
    assert s.image.dtype == np.uint8
    assert s.image.shape == (*SHAPE, 3)
    assert s.mask.dtype == np.bool_
    assert s.mask.shape == SHAPE
    json.dumps(s.params)  # serialisable
    assert s.params["source"] == "sim"
    assert {"scenario", "world_seed", "pose", "render_px", "frame_index"} <= set(s.params)
    assert {"x_m", "y_m", "heading_deg", "offset_m", "heading_error_deg"} <= set(s.params["pose"])


def test_poses_follow_the_pipe_and_negatives_show_none() -> None:
    shown = []
    for i in range(12):
        pos = render_sim_sample(1, i, shape=SHAPE, negatives=0.0)
        shown.append(pos.mask.any())
        assert abs(pos.params["pose"]["offset_m"]) <= 0.35
        assert abs(pos.params["pose"]["heading_error_deg"]) <= 35.0
        assert pos.params["negative"] == (not pos.mask.any())
    assert sum(shown) >= 10  # a pose can look over a buried stretch
    for i in range(4):
        neg = render_sim_sample(1, i, shape=SHAPE, negatives=1.0)
        assert not neg.mask.any()
        assert neg.params["negative"] is True
        assert neg.params["builtin"] is False  # beside the pipe needs a wide envelope


def test_the_centreline_lies_on_the_mask() -> None:
    for i in range(20):
        s = render_sim_sample(2, i, shape=SHAPE, negatives=0.0)
        if s.mask.sum() > 300 and s.centreline.shape[0] > 10:
            break
    rc = np.round(s.centreline).astype(int)
    near = cv2.dilate(s.mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    assert near[rc[:, 0], rc[:, 1]].mean() > 0.9  # objects can hide a little of it


def test_random_scenarios_never_come_from_a_named_suite() -> None:
    # every named suite (holdout among them) draws a suite seed below
    # SIM_SEED_OFFSET, and scenario i of a suite depends on its seed and i only
    # (pipetrack.sim.random): no held-out scenario can be drawn here
    held = [sc for name in SUITE_NAMES for sc in named_suite(name).scenarios]
    held_seeds = {sc.seed for sc in held}
    held_layouts = {tuple(map(tuple, sc.pipeline.points_m)) for sc in held}
    for i in range(40):
        sc, world_seed, info = sim_scenario(0, i, negative=False)
        if info["builtin"]:
            continue
        assert info["suite_seed"] >= SIM_SEED_OFFSET
        assert world_seed not in held_seeds
        assert tuple(map(tuple, sc.pipeline.points_m)) not in held_layouts


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"negatives": 1.5}, "negatives"), ({"seed": -1}, "seed"), ({"index": 1.0}, "index")],
)
def test_bad_values_raise_config_errors(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"seed": 0, "index": 0, "negatives": 0.2} | kwargs
    with pytest.raises(ConfigError, match=match):
        render_sim_sample(args["seed"], args["index"], shape=SHAPE, negatives=args["negatives"])  # type: ignore[arg-type]
