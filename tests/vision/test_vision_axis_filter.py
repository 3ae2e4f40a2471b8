"""The Kalman filter on the pipe's axis and the Tracker's use of it (issue 19, point 4)."""

from __future__ import annotations

import dataclasses
import statistics

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.steering import SteeringController
from pipetrack.vision import SceneSpec, Tracker, render_scene
from pipetrack.vision.axis_filter import (
    AxisFilter,
    AxisFilterOptions,
    chi2_quantile,
    gate,
    model_matrices,
    nis,
    predict,
    update,
)
from pipetrack.vision.tracker import axis_of_end_points, end_points_of_axis

MODELS = ("constant-velocity", "random-walk")


# --------------------------------------------------------------------------
# The pure core
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("probability", "dof", "expected"),
    [
        # Abramowitz & Stegun, Handbook of Mathematical Functions, table 26.8
        # (also NIST/SEMATECH e-Handbook, sec. 1.3.6.7.4), 3 decimals.
        (0.99, 2, 9.210),  # the 2-dof gate, Bar-Shalom et al. 2001 table 1.5.4-1
        (0.95, 2, 5.991),
        (0.99, 1, 6.635),
        (0.95, 1, 3.841),
        (0.99, 4, 13.277),
        (0.999, 3, 16.266),
    ],
)
def test_chi2_quantile_matches_the_tables(probability: float, dof: int, expected: float) -> None:
    # the tables give 3 decimals: half a unit of the last one
    assert chi2_quantile(probability, dof=dof) == pytest.approx(expected, abs=5e-4)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.001, 0.999))
def test_chi2_quantile_has_the_closed_forms(p: float) -> None:
    # chi2 with 2 dof is exponential: Pr(X <= t) = 1 - exp(-t / 2); with 1 dof
    # it is the square of a standard normal: t = z((1 + p) / 2)^2 (Abramowitz
    # & Stegun 26.4.4); the second goes through the incomplete-gamma bisection.
    assert chi2_quantile(p, dof=2) == pytest.approx(-2 * np.log1p(-p), rel=1e-14)
    z = statistics.NormalDist().inv_cdf((1 + p) / 2)
    assert chi2_quantile(p, dof=1) == pytest.approx(z * z, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0.01, 0.98),
    st.floats(0.001, 0.019),
    st.integers(1, 6),
)
def test_gate_threshold_is_monotone(p: float, dp: float, dof: int) -> None:
    assert chi2_quantile(p, dof=dof) < chi2_quantile(p + dp, dof=dof)
    assert chi2_quantile(p, dof=dof) < chi2_quantile(p, dof=dof + 1)


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(MODELS),
    st.floats(1e-3, 0.2),
    st.floats(1e-3, 0.2),
    st.lists(
        st.one_of(st.none(), st.tuples(st.floats(-2.0, 3.0), st.floats(-2.0, 3.0))),
        min_size=1,
        max_size=40,
    ),
)
def test_covariance_stays_symmetric_positive_definite(
    model: str, q: float, r: float, zs: list[tuple[float, float] | None]
) -> None:
    F, Q, H, R = model_matrices(model, process_sigma_frac=q, measurement_sigma_frac=r)  # type: ignore[arg-type]
    n = F.shape[0]
    x, P = np.zeros(n), np.eye(n) * r * r
    for z in zs:
        x, P = predict(x, P, F, Q)
        if z is not None:
            x, P, _, S = update(x, P, z, H, R)
            assert np.array_equal(S, S.T)
        assert np.array_equal(P, P.T)
        assert np.linalg.eigvalsh(P).min() > 0.0


def test_update_is_the_textbook_scalar_case() -> None:
    # One coordinate: K = P / (P + R), x = x + K (z - x), P = (1 - K) P
    # (Kalman 1960; the Joseph form gives the same number).
    x, P, y, S = update([0.5], [[4.0]], [1.5], [[1.0]], [[1.0]])
    assert x[0] == pytest.approx(0.5 + 0.8 * 1.0)
    assert P[0, 0] == pytest.approx(0.8)
    assert (y[0], S[0, 0]) == (1.0, 5.0)
    assert float(nis(y, S)) == pytest.approx(0.2)
    assert bool(gate(y, S, threshold=0.2))
    assert not bool(gate(y, S, threshold=0.19))


