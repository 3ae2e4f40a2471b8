"""The steering controller, the shipped paper.fis and the lost-pipeline policy.

Reference behaviour comes from docs/steering.md (the rule table and the
policy) and the set-point convention of docs/architecture.md (90 straight,
< 90 left, > 90 right).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import load
from pipetrack.steering import (
    EXTRAPOLATE_SEGMENTS,
    PAPER_FIS,
    SHIPPED_SYSTEMS,
    LostPolicy,
    SteeringController,
    SteeringFisError,
    fill_invisible,
    load_steering_fis,
    search_side,
    set_points_from_features,
)

# One centroid-grid step of a 1e-4-of-range accurate centroid on [0, 180]
# (docs/fuzzy.md): the tolerance for symmetry and for "straight".
TOL_DEG = 180 * 1e-4 * 2


@dataclass
class FakePerception:
    features: npt.NDArray[np.float64]
    visible: npt.NDArray[np.bool_] = field(default_factory=lambda: np.ones(5, dtype=bool))
    status: str = "found"


def row(*, left: float = 0.1, right: float = 0.1, far: float = 0.5, near: float = 0.5):
    """x1..x6 for a segment: upper/lower areas equal per side, and positions."""
    return [left, right, left, right, far, near]


def mirror(features: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Left-right mirror of feature rows: swap x1/x2, x3/x4; positions about 0.5."""
    m = features[:, [1, 0, 3, 2, 4, 5]].copy()
    m[:, 4:6] = 1.0 - m[:, 4:6]
    return m


def test_paper_fis_has_the_papers_shape() -> None:
    # Paper Section 2.1: six inputs on [0.1, 1.0] with three terms each, one
    # output on [0, 180] with three terms, 13 rules, centroid.
    system = load_steering_fis("paper")
    assert len(system.inputs) == 6
    assert all(v.range == (0.1, 1.0) for v in system.inputs)
    assert all(len(v.terms) == 3 for v in system.inputs)
    assert system.outputs[0].range == (0.0, 180.0)
    assert [t.name for t in system.outputs[0].terms] == ["TurnLeft", "GoStraight", "TurnRight"]
    assert len(system.rules) == 13
    assert system.defuzz_method == "centroid"
    mfs = {t.mf for v in (*system.inputs, *system.outputs) for t in v.terms}
    assert mfs == {"gaussmf", "pimf"}  # paper Eqs. (5)-(7)


def test_pipe_dead_ahead_goes_straight() -> None:
    system = load_steering_fis(PAPER_FIS)
    s = set_points_from_features(system, [row(left=0.15, right=0.15)])
    assert s.shape == (1,)
    assert s[0] == pytest.approx(90.0, abs=TOL_DEG)


def test_pipe_on_the_left_turns_left_and_more_so_further_out() -> None:
    system = load_steering_fis("paper")
    s = set_points_from_features(
        system,
        [
            row(left=0.3, far=0.15, near=0.15),
            row(left=0.2, far=0.3, near=0.3),
            row(right=0.3, far=0.85, near=0.85),
        ],
    )
    assert s[0] < s[1] < 90.0 < s[2]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(0.1, 1.0),
            st.floats(0.1, 1.0),
            st.floats(0.1, 1.0),
            st.floats(0.1, 1.0),
            st.floats(0.1, 0.9),
            st.floats(0.1, 0.9),
        ),
        min_size=1,
        max_size=8,
    )
)
def test_mirrored_features_give_mirrored_set_points(rows: list[tuple[float, ...]]) -> None:
    system = load_steering_fis("paper")
    features = np.array(rows)
    s = set_points_from_features(system, features)
    s_mirror = set_points_from_features(system, mirror(features))
    assert np.all((s >= 0.0) & (s <= 180.0))
    np.testing.assert_allclose(s_mirror, 180.0 - s, atol=TOL_DEG)


def test_controller_tracks_with_five_set_points() -> None:
    ctrl = SteeringController()
    features = np.array([row(far=0.5 - 0.08 * k, near=0.5 - 0.08 * k) for k in range(5)])
    d = ctrl.decide(FakePerception(features))
    assert d.mode == "track"
    assert not d.lost
    assert d.set_points.shape == (5,)
    assert d.set_point == d.set_points[0]
    assert np.all(np.diff(d.set_points) < 0)  # the pipe drifts further left up the image
    assert d.fired.all()
    assert d.decision_ms >= 0.0
    assert set(d.to_dict()) >= {"set_points", "set_point", "mode", "lost", "reason"}


def test_invisible_segments_take_the_nearest_visible_set_point() -> None:
    points = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    visible = np.array([False, True, False, False, True])
    filled = fill_invisible(points, visible, method="nearest")
    np.testing.assert_array_equal(filled, [20, 20, 20, 50, 50])


