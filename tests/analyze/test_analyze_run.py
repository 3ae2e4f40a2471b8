"""``pipetrack.analyze``: per-frame results over generated footage, bounds, faults.

Reference geometry: conftest.py draws frame i's pipe from column 112 + i at
the bottom row to column 144 + i at the top row of a 320 x 240 frame (width
28 px), written at 25 fps, so the near end point is (239, 112 + i), the far
one (0, 144 + i) and the direction atan(32 / 239) = 7.6 degrees to the right.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

import pipetrack
from pipetrack.analysis import Analysis, FrameResult, ResultWriter, analyze, read_records
from pipetrack.errors import ConfigError, SourceError
from pipetrack.io import IterableSource
from pipetrack.vision import Tracker, perceive


def test_pipetrack_analyze_is_the_analysis_entry_point() -> None:
    assert pipetrack.analyze is analyze


def test_video_gives_one_result_per_frame(media: dict[str, Path]) -> None:
    with analyze(media["mp4"]) as run:
        results = list(run)
    assert isinstance(run, Analysis)
    assert [r.index for r in results] == list(range(40))
    assert [r.timestamp_s for r in results] == pytest.approx([i / 25.0 for i in range(40)])
    for r in results:
        assert isinstance(r, FrameResult)
        assert r.ok
        assert r.status == "found"
        record = r.record
        assert record.features is not None
        assert np.shape(record.features) == (5, 6)
        assert np.all((np.asarray(record.features) >= 0.0) & (np.asarray(record.features) <= 1.0))
        assert record.set_points is not None
        assert len(record.set_points) == 5
        assert all(0.0 <= s <= 180.0 for s in record.set_points)
        assert record.set_point == record.set_points[0]
        assert record.mode == "track"
        assert record.visible == (True,) * 5
        assert set(record.timings_ms) == {"decode", "perception", "decision", "total", "latency"}
        assert record.timings_ms["total"] >= record.timings_ms["perception"]
    summary = run.summary
    assert (summary.records, summary.frames_found, summary.frames_failed) == (40, 40, 0)
    assert summary.frames_expected == 40
    assert summary.stopped_by == "end"
    assert summary.timings_ms["perception"].count == 40
    assert not run.source.is_open  # closed when the iteration ended


def test_geometry_passes_through_in_input_pixels(media: dict[str, Path]) -> None:
    with analyze(media["mp4"], max_frames=30) as run:
        results = list(run)
    direction = math.degrees(math.atan2(32, 239))
    for r in results:
        assert r.record.end_points is not None
        (near_row, near_col), (far_row, far_col) = r.record.end_points
        # tolerance: the anti-aliased 28 px line and mp4v compression, ~2 px
        assert near_row == pytest.approx(239, abs=2)
        assert near_col == pytest.approx(112 + r.index, abs=2)
        assert far_row == pytest.approx(0, abs=2)
        assert far_col == pytest.approx(144 + r.index, abs=2)
        assert r.record.direction_deg == pytest.approx(direction, abs=1.0)
    # the pipe is left of centre at the bottom: the controller turns left (< 90)
    assert all(r.set_point is not None and r.set_point < 90.0 for r in results[:10])


def test_prefetch_changes_nothing_but_the_speed(media: dict[str, Path]) -> None:
    with analyze(media["avi"], prefetch=0) as run:
        one_thread = [r.record for r in run]
    with analyze(media["avi"], prefetch=3) as run:
        read_ahead = [r.record for r in run]
    assert [(r.index, r.features, r.set_points) for r in one_thread] == [
        (r.index, r.features, r.set_points) for r in read_ahead
    ]
    with pytest.raises(ConfigError, match="prefetch"):
        analyze(media["avi"], prefetch=-1)


def test_memory_off_is_perceive_frame_by_frame(media: dict[str, Path]) -> None:
    with analyze(media["avi"], memory=False, max_frames=8) as run:
        for r in run:
            assert r.frame.image is not None
            assert r.perception is not None
            expected = perceive(r.frame.image)
            assert np.array_equal(r.perception.features, expected.features)
            assert r.record.band == expected.band


def test_lost_frames_make_a_lost_interval(media: dict[str, Path]) -> None:
    # Without the axis filter, which bridges the first 5 (the next test).
    with analyze(media["lost_mp4"], tracker=Tracker(axis_filter=None)) as run:
        results = list(run)
    # conftest drew no pipe in frames 10..15
    assert [r.index for r in results if r.status == "lost"] == list(range(10, 16))
    assert all(r.record.mode in ("hold", "search") for r in results[10:16])
    summary = run.summary
    assert [(i.start_index, i.end_index) for i in summary.lost_intervals] == [(10, 15)]
    assert summary.lost_intervals[0].start_s == pytest.approx(0.4)
    assert summary.frames_lost == 6
    assert summary.frames_found == 24


def test_the_axis_filter_bridges_five_lost_frames_then_gives_up(media: dict[str, Path]) -> None:
    # Default tracker: frames 10..14 are steered on the predicted axis
    # (max_missed_frames = 5), frame 15 is lost (docs/vision.md, *Tracking
    # over frames*).
    with analyze(media["lost_mp4"]) as run:
        results = list(run)
    assert [r.index for r in results if r.status == "lost"] == [15]
    for r in results[10:15]:
        assert r.status == "low_confidence"
        assert r.record.mode == "track"
        assert "pipe not measured; steering on the predicted axis" in str(r.record.reason)
    assert "axis filter gave up after 6 frames" in str(results[15].record.reason)
    assert results[15].record.mode == "hold"
    assert [(i.start_index, i.end_index) for i in run.summary.lost_intervals] == [(15, 15)]


def test_corrupt_image_becomes_an_error_record_and_the_run_goes_on(
    media: dict[str, Path],
) -> None:
    with analyze(media["bad_folder"], fps=2.0) as run:
        results = list(run)
    assert [r.index for r in results] == list(range(8))
    assert [r.index for r in results if not r.ok] == [4]
    bad = results[4]
    assert bad.status == "error"
    assert bad.error is not None
    assert "frame5.png" in bad.error
    assert bad.record.features is None
    assert bad.set_point is None
    assert bad.record.name == "frame5.png"
    assert results[5].timestamp_s == pytest.approx(2.5)  # index / fps
    assert run.summary.frames_failed == 1
    assert run.summary.records == 8


def test_truncated_video_ends_with_an_error_record(media: dict[str, Path]) -> None:
    with analyze(media["truncated_avi"]) as run:
        results = list(run)
    assert results[-1].status == "error"
    assert "truncated" in (results[-1].error or "")
    assert all(r.ok for r in results[:-1])
    assert run.summary.frames_failed == 1


def test_frame_perception_rejects_is_an_error_record() -> None:
    good = np.full((120, 160, 3), 60, np.uint8)
    tiny = np.zeros((8, 8, 3), np.uint8)  # below perception's smallest accepted side
    with analyze(IterableSource([good, tiny, good], fps=5.0)) as run:
        results = list(run)
    assert [r.status == "error" for r in results] == [False, True, False]
    assert "frame 1" in (results[1].error or "")


def test_unreadable_source_raises_before_any_frame(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match="no such file"):
        analyze(tmp_path / "missing.mp4")
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"RIFF" + bytes(1000))
    with pytest.raises(SourceError, match=str(bad)):
        analyze(bad)


def test_max_frames_and_duration_bound_a_run(media: dict[str, Path]) -> None:
    with analyze(media["mp4"], max_frames=7) as run:
        assert len(list(run)) == 7
    assert run.summary.stopped_by == "max_frames"
    with analyze(media["mp4"], duration_s=0.5) as run:
        stamps = [r.timestamp_s for r in run]
    # source time for files: frames at 0, 0.04, ..., 0.48 s are inside 0.5 s
    assert stamps == pytest.approx([i / 25.0 for i in range(13)])
    assert run.summary.stopped_by == "duration"


def test_stop_finishes_the_current_frame_then_ends(media: dict[str, Path]) -> None:
    run = analyze(media["mp4"])
    seen = []
    for r in run:
        seen.append(r.index)
        if r.index == 4:
            run.stop("SIGINT")
    assert seen == [0, 1, 2, 3, 4]
    assert run.summary.stopped_by == "SIGINT"
    assert run.summary.interrupted
    assert not run.source.is_open


def test_close_mid_run_releases_the_source(media: dict[str, Path]) -> None:
    run = analyze(media["mp4"])
    next(run)
    next(run)
    run.close()
    assert not run.source.is_open
    assert run.finished
    assert run.summary.records == 2
    assert run.summary.stopped_by == "stop"
    with pytest.raises(StopIteration):
        next(run)


def test_close_before_the_first_frame_releases_the_source(media: dict[str, Path]) -> None:
    run = analyze(media["mp4"])
    assert run.source.is_open  # analyze() opens the source at once
    run.close()
    assert not run.source.is_open
    assert run.summary.records == 0
    assert run.summary.stopped_by == "stop"


def test_option_conflicts_are_config_errors(media: dict[str, Path]) -> None:
    with pytest.raises(ConfigError, match="tracker"):
        analyze(media["mp4"], tracker=Tracker(), band=(100, 200))
    with pytest.raises(ConfigError, match="max_frames"):
        analyze(media["mp4"], max_frames=0)
    with pytest.raises(ConfigError, match="duration_s"):
        analyze(media["mp4"], duration_s=-1.0)
    with pytest.raises(ConfigError, match="band"):
        analyze(media["mp4"], band=(200, 100))


def test_annotated_frames_have_the_source_size(media: dict[str, Path]) -> None:
    with analyze(media["bad_folder"]) as run:
        results = list(run)
    good, bad = results[0].overlay(), results[4].overlay(size_hw=(240, 320))
    assert good.shape == (240, 320, 3)
    assert good.dtype == np.uint8
    assert not np.array_equal(good, results[0].frame.image), "the overlay is drawn"
    assert bad.shape == (240, 320, 3)


def test_result_writer_keeps_video_frames_and_records_aligned(
    media: dict[str, Path], tmp_path: Path
) -> None:
    records, video = tmp_path / "run.jsonl", tmp_path / "run.mp4"
    with (
        analyze(media["bad_folder"], fps=5.0) as run,
        ResultWriter(
            records=records, annotate=video, fps=5.0, frame_size_hw=run.source.frame_size
        ) as writer,
    ):
        for r in run:
            writer.write(r)
    back = read_records(records)
    assert [r.index for r in back] == list(range(8))
    assert back[4].status == "error"
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(back)  # error frame: a placeholder
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(5.0)
    cap.release()


# -- real-time mode ------------------------------------------------------------------


def fast_camera(gen: SimpleNamespace, n: int | None, *, period_s: float) -> Iterator[np.ndarray]:
    """A camera faster than the analysis: pre-drawn frames released every period_s."""
    frames = list(gen.moving_pipe_frames(8))
    k = 0
    while n is None or k < n:
        time.sleep(period_s)
        yield frames[k % len(frames)]
        k += 1


def test_realtime_drops_stale_frames_and_measures_latency(gen: SimpleNamespace) -> None:
    source = IterableSource(fast_camera(gen, 120, period_s=0.0005), live=True)
    with analyze(source, realtime=True) as run:
        results = list(run)
    summary = run.summary
    assert summary.realtime
    assert summary.stopped_by == "end"
    assert summary.frames_read == 120  # every captured frame is a record or a drop
    assert summary.records + summary.frames_dropped == 120
    assert summary.frames_dropped > 0, "a 2 kHz camera outruns perception"
    assert summary.frames_dropped == sum(r.record.dropped_before for r in results) + (
        119 - results[-1].index
    )
    indices = [r.index for r in results]
    assert indices == sorted(set(indices))
    for r in results:
        t = r.record.timings_ms
        # latency runs from the capture to the decision: it includes both stages
        assert t["latency"] >= t["perception"] + t["decision"] - 1e-3
    assert summary.timings_ms["latency"].count == len(results)


def test_realtime_file_is_read_at_its_own_rate(tmp_path: Path, gen: SimpleNamespace) -> None:
    video = gen.write_video(tmp_path / "clip.avi", 12, fps=50.0)
    start = time.perf_counter()
    with analyze(video, realtime=True) as run:
        results = list(run)
    elapsed = time.perf_counter() - start
    assert elapsed >= 11 / 50.0 - 0.01  # paced like a 50 fps camera
    assert [r.timestamp_s for r in results] == pytest.approx(
        [r.index / 50.0 for r in results]
    )  # container time is kept
    assert run.summary.records + run.summary.frames_dropped == 12


def test_realtime_duration_uses_the_wall_clock(gen: SimpleNamespace) -> None:
    source = IterableSource(fast_camera(gen, None, period_s=0.005), live=True)
    start = time.perf_counter()
    with analyze(source, realtime=True, duration_s=0.3) as run:
        results = list(run)
    elapsed = time.perf_counter() - start
    assert 0.3 <= elapsed < 1.5
    assert results
    assert run.summary.stopped_by == "duration"