def test_the_core_broadcasts_over_a_batch() -> None:
    F, Q, H, R = model_matrices(
        "constant-velocity", process_sigma_frac=0.01, measurement_sigma_frac=0.02
    )
    rng = np.random.default_rng(1)
    xs = rng.normal(size=(5, 4))
    Ps = np.stack([np.eye(4) * (k + 1) * 1e-3 for k in range(5)])
    zs = rng.normal(size=(5, 2))
    xb, Pb = predict(xs, Ps, F, Q)
    xb, Pb, yb, Sb = update(xb, Pb, zs, H, R)
    for k in range(5):
        x1, P1 = predict(xs[k], Ps[k], F, Q)
        x1, P1, y1, S1 = update(x1, P1, zs[k], H, R)
        np.testing.assert_allclose(xb[k], x1, rtol=1e-12)
        np.testing.assert_allclose(Pb[k], P1, rtol=1e-12)
        assert nis(yb, Sb)[k] == pytest.approx(float(nis(y1, S1)), rel=1e-12)


#: The class's step repeats OpenBLAS's 2 x 2 solve operation for operation (bit for
#: bit there); another LAPACK (Accelerate, MKL) may round the pure functions' solve
#: a few ulps apart, so elsewhere the agreement is to 1e-12.
_OPENBLAS = (
    "openblas"
    in str(np.show_config(mode="dicts")["Build Dependencies"]["lapack"].get("name", "")).lower()
)


def _same(got: np.ndarray, want: np.ndarray) -> None:
    if _OPENBLAS:
        np.testing.assert_array_equal(got, want)
    else:  # pragma: no cover - numpy built on another LAPACK
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("model", MODELS)
def test_the_class_agrees_with_the_pure_functions(model: str) -> None:
    # filterpy's test_kf.py::test_procedure_form: the stateful wrapper and the
    # procedures it wraps give the same state and covariance at every step.
    options = AxisFilterOptions(model=model, max_missed_frames=3)  # type: ignore[arg-type]
    f = AxisFilter(options)
    F, Q, H, R = model_matrices(
        options.model,
        process_sigma_frac=options.process_sigma_frac,
        measurement_sigma_frac=options.measurement_sigma_frac,
    )
    rng = np.random.default_rng(7)
    truth = 0.5 + 0.1 * np.sin(np.arange(30)[:, None] / 6.0 + np.array([0.0, 0.4]))
    zs: list[np.ndarray | None] = list(truth + rng.normal(0.0, 0.02, truth.shape))
    zs[10] = zs[11] = None  # a gap
    zs[20] = np.array([0.95, 0.9])  # a jump
    first = zs[0]
    assert first is not None
    x = np.zeros(F.shape[0])
    x[:2] = first
    P = np.zeros_like(F)
    P[:2, :2] = R
    if F.shape[0] == 4:
        P[2:, 2:] = options.initial_sigma_frac**2 * np.eye(2)
    assert f.step(first).mode == "init"
    for z in zs[1:]:
        x, P = predict(x, P, F, Q)
        step = f.step(z)
        if z is not None:
            x_new, P_new, y, S = update(x, P, z, H, R)
            if bool(gate(y, S, threshold=options.gate_threshold)):
                x, P = x_new, P_new
                assert step.mode == "update"
            else:
                assert step.mode == "refused"
        else:
            assert step.mode == "predict"
        assert f.x is not None
        assert f.P is not None
        _same(f.x, x)
        _same(f.P, P)
        _same(np.array(step.axis), x[:2])


def test_smoothing_reduces_the_error_of_a_noisy_axis() -> None:
    # A slowly swaying axis, measured with noise of std 0.03 picture widths.
    rng = np.random.default_rng(19)
    k = np.arange(200)[:, None]
    truth = 0.5 + 0.15 * np.sin(2 * np.pi * k / 80 + np.array([0.0, 0.5]))
    meas = truth + rng.normal(0.0, 0.03, truth.shape)
    # q of each model from the sway: speed up to 0.012 per frame, so a random
    # walk needs q = 0.02 (with q = 0.01 it lags and refuses); acceleration
    # up to 0.001 per frame squared, well inside q = 0.01.
    for model, q in (("constant-velocity", 0.01), ("random-walk", 0.02)):
        f = AxisFilter(
            AxisFilterOptions(model=model, process_sigma_frac=q, measurement_sigma_frac=0.03)  # type: ignore[arg-type]
        )
        out = np.array([f.step(z).axis for z in meas])
        raw_rms = np.sqrt(np.mean((meas - truth) ** 2))
        filt_rms = np.sqrt(np.mean((out - truth)[20:] ** 2))
        # Steady-state gains near 0.5 (q/r = 1/3 and 2/3): the filter averages
        # about two measurements, the error falls by ~1/sqrt(2) at least.
        assert filt_rms < 0.75 * raw_rms, model