def test_invisible_segments_continue_the_line_of_the_visible_ones() -> None:
    # The default: a buried stretch is interpolated, a pipe leaving the
    # picture continues its course (the line through the two nearest seen).
    points = np.array([0.0, 100.0, 0.0, 0.0, 130.0, 0.0, 0.0])
    visible = np.array([False, True, False, False, True, False, False])
    filled = fill_invisible(points, visible)
    np.testing.assert_allclose(filled, [90.0, 100.0, 110.0, 120.0, 130.0, 140.0, 150.0])
    # clipped into the output universe; one visible segment: its value
    steep = fill_invisible(np.array([170.0, 178.0, 0.0]), np.array([True, True, False]))
    np.testing.assert_allclose(steep, [170.0, 178.0, 180.0])
    one = fill_invisible(np.array([0.0, 70.0, 0.0]), np.array([False, True, False]))
    np.testing.assert_array_equal(one, [70.0, 70.0, 70.0])
    features = np.array([row(far=0.2, near=0.2)] * 2 + [row()] * 3)
    for fill in ("extrapolate", "nearest"):
        d = SteeringController(fill=fill).decide(
            FakePerception(features, visible=np.array([True, True, False, False, False]))
        )
        # the same features in both visible segments: the line is flat
        assert np.allclose(d.set_points[2:], d.set_points[1])
        assert not d.fired[2:].any()


def test_extrapolation_uses_the_least_squares_slope_of_the_three_nearest() -> None:
    # Bottom segment hidden (a dim frame's hot spot): it continues from the
    # nearest visible one with the least-squares slope of the three nearest,
    # here 10, 16, 20 at 1, 2, 3 -> slope 5, so 10 - 5 = 5 (the two nearest
    # alone would give 10 - 6 = 4). The far one (value 40) does not count.
    points = np.array([0.0, 10.0, 16.0, 20.0, 40.0])
    visible = np.array([False, True, True, True, True])
    np.testing.assert_allclose(fill_invisible(points, visible), [5.0, 10, 16, 20, 40])
    assert EXTRAPOLATE_SEGMENTS == 3
    # A pipe leaving the top: the mirror case, from the far end.
    rev = fill_invisible(points[::-1].copy(), visible[::-1].copy())
    np.testing.assert_allclose(rev, [40, 20, 16, 10, 5.0])
    # On a straight line the fit is exact whatever the number of points.
    line = np.array([50.0, 60.0, 70.0, 80.0, 0.0])
    np.testing.assert_allclose(
        fill_invisible(line, np.array([True, True, True, True, False])), [50, 60, 70, 80, 90]
    )


def test_a_lone_segment_counts_as_lost() -> None:
    # LostPolicy.min_segments (docs/steering.md): a pipe seen in one segment
    # only is held through like a lost one, not steered towards.
    ctrl = SteeringController()
    speck = np.array([row()] * 4 + [row(left=0.05, far=0.03, near=0.03)])
    lone = FakePerception(speck, np.array([False, False, False, False, True]), "low_confidence")
    d = ctrl.decide(lone)
    assert d.lost
    assert d.mode == "hold"
    np.testing.assert_array_equal(d.set_points, 90.0)
    assert "seen in 1 of 5 segments" in d.reason
    assert "min_segments 2" in d.reason
    # Two segments are enough to track.
    two = FakePerception(speck, np.array([False, False, False, True, True]), "found")
    assert SteeringController().decide(two).mode == "track"
    # min_segments=1: only an image with no pipe at all is lost.
    ctrl1 = SteeringController(lost_policy=LostPolicy(min_segments=1))
    d1 = ctrl1.decide(lone)
    assert d1.mode == "track"
    assert d1.set_points[0] < 45
    # A one-segment system (n = 1) can always track its single segment.
    single = FakePerception(np.array([row(far=0.3, near=0.3)]), np.array([True]))
    assert SteeringController().decide(single).mode == "track"


def test_bad_fill_method() -> None:
    with pytest.raises(ConfigError, match="fill"):
        SteeringController(fill="mean")  # type: ignore[arg-type]


def test_lost_policy_holds_then_searches_towards_last_sighting() -> None:
    ctrl = SteeringController(lost_policy=LostPolicy(hold_images=1, search_images=2))
    left = np.array([row(left=0.3, far=0.2, near=0.25)] * 5)
    assert ctrl.decide(FakePerception(left)).mode == "track"
    lost = FakePerception(np.full((5, 6), 0.1), np.zeros(5, dtype=bool), "lost")
    modes = [ctrl.decide(lost) for _ in range(6)]
    assert [d.mode for d in modes] == ["hold", "search", "search", "search", "search", "search"]
    assert all(d.lost for d in modes)
    np.testing.assert_array_equal(modes[0].set_points, 90.0)
    # Last seen on the left: search left for 2 images, then right for 4.
    assert [float(d.set_points[0]) for d in modes[1:]] == [60.0, 60.0, 120.0, 120.0, 120.0]
    assert "searching left" in modes[1].reason
    # Found again: back to tracking, and the count restarts.
    assert ctrl.decide(FakePerception(left)).mode == "track"
    assert ctrl.decide(lost).mode == "hold"


