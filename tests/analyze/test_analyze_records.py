"""The per-frame record schema and its JSON Lines / CSV round trips; the summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipetrack.analysis import (
    CSV_COLUMNS,
    RECORD_KEYS,
    TIMING_KEYS,
    FrameRecord,
    RecordFormatError,
    SummaryBuilder,
    TimingStats,
    read_records,
    write_summary,
)
from pipetrack.io import CsvWriter, JsonlWriter

_unit = st.floats(min_value=0.1, max_value=1.0).map(lambda v: round(v, 6))
_angle = st.floats(min_value=0.0, max_value=180.0).map(lambda v: round(v, 4))
_ms = st.floats(min_value=0.0, max_value=1e4).map(lambda v: round(v, 3))
_text = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=30)


@st.composite
def records(draw: st.DrawFn) -> FrameRecord:
    index = draw(st.integers(min_value=0, max_value=10**7))
    timestamp = round(draw(st.floats(min_value=0.0, max_value=1e5)), 6)
    timings = draw(st.dictionaries(st.sampled_from(TIMING_KEYS), _ms))
    name = draw(st.none() | _text)
    dropped = draw(st.integers(min_value=0, max_value=1000))
    if draw(st.booleans()):
        return FrameRecord(
            index=index,
            timestamp_s=timestamp,
            status="error",
            error=draw(_text.filter(bool)),
            name=name,
            dropped_before=dropped,
            timings_ms=timings,
        )
    set_points = tuple(draw(st.lists(_angle, min_size=5, max_size=5)))
    lost = draw(st.booleans())
    t1 = draw(st.integers(min_value=-1, max_value=254))
    return FrameRecord(
        index=index,
        timestamp_s=timestamp,
        status="lost" if lost else draw(st.sampled_from(["found", "low_confidence"])),
        reason=draw(_text),
        name=name,
        band=(t1, draw(st.integers(min_value=t1 + 1, max_value=255))),
        polarity=draw(st.sampled_from(["light", "dark"])),
        features=tuple(tuple(draw(st.lists(_unit, min_size=6, max_size=6))) for _ in range(5)),
        visible=tuple(draw(st.lists(st.booleans(), min_size=5, max_size=5))),
        set_points=set_points,
        set_point=set_points[0],
        mode=draw(st.sampled_from(["track", "hold", "search"])),
        end_points=None
        if lost
        else ((239.0, round(draw(_angle), 2)), (0.0, round(draw(_angle), 2))),
        direction_deg=None if lost else round(draw(st.floats(-90, 90)), 3),
        dropped_before=dropped,
        timings_ms=timings,
    )


def test_json_keys_and_csv_columns_are_the_documented_ones() -> None:
    record = FrameRecord(index=3, timestamp_s=0.12, status="error", error="bad frame")
    assert tuple(record.to_dict()) == RECORD_KEYS
    assert tuple(record.to_row()) == CSV_COLUMNS
    # 5 x 6 features flattened as s<segment>_x<input>, bottom segment first
    assert CSV_COLUMNS.count("s1_x1") == 1
    assert "s5_x6" in CSV_COLUMNS
    assert sum(c.startswith("s") and "_x" in c for c in CSV_COLUMNS) == 30


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.lists(records(), min_size=1, max_size=6))
def test_jsonl_round_trip(tmp_path: Path, batch: list[FrameRecord]) -> None:
    path = tmp_path / "records.jsonl"
    with JsonlWriter(path) as writer:
        for record in batch:
            writer.write(record.to_dict())
    lines = path.read_text(encoding="utf-8").splitlines()
    assert len(lines) == len(batch)
    for line in lines:
        assert set(json.loads(line)) == set(RECORD_KEYS)
    assert read_records(path) == batch


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.lists(records(), min_size=1, max_size=6))
def test_csv_round_trip(tmp_path: Path, batch: list[FrameRecord]) -> None:
    path = tmp_path / "records.csv"
    with CsvWriter(path, fieldnames=CSV_COLUMNS) as writer:
        for record in batch:
            writer.write(record.to_row())
    back = read_records(path)
    for original, read in zip(batch, back, strict=True):
        # CSV cannot tell an empty text from a missing one
        expected = original
        if original.reason == "" or original.name == "":
            from dataclasses import replace

            expected = replace(
                original,
                reason=original.reason or None,
                name=original.name or None,
            )
        assert read == expected


def test_bad_records_name_the_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.jsonl"
    good = FrameRecord(index=0, timestamp_s=0.0, status="error", error="x").to_dict()
    path.write_text(json.dumps(good) + "\n" + '{"index": 1, "timestamp_s": 0.1}\n')
    with pytest.raises(RecordFormatError, match=r"broken\.jsonl:2: missing key\(s\) status"):
        read_records(path)
    path.write_text("{not json\n")
    with pytest.raises(RecordFormatError, match=r"broken\.jsonl:1: not valid JSON"):
        read_records(path)
    path.write_text(json.dumps({**good, "features": "oops"}) + "\n")
    with pytest.raises(RecordFormatError, match="expected a list"):
        read_records(path)


def test_status_is_checked() -> None:
    with pytest.raises(RecordFormatError, match="status"):
        FrameRecord(index=0, timestamp_s=0.0, status="fine")  # type: ignore[arg-type]


# -- summary --------------------------------------------------------------------


def _rec(index: int, status: str, **timings: float) -> FrameRecord:
    if status == "error":
        return FrameRecord(index=index, timestamp_s=index / 10, status="error", error="e")
    return FrameRecord(
        index=index,
        timestamp_s=index / 10,
        status=status,  # type: ignore[arg-type]
        timings_ms=timings,
    )


def test_lost_intervals_and_counts() -> None:
    statuses = ["found", "lost", "lost", "found", "lost", "error", "lost", "low_confidence"]
    builder = SummaryBuilder(source="s", source_kind="video", frames_expected=8)
    for i, status in enumerate(statuses):
        builder.add(_rec(i, status))
    summary = builder.build(wall_time_s=2.0, stopped_by="end")
    assert (summary.records, summary.frames_found, summary.frames_lost) == (8, 2, 4)
    assert (summary.frames_low_confidence, summary.frames_failed) == (1, 1)
    # an error record ends a lost interval
    spans = [(i.start_index, i.end_index, i.frames) for i in summary.lost_intervals]
    assert spans == [(1, 2, 2), (4, 4, 1), (6, 6, 1)]
    assert summary.lost_intervals[0].duration_s == pytest.approx(0.1)
    assert summary.analysed_fps == pytest.approx(4.0)
    assert not summary.interrupted


@settings(max_examples=50, deadline=None)
@given(st.lists(st.sampled_from(["found", "lost", "low_confidence", "error"]), max_size=40))
def test_lost_intervals_cover_exactly_the_lost_records(statuses: list[str]) -> None:
    builder = SummaryBuilder(source="s", source_kind="video")
    for i, status in enumerate(statuses):
        builder.add(_rec(i, status))
    summary = builder.build(wall_time_s=1.0, stopped_by="end")
    covered = [k for iv in summary.lost_intervals for k in range(iv.start_index, iv.end_index + 1)]
    assert covered == [i for i, s in enumerate(statuses) if s == "lost"]
    assert sum(iv.frames for iv in summary.lost_intervals) == statuses.count("lost")
    for a, b in zip(summary.lost_intervals, summary.lost_intervals[1:], strict=False):
        assert statuses[a.end_index + 1] != "lost"
        assert b.start_index > a.end_index + 1


def test_timing_statistics_match_numpy() -> None:
    rng = np.random.default_rng(3)
    values = rng.gamma(2.0, 1.5, 101)
    builder = SummaryBuilder(source="s", source_kind="video")
    for i, v in enumerate(values):
        builder.add(_rec(i, "found", perception=float(v), decode=0.5))
    builder.add(_rec(101, "error"))
    stats = builder.build(wall_time_s=1.0, stopped_by="end").timings_ms
    # reference: numpy's median and linear-interpolation 95th percentile
    assert stats["perception"].median_ms == pytest.approx(np.median(values), abs=1e-4)
    assert stats["perception"].p95_ms == pytest.approx(np.percentile(values, 95), abs=1e-4)
    assert stats["perception"].count == 101
    assert stats["latency"] == TimingStats(0, None, None, None, None)


def test_summary_json_is_written_atomically(tmp_path: Path) -> None:
    builder = SummaryBuilder(source="clip.mp4", source_kind="video", realtime=True)
    builder.add(_rec(0, "found", total=2.0))
    builder.add_dropped(3)
    summary = builder.build(wall_time_s=0.5, stopped_by="SIGINT")
    path = tmp_path / "run.summary.json"
    write_summary(summary, path)
    data = json.loads(path.read_text())
    assert data["frames_read"] == 4
    assert data["frames_dropped"] == 3
    assert data["records"] == 1
    assert data["stopped_by"] == "SIGINT"
    assert data["interrupted"] is True
    assert data["timings_ms"]["total"]["median_ms"] == 2.0
    assert [p.name for p in tmp_path.iterdir()] == ["run.summary.json"]
