"""A frame without a pipe is lost; a short but clear stretch of pipe is not.

Reference frames come from the simulator's built-in scenarios
(``src/pipetrack/sim/scenarios/*.toml``): the bare-seabed case is the
``straight`` scenario with the pipe moved out of view (the case reported to
the vision owner: it used to come back "low_confidence" with a faint 0.7 %
blob kept, spanning 20 % of the picture, contrast 3.7); the short stretches
are the last 0.3-0.7 m of the ``straight`` and ``gap`` pipes.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipetrack.sim import Pose, World, builtin_scenario, render_frame
from pipetrack.vision import perceive
from pipetrack.vision.perceive import SHORT_SPAN_FRAC

_BARE = {
    "pipeline.points_m": [[5.0, -1.0], [5.0, 6.0]],
    "envelope.width_m": 8.0,
    "vehicle.start_m": [1.0, 0.0],
    "seabed.rocks_per_m2": 0.0,
    "seabed.weeds_per_m2": 0.0,
    "seabed.ripple_amplitude": 0.0,
}


@pytest.mark.parametrize(("seed", "y_m"), [(1, 0.0), (2, 2.0), (1, 1.0), (3, 2.0)])
def test_bare_seabed_is_lost(seed: int, y_m: float) -> None:
    world = World.from_scenario(builtin_scenario("straight").updated(_BARE), seed=seed)
    p = perceive(render_frame(world, Pose(1.0, y_m, 0.0)))
    assert p.status == "lost", p.reason
    assert p.end_points is None
    assert not p.visible.any()
    assert not p.mask.any()
    np.testing.assert_allclose(p.features[:, :4], 0.0)
    np.testing.assert_allclose(p.features[:, 4:], 0.5)


@pytest.mark.parametrize("name", ["straight", "gap"])
@pytest.mark.parametrize("back_m", [0.3, 0.5, 0.7])
def test_short_clear_stretch_near_the_pipe_end_is_found(name: str, back_m: float) -> None:
    scenario = builtin_scenario(name)
    world = World.from_scenario(scenario, seed=1)
    points = np.asarray(scenario.pipeline.points_m, float)
    axis = points[-1] - points[-2]
    axis /= np.hypot(*axis)
    at = points[-1] - back_m * axis
    heading = float(np.degrees(np.arctan2(axis[0], axis[1])))
    p = perceive(render_frame(world, Pose(float(at[0]), float(at[1]), heading)))
    assert p.status == "found", p.reason
    assert p.visible.sum() >= 2
    if back_m == 0.3:  # the shortest: it passes only by its contrast
        r0, _, r1, _ = p.components.bbox
        assert (r1 - r0) / p.image_shape[0] < SHORT_SPAN_FRAC
        assert p.contrast >= 1.5 * p.options.status.min_contrast
