"""The mission loop, schedules, metrics and the paper's table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_helpers import FixedController, small

from pipetrack.errors import ConfigError
from pipetrack.sim import MissionResult, Scenario, World, builtin_scenario, run_mission
from pipetrack.sim.mission import pipe_end_fraction

# Chua Kia & Arshad, Tables 1-2: "Actual location x-axis (cm)" of steps 1..5.
PAPER_PIPELINE_X_CM = (91.9, 80.8, 69.6, 58.5, 47.5)


def test_paper_table_has_the_papers_pipeline_positions(paper_small: Scenario) -> None:
    result = run_mission(paper_small, controller=FixedController(90.0))
    rows = result.table_rows()
    assert [r[0] for r in rows] == [1, 2, 3, 4, 5]
    assert tuple(r[1] for r in rows) == PAPER_PIPELINE_X_CM
    # the step rows are exactly the paper's 22.5 cm rows (straight ahead)
    assert [s.y_m for s in result.steps] == pytest.approx([0.225 * k for k in range(1, 6)])
    # going straight from x = 75 cm: drift = 75 - pipeline x, % of 8 cm
    for _, px, vx, drift, pct in rows:
        assert vx == 75.0
        assert drift == pytest.approx(75.0 - px, abs=0.051)
        assert pct == pytest.approx(abs(75.0 - px) / 8.0 * 100, abs=0.7)
    assert result.summary["max_abs_drift_cm"] == pytest.approx(27.5, abs=1e-6)


def test_paper_mission_with_the_shipped_fis(paper_small: Scenario) -> None:
    result = run_mission(paper_small)
    s = result.summary
    assert s["fis"] == "paper_tuned.fis"  # the default system: the tuned one
    assert s["n_images"] == 1
    assert s["n_steps"] == 5
    assert tuple(r[1] for r in result.table_rows()) == PAPER_PIPELINE_X_CM
    assert 0 < s["decision_ms_median"] < 10_000
    assert all(st["status"] in ("track", "hold", "search") for st in s["steps"])


def test_same_seed_same_mission_and_seed_matters() -> None:
    sc = small(builtin_scenario("s-curve")).updated(
        {"mission.max_images": 3, "vehicle.noise_angle_deg": 2.0}
    )
    a, b = run_mission(sc, seed=5), run_mission(sc, seed=5)
    c = run_mission(sc, seed=6)
    key = [(s.x_m, s.y_m, s.heading_deg, s.set_point) for s in a.steps]
    assert key == [(s.x_m, s.y_m, s.heading_deg, s.set_point) for s in b.steps]
    assert key != [(s.x_m, s.y_m, s.heading_deg, s.set_point) for s in c.steps]
    strip = {k: v for k, v in a.summary.items() if "_ms" not in k and k != "speedup_vs_paper"}
    assert strip == {
        k: v for k, v in b.summary.items() if "_ms" not in k and k != "speedup_vs_paper"
    }


def test_mirrored_scenario_gives_the_mirrored_path() -> None:
    # The renderer draws the exact mirror image (test_sim_render); paper.fis
    # is mirror-symmetric up to the pixel quantisation of x5/x6.
    sc = small(builtin_scenario("paper"), 320, 240)
    a, b = run_mission(sc, fis="paper"), run_mission(sc.mirrored(), fis="paper")
    w = sc.envelope.width_m
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert sb.x_m == pytest.approx(w - sa.x_m, abs=0.01)
        assert sb.y_m == pytest.approx(sa.y_m, abs=0.01)
        assert sb.drift_cm == pytest.approx(-sa.drift_cm, abs=1.0)


def test_independently_mirrored_layout_gives_a_mirrored_path() -> None:
    # mirror the layout by hand (no mirror rendering) on a featureless seabed
    # without sensor noise: only the faint colour drift of the sand and the
    # texel grid (up to one 8 mm texel) are not mirrored, so the renderer
    # itself must be mirror-symmetric. The pipe stays in view all along (a
    # pipe at the edge of the view makes found/lost a coin toss). The tube's
    # flat shading comes from a fixed side in both layouts, which moves the
    # pipe's edge by a pixel or two; the step-centred cut's far segments are
    # a few rows of thin pipe where that shows, so this renderer check uses
    # the paper's equal-height cut (the mirror-render test above uses the
    # default one).
    sc = small(builtin_scenario("s-curve"), 320, 240).updated(
        {
            "mission.max_images": 3,
            "seabed.rocks_per_m2": 0.0,
            "seabed.weeds_per_m2": 0.0,
            "seabed.debris_per_m2": 0.0,
            "perception.segmentation": "equal-height",
            "seabed.variation": 0.0,
            "seabed.ripple_amplitude": 0.0,
            "camera.read_noise_dn": 0.0,
            "camera.shot_noise": 0.0,
            "camera.marine_snow": 0.0,
        }
    )
    w = sc.envelope.width_m
    pts = [[w - x, y] for x, y in sc.pipeline.points_m]
    m = sc.updated({"pipeline.points_m": pts, "vehicle.start_m": [w - sc.vehicle.start_m[0], 0.0]})
    a, b = run_mission(sc, fis="paper"), run_mission(m, fis="paper")  # docs/simulator.md
    assert len(a.steps) == len(b.steps) == 15
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert sb.x_m == pytest.approx(w - sa.x_m, abs=0.02)


def test_straight_pipe_straight_ahead_is_followed_closely() -> None:
    result = run_mission(small(builtin_scenario("straight"), 320, 240))
    s = result.summary
    assert s["stop_reason"] == "end_of_envelope"
    assert s["n_steps"] >= 19
    assert s["within_tolerance"]
    assert s["max_abs_drift_cm"] < 8.0
    assert s["rms_cross_track_cm"] < 4.0


def test_straight_ahead_with_a_straight_controller_has_zero_drift() -> None:
    result = run_mission(small(builtin_scenario("straight")), controller=FixedController(90.0))
    assert result.summary["max_abs_drift_cm"] == pytest.approx(0.0, abs=1e-9)
    assert result.summary["within_tolerance"]


def test_pipelined_schedule_captures_before_the_last_two_steps() -> None:
    sc = small(builtin_scenario("straight")).updated({"mission.max_images": 3})
    paper = run_mission(sc, controller=FixedController(90.0), schedule="paper")
    pipe = run_mission(sc, controller=FixedController(90.0), schedule="pipelined")
    assert [im.steps_before for im in paper.images] == [0, 5, 10]
    assert [im.steps_before for im in pipe.images] == [0, 3, 8]
    assert len(paper.steps) == len(pipe.steps) == 15
    # latency 0.5 s, steps 0.225 m at 0.25 m/s = 0.9 s: the pipelined vehicle
    # never waits after the first image, the paper's waits once per image
    step_s = 0.225 / 0.25
    assert paper.steps[-1].t_s == pytest.approx(3 * 0.5 + 15 * step_s)
    assert pipe.steps[-1].t_s == pytest.approx(0.5 + 15 * step_s)


def test_pipelined_waits_when_processing_is_slow() -> None:
    sc = small(builtin_scenario("straight")).updated(
        {"mission.max_images": 2, "mission.latency_s": 10.0}
    )
    r = run_mission(sc, controller=FixedController(90.0), schedule="pipelined")
    step_s = 0.9
    # image 2 captured after step 3, ready 10 s later; steps 4-5 take 1.8 s
    assert r.steps[5].t_s == pytest.approx(10.0 + 3 * step_s + 10.0 + step_s)


def test_lost_pipeline_is_reported_and_the_policy_runs() -> None:
    # the pipe lies far to the side, out of view, on a bare seabed (nothing
    # else to mistake for it): every image is lost; the controller holds for
    # one image, then searches (steering.LostPolicy defaults)
    sc = small(builtin_scenario("straight")).updated(
        {
            "pipeline.points_m": [[5.0, -1.0], [5.0, 6.0]],
            "envelope.width_m": 8.0,
            "vehicle.start_m": [1.0, 0.0],
            "mission.max_images": 3,
            "seabed.rocks_per_m2": 0.0,
            "seabed.weeds_per_m2": 0.0,
            "seabed.ripple_amplitude": 0.0,
        }
    )
    r = run_mission(sc)
    s = r.summary
    assert s["lost_images"] == 3
    assert s["lost_events"] == 1
    assert [im.mode for im in r.images] == ["hold", "search", "search"]
    assert all(im.lost for im in r.images)
    assert r.images[0].set_points == (90.0,) * 5
    assert all(sp != 90.0 for sp in r.images[1].set_points)


def test_stop_reasons() -> None:
    left = small(builtin_scenario("straight")).updated(
        {"envelope.width_m": 0.8, "vehicle.start_m": [0.75, 0.0]}
    )
    r = run_mission(left, controller=FixedController(135.0))
    assert r.stop_reason == "left_envelope"
    short = small(builtin_scenario("straight")).updated(
        {"pipeline.points_m": [[0.75, -0.5], [0.75, 1.0]]}
    )
    assert run_mission(short, controller=FixedController(90.0)).stop_reason == "end_of_pipe"
    capped = small(builtin_scenario("straight")).updated({"mission.max_steps": 7})
    r = run_mission(capped, controller=FixedController(90.0))
    assert r.stop_reason == "max_steps"
    assert len(r.steps) == 7


def test_the_vehicle_stops_at_the_pipes_end() -> None:
    # A straight pipe along y ending at y = 1.0 m, followed 2 cm to its right:
    # the 5th 22.5 cm step would reach y = 1.125 m, 12.5 cm beyond the end,
    # where the distance to the pipe is the distance to its end point
    # (hypot(2, 12.5) = 12.7 cm > 8 cm). The mission stops at the end, so the
    # last step ends on y = 1.0 m, 2 cm from the pipe, within tolerance.
    sc = small(builtin_scenario("straight")).updated(
        {"pipeline.points_m": [[0.75, -0.5], [0.75, 1.0]], "vehicle.start_m": [0.77, 0.0]}
    )
    r = run_mission(sc, controller=FixedController(90.0))
    assert r.stop_reason == "end_of_pipe"
    assert [s.y_m for s in r.steps] == pytest.approx([0.225, 0.45, 0.675, 0.9, 1.0])
    last = r.steps[-1]
    assert last.x_m == pytest.approx(0.77)
    assert last.drift_cm == pytest.approx(2.0)
    assert last.cross_track_cm == pytest.approx(2.0)
    assert all(s.within_tolerance for s in r.steps)
    assert r.summary["within_tolerance"]
    assert r.summary["max_abs_cross_track_cm"] == pytest.approx(2.0)
    assert r.summary["distance_m"] == pytest.approx(1.0)
    # the last step is 0.1 m of 0.225 m: the timeline counts that much of it
    step_s = 0.225 / 0.25
    assert last.t_s - r.steps[-2].t_s == pytest.approx(step_s * 0.1 / 0.225)
    # with stop_at_pipe_end off the vehicle flies on past the end
    on = run_mission(
        sc.updated({"mission.stop_at_pipe_end": False}), controller=FixedController(90.0)
    )
    assert on.stop_reason == "end_of_envelope"
    assert on.steps[4].y_m == pytest.approx(1.125)


def test_a_pipe_ending_at_the_side_is_followed_to_its_end() -> None:
    # A straight pipe at -45 deg through the start, ending 5 cm inside the
    # envelope's left side: the full step that passes its end would also
    # cross the side. That is the end of the pipe, not a vehicle that drifted
    # off: the vehicle stops at the pipe's end, inside the envelope.
    side = small(builtin_scenario("straight")).updated(
        {
            "pipeline.points_m": [[1.10355, -0.35355], [0.05, 0.7]],
            "vehicle.start_m": [0.75, 0.0],
            "vehicle.heading_deg": -45.0,
        }
    )
    r = run_mission(side, controller=FixedController(90.0))
    assert r.stop_reason == "end_of_pipe"
    assert (r.steps[-1].x_m, r.steps[-1].y_m) == pytest.approx((0.05, 0.7))
    assert r.summary["completed"]
    assert r.summary["within_tolerance"]
    # Without an end in reach, crossing the side is still leaving the envelope.
    beyond = side.updated({"pipeline.points_m": [[1.10355, -0.35355], [-0.5, 1.25]]})
    assert run_mission(beyond, controller=FixedController(90.0)).stop_reason == "left_envelope"


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-1.0, 1.0),
    st.floats(-1.0, -1e-3),
    st.floats(-1.0, 1.0),
    st.floats(1e-3, 1.0),
    st.floats(-math.pi, math.pi),
)
def test_pipe_end_fraction_cuts_the_step_on_the_ends_line(
    lateral0: float, ahead0: float, lateral1: float, ahead1: float, angle_rad: float
) -> None:
    # a step from before the end's line to beyond it, in the end's frame
    # (ahead along the pipe, lateral across it), turned by any angle
    tangent = np.array([math.sin(angle_rad), math.cos(angle_rad)])
    across = np.array([tangent[1], -tangent[0]])
    end = np.array([0.3, 1.2])
    start = end + ahead0 * tangent + lateral0 * across
    stop = end + ahead1 * tangent + lateral1 * across
    f = pipe_end_fraction(tuple(start), tuple(stop), end_xy_m=end, end_tangent=tangent)
    assert 0.0 < f <= 1.0
    cut = start + f * (stop - start)
    assert float(np.dot(cut - end, tangent)) == pytest.approx(0.0, abs=1e-9)
    # a step that stays before the line, or starts beyond it, is not cut
    short = end - 1e-3 * tangent
    assert pipe_end_fraction(tuple(start), tuple(short), end_xy_m=end, end_tangent=tangent) == 1.0
    assert (
        pipe_end_fraction(tuple(stop), tuple(stop + tangent), end_xy_m=end, end_tangent=tangent)
        == 1.0
    )


def test_summary_json_csv_and_keys(paper_small: Scenario) -> None:
    r = run_mission(paper_small, controller=FixedController(100.0))
    s = json.loads(r.to_json())
    for key in (
        "scenario",
        "fis",
        "steps",
        "max_abs_drift_cm",
        "mean_abs_drift_cm",
        "rms_cross_track_cm",
        "within_tolerance",
        "lost_events",
        "decision_ms_median",
    ):
        assert key in s
    for key in (
        "step",
        "y_cm",
        "pipeline_x_cm",
        "vehicle_x_cm",
        "drift_cm",
        "drift_pct",
        "cross_track_cm",
        "status",
    ):
        assert key in s["steps"][0]
    lines = r.to_csv().splitlines()
    assert lines[0].startswith("step,image,segment,x_m,y_m")
    assert len(lines) == 1 + len(r.steps)
    # RMS cross-track recomputed from the steps
    xt = np.array([st["cross_track_cm"] for st in s["steps"]])
    # (the steps are rounded to 0.01 cm in the JSON)
    assert s["rms_cross_track_cm"] == pytest.approx(math.sqrt(np.mean(xt**2)), abs=0.01)


def test_world_reuse_and_mismatch(paper_small: Scenario) -> None:
    w = World.from_scenario(paper_small)
    a = run_mission(paper_small, controller=FixedController(95.0), world=w)
    b = run_mission(paper_small, controller=FixedController(95.0))
    assert [s.x_m for s in a.steps] == [s.x_m for s in b.steps]
    with pytest.raises(ConfigError, match="world"):
        run_mission(paper_small, controller=FixedController(95.0), world=w, seed=99)


def test_bad_options(paper_small: Scenario) -> None:
    with pytest.raises(ConfigError, match="schedule"):
        run_mission(paper_small, controller=FixedController(), schedule="fast")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="set points"):
        run_mission(paper_small, controller=FixedController(90.0, n=3))
    with pytest.raises(ConfigError, match="steps_per_image"):
        run_mission(
            paper_small.updated({"perception.n_segments": 4}), controller=FixedController()
        )


def test_progress_and_controller_reset(paper_small: Scenario) -> None:
    seen: list[tuple[int, int]] = []
    ctrl = FixedController(90.0)
    r = run_mission(paper_small, controller=ctrl, progress=lambda d, t: seen.append((d, t)))
    assert [d for d, _ in seen] == [1, 2, 3, 4, 5]
    assert all(t >= d for d, t in seen)
    assert ctrl.resets == 1
    assert ctrl.calls == 1
    assert isinstance(r, MissionResult)


def test_cached_world_is_shared_for_equal_scenarios(paper_small: Scenario) -> None:
    from pipetrack.sim import cached_world

    a = cached_world(paper_small)
    assert cached_world(paper_small.updated({})) is a
    assert cached_world(paper_small, 5) is not a
    r = run_mission(paper_small, controller=FixedController(90.0), world=a)
    assert len(r.steps) == 5
