"""The path plot and the mission video frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sim_helpers import FixedController, small

from pipetrack.errors import ConfigError
from pipetrack.plots.mission import plot_mission, plot_missions
from pipetrack.sim import builtin_scenario, run_mission
from pipetrack.sim.animate import draw_map, mission_frames, write_video


def test_plot_mission_draws_path_pipeline_band_and_captures(tmp_path: Path) -> None:
    r = run_mission(
        small(builtin_scenario("gap")).updated({"mission.max_images": 2}),
        controller=FixedController(90.0),
    )
    fig = plot_mission(r)
    ax = fig.axes[0]
    labels = ax.get_legend_handles_labels()[1]
    for want in ("pipeline", "buried", "vehicle path", "image captured", "+-8 cm"):
        assert want in labels
    path_line = next(ln for ln in ax.get_lines() if ln.get_label() == "vehicle path")
    assert len(path_line.get_xdata()) == len(r.steps) + 1
    fig.savefig(tmp_path / "p.png")
    both = plot_missions([r, r], titles=["a", "b"])
    assert [a.get_title() for a in both.axes] == ["a", "b"]
    import matplotlib.pyplot as plt

    plt.close("all")


def test_video_frames_and_map() -> None:
    r = run_mission(small(builtin_scenario("paper")), record_images=True)
    frames = mission_frames(r, height_px=120)
    assert len(frames) == 6
    assert all(f.shape == frames[0].shape and f.dtype == np.uint8 for f in frames)
    m0, m5 = draw_map(r, upto_step=0, height_px=200), draw_map(r, upto_step=5, height_px=200)
    assert m0.shape == m5.shape
    assert not np.array_equal(m0, m5)


def test_video_needs_recorded_images(tmp_path: Path) -> None:
    r = run_mission(small(builtin_scenario("paper")), controller=FixedController(90.0))
    with pytest.raises(ConfigError, match="record_images"):
        write_video(r, tmp_path / "x.mp4")
