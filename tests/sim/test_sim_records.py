"""One frame record and one summary type for the simulator and footage (issue 20, point 2).

The simulator's per-image record is the record ``pipetrack analyze`` writes
for a frame (:class:`pipetrack.records.FrameRecord`, schema in
docs/analyze.md) with the capture pose added; a mission's summary and an
analysis' summary share :class:`pipetrack.records.RunSummary`.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from sim_helpers import FixedController

import pipetrack.sim.metrics as metrics
from pipetrack.records import RECORD_KEYS, FrameRecord, RunSummary
from pipetrack.sim import (
    ImageRecord,
    MissionResult,
    MissionResults,
    MissionSummary,
    Scenario,
    run_mission,
)

#: The keys of summary.json in the order simulate wrote them before the split (docs/simulator.md).
SUMMARY_KEYS = (
    "scenario", "fis", "schedule", "seed", "oracle", "stop_reason", "completed", "n_images",
    "n_steps", "tolerance_cm", "steps", "max_abs_drift_cm", "mean_abs_drift_cm", "max_drift_pct",
    "rms_cross_track_cm", "max_abs_cross_track_cm", "within_tolerance",
    "steps_within_tolerance_pct", "lost_events", "lost_images", "search_steps", "distance_m",
    "mission_time_s", "mean_speed_m_per_s", "decision_ms_median", "perceive_ms_median",
    "fuzzy_ms_median", "render_ms_median", "controller_setup_ms", "paper_ms_per_image",
    "speedup_vs_paper",
)  # fmt: skip


@pytest.fixture(scope="module")
def flown(request: pytest.FixtureRequest) -> MissionResult:
    from sim_helpers import small

    from pipetrack.sim import builtin_scenario

    scenario: Scenario = small(builtin_scenario("paper")).updated({"mission.max_images": 2})
    return run_mission(scenario, controller=FixedController(95.0))


def test_an_image_record_is_a_frame_record_with_the_pose(flown: MissionResult) -> None:
    im = flown.images[0]
    assert isinstance(im, ImageRecord)
    assert isinstance(im, FrameRecord)
    assert im.status in ("found", "lost", "low_confidence")
    assert im.set_point == im.set_points[0] == 95.0
    assert len(im.features) == len(im.visible) == len(im.set_points) == 5
    assert all(len(row) == 6 for row in im.features)
    d = im.to_dict()
    assert tuple(d)[: len(RECORD_KEYS)] == RECORD_KEYS
    assert tuple(d)[len(RECORD_KEYS) :] == (
        "steps_before",
        "x_m",
        "y_m",
        "heading_deg",
        "lost",
        "decision_reason",
    )
    json.dumps(d, allow_nan=False)  # plain values
    # read back as footage's record: the shared fields survive unchanged
    back = FrameRecord.from_dict(json.loads(json.dumps(d)))
    for f in dataclasses.fields(FrameRecord):
        assert getattr(back, f.name) == getattr(im, f.name), f.name


def test_a_step_record_gives_its_fields_as_plain_values(flown: MissionResult) -> None:
    s = flown.steps[0]
    d = s.to_dict()
    assert list(d) == [f.name for f in dataclasses.fields(s)]
    assert d["features"] == list(s.features)
    assert {k: v for k, v in d.items() if k != "features"} == {
        k: v for k, v in s.row().items() if k in d
    }


def test_the_timings_of_an_image_follow_the_frame_record_keys(flown: MissionResult) -> None:
    for im in flown.images:
        t = im.timings_ms
        assert set(t) == {"decode", "perception", "decision", "total"}
        assert t["total"] == pytest.approx(t["decode"] + t["perception"] + t["decision"])
        assert im.compute_ms == t["perception"] + t["decision"]
    s = flown.summary
    assert s.render_ms_median == pytest.approx(
        float(np.median([im.timings_ms["decode"] for im in flown.images])), abs=1e-4
    )


def test_the_former_names_still_answer_with_a_deprecation_warning(flown: MissionResult) -> None:
    im = flown.images[0]
    for old, new in [
        ("perception", im.status),
        ("t_s", im.timestamp_s),
        ("render_ms", im.timings_ms["decode"]),
        ("perceive_ms", im.timings_ms["perception"]),
        ("decide_ms", im.timings_ms["decision"]),
    ]:
        with pytest.warns(DeprecationWarning, match=f"ImageRecord.{old} is deprecated"):
            assert getattr(im, old) == new


def test_the_mission_summary_is_a_run_summary_with_the_former_keys(flown: MissionResult) -> None:
    s = flown.summary
    assert isinstance(s, MissionSummary)
    assert isinstance(s, RunSummary)
    d = s.to_dict()
    assert tuple(d) == SUMMARY_KEYS
    assert json.loads(flown.to_json()) == json.loads(json.dumps(d))
    assert flown.to_dict() == d
    # read access by key, as the former dict
    assert s["n_steps"] == s.n_steps == len(flown.steps)
    assert dict(s) == d
    assert "max_abs_drift_cm" in s
    assert len(s) == len(SUMMARY_KEYS)
    with pytest.raises(KeyError):
        s["nope"]


def test_mission_results_are_a_sequence_with_a_plot(flown: MissionResult) -> None:
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    many = MissionResults([flown, flown])
    assert len(many) == 2
    assert many[0] is flown
    assert list(many) == [flown, flown]
    assert isinstance(many[:1], MissionResults)
    assert len(many[:1]) == 1
    assert many.to_dict() == [flown.to_dict(), flown.to_dict()]
    fig = many.plot(titles=["a", "b"])
    assert [ax.get_title() for ax in fig.axes if ax.get_visible()] == ["a", "b"]
    plt.close(fig)
    fig = flown.plot()
    assert len(fig.axes) >= 1
    plt.close(fig)


def test_sim_metrics_still_names_everything_it_had() -> None:
    from pipetrack.sim import records, result, summary

    assert metrics.ImageRecord is records.ImageRecord
    assert metrics.StepRecord is records.StepRecord
    assert metrics.MissionResult is result.MissionResult
    assert metrics.STOP_REASONS is result.STOP_REASONS
    assert metrics.summarize is summary.summarize
    assert metrics.PAPER_MS_PER_IMAGE == 60_000.0
