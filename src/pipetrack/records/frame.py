"""The frame record: one image's perception and decision, as plain values.

:class:`FrameRecord` is the one record of an analysed image, for footage
(``pipetrack analyze`` writes one per frame) and for the simulator (whose
:class:`pipetrack.sim.ImageRecord` is a subclass adding the capture pose).
It holds plain immutable values (tuples, not arrays), so a record written as
JSON Lines or CSV and read back compares equal to the original
(:func:`pipetrack.analysis.read_records`). The schema is documented in
``docs/analyze.md``; :data:`RECORD_KEYS` lists the JSON keys in order and
:data:`CSV_COLUMNS` the CSV columns.

This module uses the standard library (and :mod:`pipetrack.errors`,
:mod:`pipetrack._checks`) only, so that every layer that makes or reads
records (``sim``, ``analysis``, ``foxglove``, ``vehicle``) can import it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

from pipetrack import _checks
from pipetrack.errors import PipetrackError

__all__ = [
    "CSV_COLUMNS",
    "RECORD_KEYS",
    "STATUSES",
    "TIMING_KEYS",
    "FrameRecord",
    "RecordFormatError",
    "Status",
]

Status = Literal["found", "lost", "low_confidence", "error"]
STATUSES: tuple[str, ...] = ("found", "lost", "low_confidence", "error")

#: Keys of ``timings_ms``: source read and decode (in the simulator: the
#: render), perception, decision, their sum, and capture-to-decision latency
#: (from the moment the frame was read; footage only).
TIMING_KEYS: tuple[str, ...] = ("decode", "perception", "decision", "total", "latency")

#: JSON keys of a record, in the order they are written.
RECORD_KEYS: tuple[str, ...] = (
    "index",
    "timestamp_s",
    "name",
    "status",
    "reason",
    "error",
    "band",
    "polarity",
    "features",
    "visible",
    "set_points",
    "set_point",
    "mode",
    "end_points",
    "direction_deg",
    "dropped_before",
    "timings_ms",
)

N_SEGMENTS = 5
N_INPUTS = 6

#: CSV columns: the JSON fields flattened; segment 1 is the bottom one (step 1).
CSV_COLUMNS: tuple[str, ...] = (
    "index",
    "timestamp_s",
    "name",
    "status",
    "reason",
    "error",
    "band_t1",
    "band_t2",
    "polarity",
    *(f"s{s}_x{k}" for s in range(1, N_SEGMENTS + 1) for k in range(1, N_INPUTS + 1)),
    *(f"visible_{s}" for s in range(1, N_SEGMENTS + 1)),
    *(f"set_point_{s}" for s in range(1, N_SEGMENTS + 1)),
    "set_point",
    "mode",
    "near_row",
    "near_col",
    "far_row",
    "far_col",
    "direction_deg",
    "dropped_before",
    *(f"{k}_ms" for k in TIMING_KEYS),
)

Point = tuple[float, float]


class RecordFormatError(PipetrackError, ValueError):
    """A records file (JSON Lines or CSV) does not hold pipetrack frame records."""


@dataclass(frozen=True, slots=True)
class FrameRecord:
    """One frame's result as plain values (the JSON Lines / CSV schema).

    Attributes
    ----------
    index
        Frame index in the source.
    timestamp_s
        Frame time in seconds (see :class:`pipetrack.io.Frame`).
    status
        ``"found"``, ``"lost"``, ``"low_confidence"`` (perception's) or
        ``"error"`` (the frame could not be read or analysed).
    reason
        Perception's explanation of the status (``None`` for errors).
    error
        What went wrong for an ``"error"`` frame, else ``None``.
    name
        The image file the frame came from, else ``None``.
    band
        The threshold band ``(T1, T2)`` used: ``T1 < F <= T2``.
    polarity
        ``"light"`` or ``"dark"``: whether the pipe is brighter than the seabed.
    features
        5 rows (bottom segment first) of the 6 FIS inputs x1..x6 in [0.1, 1].
    visible
        Per segment, whether the pipeline is in it.
    set_points
        The 5 set points in [0, 180] (90 straight, < 90 left, > 90 right),
        bottom segment (next step) first.
    set_point
        The one to apply now: ``set_points[0]``.
    mode
        The controller's mode: ``"track"``, ``"hold"`` or ``"search"``.
    end_points
        ``(near, far)`` pipeline end points as (row, col) input pixels, or ``None``.
    direction_deg
        Pipeline direction in the image, 0 = straight up, positive = leaning
        right at the top; ``None`` when lost.
    dropped_before
        Frames dropped as stale (real-time mode) since the previous record.
    timings_ms
        Milliseconds per stage, keys :data:`TIMING_KEYS` (latency may be absent).
    """

    index: int
    timestamp_s: float
    status: Status
    reason: str | None = None
    error: str | None = None
    name: str | None = None
    band: tuple[int, int] | None = None
    polarity: str | None = None
    features: tuple[tuple[float, ...], ...] | None = None
    visible: tuple[bool, ...] | None = None
    set_points: tuple[float, ...] | None = None
    set_point: float | None = None
    mode: str | None = None
    end_points: tuple[Point, Point] | None = None
    direction_deg: float | None = None
    dropped_before: int = 0
    timings_ms: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _checks.choice("status", self.status, STATUSES, error=RecordFormatError)

    @property
    def ok(self) -> bool:
        """Whether the frame was analysed (status is not ``"error"``)."""
        return self.status != "error"

    # -- JSON -----------------------------------------------------------------
    def to_dict(self) -> dict[str, object]:
        """The record as a JSON-ready dict with the keys :data:`RECORD_KEYS`."""
        return {
            "index": self.index,
            "timestamp_s": self.timestamp_s,
            "name": self.name,
            "status": self.status,
            "reason": self.reason,
            "error": self.error,
            "band": None if self.band is None else list(self.band),
            "polarity": self.polarity,
            "features": None if self.features is None else [list(r) for r in self.features],
            "visible": None if self.visible is None else list(self.visible),
            "set_points": None if self.set_points is None else list(self.set_points),
            "set_point": self.set_point,
            "mode": self.mode,
            "end_points": (
                None
                if self.end_points is None
                else {"near": list(self.end_points[0]), "far": list(self.end_points[1])}
            ),
            "direction_deg": self.direction_deg,
            "dropped_before": self.dropped_before,
            "timings_ms": dict(self.timings_ms),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, object], *, where: str = "record") -> FrameRecord:
        """Rebuild a record from :meth:`to_dict` output (e.g. one parsed JSON line).

        Parameters
        ----------
        data
            The mapping.
        where
            Named in error messages (file and line).

        Returns
        -------
        FrameRecord

        Raises
        ------
        RecordFormatError
            If a key is missing or has the wrong type.
        """
        missing = [k for k in ("index", "timestamp_s", "status") if k not in data]
        if missing:
            raise RecordFormatError(f"{where}: missing key(s) {', '.join(missing)}")
        try:
            end = data.get("end_points")
            end_points: tuple[Point, Point] | None = None
            if end is not None:
                if not isinstance(end, Mapping):
                    raise TypeError(f"end_points: expected an object, got {end!r}")
                near, far = _floats(end["near"]), _floats(end["far"])
                end_points = ((near[0], near[1]), (far[0], far[1]))
            band = data.get("band")
            features = data.get("features")
            visible = data.get("visible")
            set_points = data.get("set_points")
            timings = data.get("timings_ms") or {}
            if not isinstance(timings, Mapping):
                raise TypeError(f"timings_ms: expected an object, got {timings!r}")
            return cls(
                index=_int(data["index"]),
                timestamp_s=_float(data["timestamp_s"]),
                status=str(data["status"]),  # type: ignore[arg-type] # checked in __post_init__
                reason=_opt_str(data.get("reason")),
                error=_opt_str(data.get("error")),
                name=_opt_str(data.get("name")),
                band=None if band is None else _int_pair(band),
                polarity=_opt_str(data.get("polarity")),
                features=(
                    None if features is None else tuple(tuple(_floats(r)) for r in _list(features))
                ),
                visible=None if visible is None else tuple(bool(v) for v in _list(visible)),
                set_points=None if set_points is None else tuple(_floats(set_points)),
                set_point=_opt_float(data.get("set_point")),
                mode=_opt_str(data.get("mode")),
                end_points=end_points,
                direction_deg=_opt_float(data.get("direction_deg")),
                dropped_before=_int(data.get("dropped_before") or 0),
                timings_ms={str(k): _float(v) for k, v in timings.items()},
            )
        except RecordFormatError:
            raise
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise RecordFormatError(f"{where}: not a frame record ({exc})") from None

    # -- CSV ------------------------------------------------------------------
    def to_row(self) -> dict[str, object]:
        """The record flattened into the :data:`CSV_COLUMNS` (``None`` = empty cell)."""
        row: dict[str, object] = dict.fromkeys(CSV_COLUMNS)
        row.update(
            index=self.index,
            timestamp_s=self.timestamp_s,
            name=self.name,
            status=self.status,
            reason=self.reason,
            error=self.error,
            polarity=self.polarity,
            set_point=self.set_point,
            mode=self.mode,
            direction_deg=self.direction_deg,
            dropped_before=self.dropped_before,
        )
        if self.band is not None:
            row["band_t1"], row["band_t2"] = self.band
        if self.features is not None:
            for s, values in enumerate(self.features, start=1):
                for k, v in enumerate(values, start=1):
                    row[f"s{s}_x{k}"] = v
        if self.visible is not None:
            for s, v in enumerate(self.visible, start=1):
                row[f"visible_{s}"] = int(v)
        if self.set_points is not None:
            for s, v in enumerate(self.set_points, start=1):
                row[f"set_point_{s}"] = v
        if self.end_points is not None:
            (row["near_row"], row["near_col"]), (row["far_row"], row["far_col"]) = self.end_points
        for stage, ms in self.timings_ms.items():
            row[f"{stage}_ms"] = ms
        return row

    @classmethod
    def from_row(cls, row: Mapping[str, str], *, where: str = "row") -> FrameRecord:
        """Rebuild a record from one CSV row (strings, empty = missing).

        Parameters
        ----------
        row
            Column -> cell text, as :class:`csv.DictReader` gives it.
        where
            Named in error messages.

        Returns
        -------
        FrameRecord

        Raises
        ------
        RecordFormatError
            If the row does not have the CSV columns or a cell does not parse.
        """

        def cell(name: str) -> str | None:
            value = row.get(name)
            return None if value is None or value == "" else value

        try:
            features = None
            if cell("s1_x1") is not None:
                features = tuple(
                    tuple(float(row[f"s{s}_x{k}"]) for k in range(1, N_INPUTS + 1))
                    for s in range(1, N_SEGMENTS + 1)
                    if cell(f"s{s}_x1") is not None
                )
            visible = None
            if cell("visible_1") is not None:
                visible = tuple(
                    bool(int(row[f"visible_{s}"]))
                    for s in range(1, N_SEGMENTS + 1)
                    if cell(f"visible_{s}") is not None
                )
            set_points = None
            if cell("set_point_1") is not None:
                set_points = tuple(
                    float(row[f"set_point_{s}"])
                    for s in range(1, N_SEGMENTS + 1)
                    if cell(f"set_point_{s}") is not None
                )
            end_points = None
            if cell("near_row") is not None:
                end_points = (
                    (float(row["near_row"]), float(row["near_col"])),
                    (float(row["far_row"]), float(row["far_col"])),
                )
            t1, t2 = cell("band_t1"), cell("band_t2")
            timings = {k: float(v) for k in TIMING_KEYS if (v := cell(f"{k}_ms")) is not None}
            return cls(
                index=int(row["index"]),
                timestamp_s=float(row["timestamp_s"]),
                status=row["status"],  # type: ignore[arg-type]
                reason=cell("reason"),
                error=cell("error"),
                name=cell("name"),
                band=None if t1 is None or t2 is None else (int(t1), int(t2)),
                polarity=cell("polarity"),
                features=features,
                visible=visible,
                set_points=set_points,
                set_point=_opt_float(cell("set_point")),
                mode=cell("mode"),
                end_points=end_points,
                direction_deg=_opt_float(cell("direction_deg")),
                dropped_before=int(cell("dropped_before") or 0),
                timings_ms=timings,
            )
        except RecordFormatError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise RecordFormatError(f"{where}: not a frame record ({exc})") from None


def _opt_str(value: object) -> str | None:
    return None if value is None else str(value)


def _float(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise TypeError(f"expected a number, got {value!r}")
    return float(value)


def _opt_float(value: object) -> float | None:
    return None if value is None else _float(value)


def _int(value: object) -> int:
    number = _float(value)
    if not number.is_integer():
        raise ValueError(f"expected an integer, got {value!r}")
    return int(number)


def _list(value: object) -> list[object]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise TypeError(f"expected a list, got {value!r}")
    return list(value)


def _floats(value: object) -> list[float]:
    return [_float(v) for v in _list(value)]


def _int_pair(value: object) -> tuple[int, int]:
    items = _list(value)
    if len(items) != 2:
        raise ValueError(f"band: expected [T1, T2], got {value!r}")
    return _int(items[0]), _int(items[1])
