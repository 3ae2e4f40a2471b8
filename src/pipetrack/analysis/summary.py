"""Summary statistics of an analysis run: counts, lost intervals, timing medians and p95."""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipetrack.io.writers import OutputError, json_ready
from pipetrack.records.frame import TIMING_KEYS, FrameRecord
from pipetrack.records.summary import RunSummary

__all__ = ["LostInterval", "Summary", "SummaryBuilder", "TimingStats", "write_summary"]


@dataclass(frozen=True, slots=True)
class LostInterval:
    """A run of consecutive records in which the pipeline was lost.

    Attributes
    ----------
    start_index, end_index
        First and last frame index of the run (inclusive).
    start_s, end_s
        Their timestamps, in seconds.
    frames
        Number of records in the run.
    """

    start_index: int
    end_index: int
    start_s: float
    end_s: float
    frames: int

    @property
    def duration_s(self) -> float:
        """``end_s - start_s``: 0 for a single lost frame."""
        return self.end_s - self.start_s

    def to_dict(self) -> dict[str, object]:
        """Plain values for JSON."""
        return {
            "start_index": self.start_index,
            "end_index": self.end_index,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "frames": self.frames,
            "duration_s": round(self.duration_s, 6),
        }


@dataclass(frozen=True, slots=True)
class TimingStats:
    """Distribution of one stage's time over a run, in milliseconds.

    Attributes
    ----------
    count
        Number of frames timed.
    median_ms, p95_ms, mean_ms, max_ms
        Median, 95th percentile (linear interpolation), mean and maximum;
        ``None`` when nothing was timed.
    """

    count: int
    median_ms: float | None
    p95_ms: float | None
    mean_ms: float | None
    max_ms: float | None

    @classmethod
    def of(cls, values_ms: list[float]) -> TimingStats:
        """Statistics of a list of times in milliseconds."""
        if not values_ms:
            return cls(0, None, None, None, None)
        a = np.asarray(values_ms, dtype=np.float64)
        return cls(
            count=int(a.size),
            median_ms=round(float(np.median(a)), 4),
            p95_ms=round(float(np.percentile(a, 95)), 4),
            mean_ms=round(float(a.mean()), 4),
            max_ms=round(float(a.max()), 4),
        )

    def to_dict(self) -> dict[str, object]:
        """Plain values for JSON."""
        return {
            "count": self.count,
            "median_ms": self.median_ms,
            "p95_ms": self.p95_ms,
            "mean_ms": self.mean_ms,
            "max_ms": self.max_ms,
        }


@dataclass(frozen=True, slots=True, eq=False)
class Summary(RunSummary):
    """What a run did, for the summary JSON and the end-of-run report.

    A :class:`pipetrack.records.RunSummary`: :meth:`to_dict` is the summary
    JSON, whose keys can also be read directly (``summary["records"]``).

    Attributes
    ----------
    source
        The source's description (path, URL, camera).
    source_kind
        ``"image"``, ``"images"``, ``"video"``, ``"camera"``, ``"stream"``, ...
    decoded
        ``"luma"`` when a video was decoded straight to gray for a gray-only
        method (:class:`pipetrack.io.VideoFileSource`), else ``"color"``.
    realtime
        Whether the run dropped stale frames (real-time mode).
    frames_read
        Frames that came out of the source: records plus frames dropped as stale.
    frames_expected
        The frame count the source declared in advance (files), else ``None``.
    records
        Records written (analysed frames plus error frames).
    frames_found, frames_low_confidence, frames_lost
        Analysed frames by perception's status.
    frames_failed
        Error records: frames that could not be decoded or analysed.
    frames_dropped
        Stale frames dropped unprocessed (real-time mode only).
    lost_intervals
        Runs of consecutive ``"lost"`` records (an error record ends a run).
    timings_ms
        Stage -> :class:`TimingStats` over analysed frames (decode over every record).
    wall_time_s
        Wall-clock time of the run.
    started_unix_s
        When the run started (Unix time), to place live timestamps in time.
    first_timestamp_s, last_timestamp_s
        Timestamps of the first and the last record, or ``None``.
    stopped_by
        Why the run ended: ``"end"`` (the source ended), ``"max_frames"``,
        ``"duration"``, ``"SIGINT"``, ``"SIGTERM"``, ``"stop"`` (asked by the
        program) or ``"error: ..."``.
    """

    source: str
    source_kind: str
    decoded: str
    realtime: bool
    frames_read: int
    frames_expected: int | None
    records: int
    frames_found: int
    frames_low_confidence: int
    frames_lost: int
    frames_failed: int
    frames_dropped: int
    lost_intervals: tuple[LostInterval, ...]
    timings_ms: dict[str, TimingStats]
    wall_time_s: float
    started_unix_s: float
    first_timestamp_s: float | None
    last_timestamp_s: float | None
    stopped_by: str

    @property
    def analysed_fps(self) -> float | None:
        """Records per wall-clock second, or ``None`` for an instant run."""
        return self.records / self.wall_time_s if self.wall_time_s > 0 else None

    @property
    def interrupted(self) -> bool:
        """Whether a signal (Ctrl-C, SIGTERM) ended the run."""
        return self.stopped_by in ("SIGINT", "SIGTERM")

    def to_dict(self) -> dict[str, object]:
        """Plain values for the summary JSON (schema in ``docs/analyze.md``)."""
        fps = self.analysed_fps
        return {
            "source": self.source,
            "source_kind": self.source_kind,
            "decoded": self.decoded,
            "realtime": self.realtime,
            "frames_read": self.frames_read,
            "frames_expected": self.frames_expected,
            "records": self.records,
            "frames_found": self.frames_found,
            "frames_low_confidence": self.frames_low_confidence,
            "frames_lost": self.frames_lost,
            "frames_failed": self.frames_failed,
            "frames_dropped": self.frames_dropped,
            "lost_intervals": [i.to_dict() for i in self.lost_intervals],
            "timings_ms": {k: v.to_dict() for k, v in self.timings_ms.items()},
            "wall_time_s": round(self.wall_time_s, 4),
            "analysed_fps": None if fps is None else round(fps, 3),
            "started_unix_s": round(self.started_unix_s, 3),
            "first_timestamp_s": self.first_timestamp_s,
            "last_timestamp_s": self.last_timestamp_s,
            "stopped_by": self.stopped_by,
            "interrupted": self.interrupted,
        }