def test_the_filter_commutes_with_the_mirror() -> None:
    rng = np.random.default_rng(3)
    zs = 0.4 + 0.003 * np.arange(40)[:, None] + 0.02 * rng.standard_normal((40, 2))
    zs[25] = (0.98, 0.99)  # refused in both
    a, b = AxisFilter(), AxisFilter()
    for z in zs:
        sa, sb = a.step(z), b.step(1.0 - z)
        assert sa.mode == sb.mode
        assert sa.axis is not None
        assert sb.axis is not None
        np.testing.assert_allclose(np.add(sa.axis, sb.axis), 1.0, atol=1e-12)
        assert sa.nis == pytest.approx(sb.nis, rel=1e-9, nan_ok=True)
    assert [a.step(z).mode for z in ((0.9, 0.9),)] == ["refused"]


def test_after_too_many_missed_frames_it_gives_up() -> None:
    f = AxisFilter(AxisFilterOptions(max_missed_frames=2))
    assert f.step((0.4, 0.45)).mode == "init"
    assert [f.step(None).mode for _ in range(3)] == ["predict", "predict", "gave_up"]
    assert f.x is None
    assert f.step(None).mode == "off"
    assert f.step((0.6, 0.6), usable=False).mode == "off"  # low confidence: no start
    assert f.step((0.6, 0.6)).mode == "init"


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("model", "kinematic"),
        ("process_sigma_frac", 0.0),
        ("measurement_sigma_frac", float("nan")),
        ("initial_sigma_frac", 2.0),
        ("gate_probability", 1.0),
        ("max_missed_frames", -1),
        ("max_missed_frames", True),
    ],
)
def test_bad_options_are_named(option: str, value: object) -> None:
    with pytest.raises(ConfigError, match=option):
        AxisFilterOptions(**{option: value})  # type: ignore[arg-type]


def test_bad_tracker_axis_filter() -> None:
    with pytest.raises(ConfigError, match="axis_filter"):
        Tracker(axis_filter=True)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="probability"):
        chi2_quantile(1.5, dof=2)
    with pytest.raises(ConfigError, match="dof"):
        chi2_quantile(0.5, dof=0)


# --------------------------------------------------------------------------
# The Tracker
# --------------------------------------------------------------------------


def _scene(offset: float, angle: float = 4.0, seed: int = 0) -> np.ndarray:
    return render_scene(
        SceneSpec(
            offset_frac=offset, angle_deg=angle, width_near_px=50, width_far_px=30, seed=seed
        )
    ).image


def _drift(n: int) -> list[np.ndarray]:
    """A pipe drifting slowly right: 0.02 of the half width per frame."""
    return [_scene(-0.3 + 0.02 * k, seed=k) for k in range(n)]


BLANK = np.full((480, 640, 3), 100, np.uint8)


def test_the_measurement_round_trips_through_end_points() -> None:
    picture = (10, 470, 20, 620)
    axis = (0.3, 0.55)
    ends = end_points_of_axis(axis, picture, rows_frac=(0.9, 0.2))
    back = axis_of_end_points(ends, picture)
    assert back is not None
    np.testing.assert_allclose(back, axis, atol=1e-12)
    # a horizontal axis has no column at a row
    assert axis_of_end_points(((200.0, 30.0), (200.0, 600.0)), picture) is None


def test_found_frames_update_and_pass_through() -> None:
    frames = _drift(6)
    plain, tracked = Tracker(axis_filter=None), Tracker()
    for k, frame in enumerate(frames):
        a, b = plain.update(frame), tracked.update(frame)
        assert a.track is None
        assert b.track is not None
        assert b.track.mode == ("init" if k == 0 else "update")
        # the steering sees the perception unchanged
        assert np.array_equal(a.features, b.features)
        assert (a.status, a.reason, a.end_points) == (b.status, b.reason, b.end_points)
        assert b.track.measured is not None
        assert b.track.axis is not None
        assert abs(b.track.axis[0] - b.track.measured[0]) < 0.05


