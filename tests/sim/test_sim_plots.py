"""The path plot and the mission video frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sim_helpers import FixedController, small

from pipetrack.errors import ConfigError
from pipetrack.plots.mission import plot_mission, plot_missions
from pipetrack.sim import MissionResult, builtin_scenario, run_mission
from pipetrack.sim.animate import draw_map, frame_caption, mission_frames, write_video
from pipetrack.sim.metrics import step_caption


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


def _to_a_tilted_pipes_end() -> MissionResult:
    # a pipe tilted right that ends at y = 1.0 m; the vehicle goes straight
    # up on its left, so it reaches the line across the end above y = 1.0 m,
    # a row the pipe does not cross: no drift there, only a cross-track error
    sc = small(builtin_scenario("straight")).updated(
        {"pipeline.points_m": [[0.75, -0.5], [0.85, 1.0]], "vehicle.start_m": [0.75, 0.0]}
    )
    return run_mission(sc, controller=FixedController(90.0))


def test_plot_marks_where_the_mission_stopped_at_the_pipes_end() -> None:
    r = _to_a_tilted_pipes_end()
    assert r.stop_reason == "end_of_pipe"
    fig = plot_mission(r)
    ax = fig.axes[0]
    assert "pipe's end: mission stops" in ax.get_legend_handles_labels()[1]
    assert ax.get_title().endswith("stopped at the pipe's end")
    assert "nan" not in ax.get_title()
    # the path's last point lies on the line drawn across the pipe's end
    tick = next(ln for ln in ax.get_lines() if ln.get_label().startswith("pipe's end"))
    (x0, x1), (y0, y1) = tick.get_xdata(), tick.get_ydata()
    path_line = next(ln for ln in ax.get_lines() if ln.get_label() == "vehicle path")
    px, py = path_line.get_xdata()[-1], path_line.get_ydata()[-1]
    assert (px - x0) * (y1 - y0) - (py - y0) * (x1 - x0) == pytest.approx(0.0, abs=1e-6)
    import matplotlib.pyplot as plt

    plt.close("all")


def test_captions_give_the_cross_track_error_where_the_drift_is_undefined() -> None:
    r = _to_a_tilted_pipes_end()
    last = r.steps[-1]
    assert np.isnan(last.drift_cm)
    assert step_caption(last) == f"cross-track {last.cross_track_cm:+.1f} cm"
    assert step_caption(r.steps[0]).startswith("drift ")
    n = len(r.steps)
    caption = frame_caption(r, n)
    assert "nan" not in caption
    assert caption.endswith("(stopped at the pipe's end)")
    assert "stopped" not in frame_caption(r, n - 1)