@dataclass
class SummaryBuilder:
    """Accumulate records into a :class:`Summary` (the state of a running summary).

    Parameters
    ----------
    source, source_kind, decoded, realtime, frames_expected, started_unix_s
        Copied into the summary.

    Attributes
    ----------
    records, counts, frames_dropped
        Records added, records per status, frames the real-time grabber
        dropped.
    timings, intervals
        Per-stage times so far (milliseconds), and the closed lost intervals.
    first_timestamp_s, last_timestamp_s
        Time stamps of the first and the last record (``None`` before any).
    """

    source: str
    source_kind: str
    decoded: str = "color"
    realtime: bool = False
    frames_expected: int | None = None
    started_unix_s: float = 0.0
    records: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    frames_dropped: int = 0
    timings: dict[str, list[float]] = field(default_factory=lambda: {k: [] for k in TIMING_KEYS})
    intervals: list[LostInterval] = field(default_factory=list)
    _run: LostInterval | None = None  # the lost interval still open
    first_timestamp_s: float | None = None
    last_timestamp_s: float | None = None

    def add(self, record: FrameRecord) -> None:
        """Count one record.

        Parameters
        ----------
        record
            The next record of the run, in order.
        """
        self.records += 1
        self.counts[record.status] = self.counts.get(record.status, 0) + 1
        self.frames_dropped += record.dropped_before
        if self.first_timestamp_s is None:
            self.first_timestamp_s = record.timestamp_s
        self.last_timestamp_s = record.timestamp_s
        for key, value in record.timings_ms.items():
            if record.ok or key == "decode":
                self.timings.setdefault(key, []).append(value)
        if record.status == "lost":
            run = self._run
            self._run = LostInterval(
                start_index=record.index if run is None else run.start_index,
                end_index=record.index,
                start_s=record.timestamp_s if run is None else run.start_s,
                end_s=record.timestamp_s,
                frames=1 if run is None else run.frames + 1,
            )
        elif self._run is not None:
            self.intervals.append(self._run)
            self._run = None

    def add_dropped(self, n: int) -> None:
        """Count stale frames dropped after the last record (at the end of a run)."""
        self.frames_dropped += n

    def build(self, *, wall_time_s: float, stopped_by: str) -> Summary:
        """The summary of everything added so far.

        Parameters
        ----------
        wall_time_s
            How long the run took.
        stopped_by
            Why it ended (see :class:`Summary`).

        Returns
        -------
        Summary
        """
        intervals = [*self.intervals, *([] if self._run is None else [self._run])]
        return Summary(
            source=self.source,
            source_kind=self.source_kind,
            decoded=self.decoded,
            realtime=self.realtime,
            frames_read=self.records + self.frames_dropped,
            frames_expected=self.frames_expected,
            records=self.records,
            frames_found=self.counts.get("found", 0),
            frames_low_confidence=self.counts.get("low_confidence", 0),
            frames_lost=self.counts.get("lost", 0),
            frames_failed=self.counts.get("error", 0),
            frames_dropped=self.frames_dropped,
            lost_intervals=tuple(intervals),
            timings_ms={k: TimingStats.of(v) for k, v in self.timings.items()},
            wall_time_s=wall_time_s,
            started_unix_s=self.started_unix_s,
            first_timestamp_s=self.first_timestamp_s,
            last_timestamp_s=self.last_timestamp_s,
            stopped_by=stopped_by,
        )


def write_summary(summary: Summary, target: str | os.PathLike[str]) -> None:
    """Write the summary JSON atomically (a complete file or none), ``"-"`` for stdout.

    Parameters
    ----------
    summary
        The run's summary.
    target
        A file path (written to a temporary name, then renamed) or ``"-"``.

    Raises
    ------
    OutputError
        If the file cannot be written.
    """
    text = json.dumps(json_ready(summary.to_dict()), indent=2, allow_nan=False) + "\n"
    if os.fspath(target) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    path = Path(target)
    partial = path.with_name(f".{path.name}.partial")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial.write_text(text, encoding="utf-8")
        os.replace(partial, path)
    except OSError as exc:
        raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