def test_a_single_outlier_jump_is_refused_and_the_axis_stays() -> None:
    tracker = Tracker()
    for frame in _drift(6):
        before = tracker.update(frame)
    assert before.track is not None
    assert before.track.axis is not None
    jumped = tracker.update(_scene(0.6, angle=-10.0, seed=50))
    assert jumped.track is not None
    assert jumped.track.mode == "refused"
    assert jumped.track.nis > jumped.track.threshold == pytest.approx(9.2103, abs=1e-4)
    assert jumped.status == "low_confidence"
    assert "axis jump refused" in jumped.reason
    # the reported pipe is the predicted one, left of centre like the last
    assert jumped.track.axis is not None
    np.testing.assert_allclose(jumped.track.axis, before.track.axis, atol=0.03)
    assert jumped.end_points is not None
    assert jumped.end_points.near[1] < 320
    assert np.all(jumped.features[jumped.visible, 4:6] < 0.5)
    assert np.array_equal(jumped.visible, before.visible)
    # ...so the vehicle is not steered towards the jump (right: > 90)
    ctrl = SteeringController()
    toward_old = ctrl.decide(before).set_points
    on_jump = ctrl.decide(jumped).set_points
    assert not ctrl.decide(jumped).lost
    np.testing.assert_allclose(on_jump, toward_old, atol=5.0)
    # the next frame of the followed pipe is accepted again
    back = tracker.update(_scene(-0.3 + 0.02 * 6, seed=6))
    assert back.track is not None
    assert back.track.mode == "update"
    assert back.status == "found"


def test_a_few_missing_frames_are_bridged_by_prediction() -> None:
    tracker = Tracker()
    for frame in _drift(6):
        seen = tracker.update(frame)
    bridged = [tracker.update(BLANK) for _ in range(3)]
    for k, b in enumerate(bridged, start=1):
        assert b.track is not None
        assert b.track.mode == "predict"
        assert b.track.missed == k
        assert b.status == "low_confidence"
        assert "pipe not measured" in b.reason
        assert f"frame {k} of at most 5" in b.reason
        assert b.visible.sum() >= 4
        assert not SteeringController().decide(b).lost
        assert b.mask.any()
    # a drifting pipe is predicted to keep drifting (constant velocity)
    assert seen.track is not None
    assert seen.track.axis is not None
    assert bridged[-1].track is not None
    assert bridged[-1].track.axis is not None
    assert bridged[-1].track.axis[0] > seen.track.axis[0]
    assert tracker.last is seen  # the last sighting is still the real one
    again = tracker.update(_scene(-0.3 + 0.02 * 9, seed=9))
    assert again.track is not None
    assert again.track.mode == "update"


def test_after_too_many_it_gives_up_and_reports_lost() -> None:
    tracker = Tracker(axis_filter=AxisFilterOptions(max_missed_frames=2))
    for frame in _drift(4):
        tracker.update(frame)
    results = [tracker.update(BLANK) for _ in range(4)]
    assert [r.track.mode for r in results if r.track] == ["predict", "predict", "gave_up", "off"]
    assert [r.status for r in results] == ["low_confidence", "low_confidence", "lost", "lost"]
    assert "gave up after 3 frames" in results[2].reason
    assert SteeringController().decide(results[2]).lost
    restart = tracker.update(_scene(0.2, seed=9))
    assert restart.track is not None
    assert restart.track.mode == "init"


def test_a_refused_jump_at_the_give_up_frame_is_reported_lost() -> None:
    tracker = Tracker(axis_filter=AxisFilterOptions(max_missed_frames=0))
    for frame in _drift(4):
        tracker.update(frame)
    jumped = tracker.update(_scene(0.7, angle=-10.0, seed=51))
    assert jumped.track is not None
    assert jumped.track.mode == "gave_up"
    assert jumped.status == "lost"
    assert "axis jump refused" in jumped.reason
    assert "gave up" in jumped.reason
    assert not jumped.visible.any()
    assert not jumped.mask.any()
    assert jumped.end_points is None


def test_a_mirrored_sequence_gives_the_mirrored_axis() -> None:
    # Perception of a mirrored frame is mirrored to a pixel (regions.py's
    # OR-pooling and OpenCV's rasterisation are not exactly symmetric): the
    # axis to 1/640 of the width, the areas to a few pixels in a segment.
    frames = [*_drift(5), BLANK, BLANK, _scene(0.7, angle=-10.0, seed=52), _scene(-0.2, seed=8)]
    a, b = Tracker(), Tracker()
    for frame in frames:
        ra, rb = a.update(frame), b.update(np.ascontiguousarray(frame[:, ::-1]))
        assert ra.track is not None
        assert rb.track is not None
        assert (ra.track.mode, ra.status) == (rb.track.mode, rb.status)
        if ra.track.axis is not None:
            assert rb.track.axis is not None
            np.testing.assert_allclose(np.add(ra.track.axis, rb.track.axis), 1.0, atol=1 / 640)
            # features: areas swap left and right, positions mirror
            np.testing.assert_allclose(ra.features[:, [1, 0, 3, 2]], rb.features[:, :4], atol=0.01)
            np.testing.assert_allclose(ra.features[:, 4:], 1.0 - rb.features[:, 4:], atol=1 / 640)