def test_reset_forgets_the_last_sighting() -> None:
    ctrl = SteeringController(lost_policy=LostPolicy(hold_images=0))
    ctrl.decide(FakePerception(np.array([row(far=0.2, near=0.2)] * 5)))
    lost = FakePerception(np.full((5, 6), 0.1), np.zeros(5, dtype=bool), "lost")
    assert ctrl.decide(lost).set_point < 90
    ctrl.reset()
    assert ctrl.decide(lost).set_point > 90  # never seen: the search starts right


@pytest.mark.parametrize(
    ("lost", "expected"),
    [(1, ("hold", 0)), (2, ("search", -1)), (3, ("search", -1)), (4, ("search", 1))],
)
def test_search_side_sequence(lost: int, expected: tuple[str, int]) -> None:
    policy = LostPolicy(hold_images=1, search_images=2)
    assert search_side(policy, images_lost=lost, last_side=-1) == expected


@pytest.mark.parametrize(
    "kwargs",
    [{"hold_images": -1}, {"search_angle_deg": 0.0}, {"search_images": 0}, {"min_segments": 0}],
)
def test_bad_policy_parameters_are_named(kwargs: dict[str, float]) -> None:
    name = next(iter(kwargs))
    with pytest.raises(ConfigError, match=name):
        LostPolicy(**kwargs)  # type: ignore[arg-type]


def test_a_system_without_the_steering_interface_is_refused(tmp_path: Path) -> None:
    text = PAPER_FIS.read_text()
    system = load(PAPER_FIS)
    changed = system.with_term_params("y1", "TurnLeft", (20.0, 35.0))  # still a steering FIS
    assert load_steering_fis(changed) is changed
    two_outputs = text.replace("NumOutputs=1", "NumOutputs=2")
    bad = tmp_path / "bad.fis"
    bad.write_text(
        two_outputs.replace(
            "[Rules]",
            "[Output2]\nName='y2'\nRange=[0 180]\nNumMFs=1\nMF1='a':'trimf',[0 90 180]\n\n[Rules]",
        )
        .replace(", 2 (", ", 2 1 (")
        .replace(", 1 (", ", 1 1 (")
        .replace(", 3 (", ", 3 1 (")
    )
    with pytest.raises(SteeringFisError, match="expected 1"):
        SteeringController(fis=bad)


def test_named_shipped_systems() -> None:
    assert load_steering_fis("paper").name == load(PAPER_FIS).name
    assert load_steering_fis("direct").name == "direct"
    assert set(SHIPPED_SYSTEMS) == {"paper", "paper_tuned", "direct"}
    assert all(path.is_file() for path in SHIPPED_SYSTEMS.values())


@settings(max_examples=50, deadline=None)
@given(rows=st.lists(st.tuples(*[st.floats(0.0, 1.0)] * 6), min_size=1, max_size=8))
def test_the_direct_baseline_is_the_position_the_features_name(
    rows: list[tuple[float, ...]],
) -> None:
    # direct.fis (docs/steering.md): s = 90 (x5 + x6) whatever the areas, so a mirrored image
    # gives the mirrored set point exactly, and x5 = x6 = x steers to 180 x ("lateral" mode)
    system = load_steering_fis("direct")
    features = np.array(rows)
    s = set_points_from_features(system, features)
    np.testing.assert_allclose(s, 90.0 * (features[:, 4] + features[:, 5]), atol=1e-9)
    np.testing.assert_allclose(
        set_points_from_features(system, mirror(features)), 180.0 - s, atol=1e-9
    )


def test_a_wider_output_universe_is_clipped_into_the_set_point_range() -> None:
    # docs/tuning.md, "Output margin": the set point is the output clipped into [0, 180]
    system = load(PAPER_FIS)
    out = system.outputs[0]
    wide = dataclasses.replace(
        system,
        outputs=(dataclasses.replace(out, range=(-60.0, 240.0)),),
    ).with_term_params("y1", "TurnLeft", (10.0, -40.0))
    assert load_steering_fis(wide) is wide
    far_left = np.array([row(left=0.1, right=0.0, far=0.0, near=0.0)])
    raw = wide.evaluate(far_left)[0, 0]
    assert raw < 0.0  # the centroid went past the end of [0, 180] ...
    assert set_points_from_features(wide, far_left)[0] == 0.0  # ... and the set point is 0
    decision = SteeringController(wide).decide(FakePerception(np.repeat(far_left, 5, axis=0)))
    np.testing.assert_array_equal(decision.set_points, 0.0)
    beyond = dataclasses.replace(system, outputs=(dataclasses.replace(out, range=(200.0, 300.0)),))
    with pytest.raises(SteeringFisError, match="overlaps \\[0, 180\\]"):
        load_steering_fis(beyond)
