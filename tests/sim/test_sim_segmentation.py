"""The simulator's segment cuts: ``perception.segmentation = "steps"`` (the default).

With each segment centred on the ground row its step lands on, the position
perception reports for segment k is off from where the pipe crosses step k's
row by about the same amount in every segment (a bias the steering system can
learn), where the paper's equal-height cut is off by amounts that differ from
segment to segment (docs/simulator.md, "Which rows the segments see").
"""

from __future__ import annotations

import numpy as np
import pytest

from pipetrack.sim import Pose, builtin_scenario, cached_world, make_perceiver, render_frame
from pipetrack.sim.camera import CameraModel
from pipetrack.sim.oracle import true_positions


def _position_errors(segmentation: str) -> np.ndarray:
    sc = builtin_scenario("paper").updated({"perception.segmentation": segmentation})
    world = cached_world(sc)
    start = Pose(*sc.vehicle.start_m, sc.vehicle.heading_deg)
    perception = make_perceiver(sc)(render_frame(world, start, noise=False))
    assert perception.status == "found"
    step = sc.vehicle.step_m
    camera = CameraModel.from_spec(sc.camera)
    half = np.array([camera.ground_half_width_m(k * step) for k in range(1, 6)])
    # the pipe's image position on each step row
    truth = true_positions(
        world.path.points_m, sc.vehicle.start_m, 0.0, step_m=step, half_widths_m=half
    )
    seen = 0.5 * (perception.features[:, 4] + perception.features[:, 5])
    return np.asarray(seen - truth)


def test_steps_is_the_simulators_default() -> None:
    assert builtin_scenario("paper").perception.segmentation == "steps"


def test_step_centred_segments_see_their_step_rows_consistently() -> None:
    # The paper scenario: a straight pipe 26 deg off the axis, so any row
    # offset between a segment and its step row shows as a position error.
    steps = _position_errors("steps")
    height = _position_errors("equal-height")
    assert np.ptp(steps) < 0.015
    assert np.ptp(height) > 0.03
    # the common bias: the pipe is a tube 8 cm thick, its top seen farther on
    assert np.abs(steps).max() < 0.04


@pytest.mark.parametrize("segmentation", ["equal-ground", "steps"])
def test_ground_cuts_follow_the_camera(segmentation: str) -> None:
    sc = builtin_scenario("paper").updated({"perception.segmentation": segmentation})
    world = cached_world(sc)
    p = make_perceiver(sc)(render_frame(world, Pose(0.75, 0.0, 0.0), noise=False))
    edges = p.segment_edges
    assert edges[0] == sc.camera.height_px
    if segmentation == "steps":
        assert edges[-1] > 0  # rows beyond 5.5 steps ahead are in no segment
    else:
        assert edges[-1] == 0