def test_without_memory_there_is_no_filter_and_reset_forgets_it() -> None:
    frames = _drift(3)
    assert Tracker(memory=False).update(frames[0]).track is None
    tracker = Tracker()
    for frame in frames:
        tracker.update(frame)
    tracker.reset()
    first = tracker.update(frames[0])
    assert first.track is not None
    assert first.track.mode == "init"
    as_dict = first.track.to_dict()
    assert as_dict["mode"] == "init"
    assert as_dict["nis"] is None


def test_the_default_is_written_once() -> None:
    import inspect

    from pipetrack.vision.tracker import DEFAULT_AXIS_FILTER

    default = inspect.signature(Tracker).parameters["axis_filter"].default
    assert default is DEFAULT_AXIS_FILTER
    assert default == AxisFilterOptions()
    assert dataclasses.replace(default, max_missed_frames=1).max_missed_frames == 1


def _procedure_step(
    x: np.ndarray, P: np.ndarray, z: tuple[float, float] | None, usable: bool, f: AxisFilter
) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """One step of the filter in the pure functions: ``(x, P, nis, accepted)``."""
    x, P = predict(x, P, f.F, f.Q)
    if z is None:
        return x, P, float("nan"), False
    x_new, P_new, y, S = update(x, P, z, f.H, f.R)
    value = float(nis(y, S))
    if value <= f.threshold and usable:
        return x_new, P_new, value, True
    return x, P, value, False


_z = st.tuples(st.floats(-0.5, 1.5), st.floats(-0.5, 1.5))


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(MODELS),
    st.floats(1e-3, 0.05),
    st.floats(1e-3, 0.05),
    st.lists(st.tuples(st.one_of(st.none(), _z), st.booleans()), min_size=2, max_size=40),
)
def test_the_scalar_step_agrees_with_the_pure_functions(
    model: str, q: float, r: float, steps: list[tuple[tuple[float, float] | None, bool]]
) -> None:
    # The class steps in plain floats (issue 24). Predicting and forming the
    # innovation multiply only by F's and H's zeros and ones, so a frame
    # without an accepted measurement must give the pure functions' bytes;
    # the update's 2 x 2 solve follows LAPACK's LU in its order of operations
    # (OpenBLAS's bits on x86-64: issue 24's identity check), and another
    # LAPACK may round it differently, by a few units in the last place times
    # the condition number of S (< 1e3 here): hence rtol 1e-12 after an update.
    options = AxisFilterOptions(
        model=model,  # type: ignore[arg-type]
        process_sigma_frac=q,
        measurement_sigma_frac=r,
        max_missed_frames=3,
    )
    f = AxisFilter(options)
    for z, usable in steps:
        before = None if f.x is None or f.P is None else (f.x.copy(), f.P.copy())
        step = f.step(z, usable=usable)
        if before is None or step.mode == "gave_up":
            continue
        x, P, value, accepted = _procedure_step(*before, z, usable, f)
        assert f.x is not None
        assert f.P is not None
        assert (step.mode == "update") == accepted or abs(value - f.threshold) < 1e-9
        if not accepted:
            np.testing.assert_array_equal(f.x, x)
            np.testing.assert_array_equal(f.P, P)
        else:
            np.testing.assert_allclose(f.x, x, rtol=1e-12, atol=0.0)
            np.testing.assert_allclose(f.P, P, rtol=1e-12, atol=1e-300)
        if z is not None:
            assert step.nis == pytest.approx(value, rel=1e-12)


def test_replaced_matrices_are_stepped_by_the_pure_functions() -> None:
    # The scalar step reads F, Q, H and R once (they are read-only); a filter
    # given other matrices steps with the pure functions on them.
    f = AxisFilter()
    with pytest.raises(ValueError, match="read-only"):
        f.Q[0, 0] = 1.0
    f.Q = 4.0 * f.Q  # a larger process noise
    f.step((0.5, 0.5))
    x, P = f.x, f.P
    assert x is not None
    assert P is not None
    f.step((0.52, 0.5))
    expected = _procedure_step(x, P, (0.52, 0.5), True, f)
    assert f.x is not None
    np.testing.assert_array_equal(f.x, expected[0])
    np.testing.assert_array_equal(f.P, expected[1])
