"""The per-frame record files: what ``pipetrack analyze`` writes for every frame.

The record type itself, :class:`FrameRecord`, lives in
:mod:`pipetrack.records.frame` (shared with the simulator's image records);
this module reads record files back (:func:`read_records`). The schema is
documented in ``docs/analyze.md``; :data:`RECORD_KEYS` lists the JSON keys in
order and :data:`CSV_COLUMNS` the CSV columns.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

from pipetrack import _checks
from pipetrack.records.frame import (
    CSV_COLUMNS,
    N_INPUTS,
    N_SEGMENTS,
    RECORD_KEYS,
    STATUSES,
    TIMING_KEYS,
    FrameRecord,
    RecordFormatError,
    Status,
)

__all__ = [
    "CSV_COLUMNS",
    "N_INPUTS",
    "N_SEGMENTS",
    "RECORD_KEYS",
    "STATUSES",
    "TIMING_KEYS",
    "FrameRecord",
    "RecordFormatError",
    "Status",
    "read_records",
]


def _iter_jsonl(path: Path) -> Iterator[FrameRecord]:
    with open(path, encoding="utf-8") as fh:
        for line_no, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            where = f"{path}:{line_no}"
            try:
                data = json.loads(line)
            except json.JSONDecodeError as exc:
                raise RecordFormatError(f"{where}: not valid JSON ({exc.msg})") from None
            if not isinstance(data, dict):
                raise RecordFormatError(
                    f"{where}: expected a JSON object, got {type(data).__name__}"
                )
            yield FrameRecord.from_dict(data, where=where)


def _iter_csv(path: Path) -> Iterator[FrameRecord]:
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None or "index" not in reader.fieldnames:
            raise RecordFormatError(f"{path}:1: expected a header with the pipetrack CSV columns")
        for row in reader:
            yield FrameRecord.from_row(row, where=f"{path}:{reader.line_num}")


def read_records(
    path: str | os.PathLike[str], *, fmt: Literal["jsonl", "csv"] | None = None
) -> list[FrameRecord]:
    """Read the records a run wrote (JSON Lines or CSV) back into :class:`FrameRecord`.

    Parameters
    ----------
    path
        The records file.
    fmt
        ``"jsonl"`` or ``"csv"``; ``None`` decides by the extension (``.csv``
        is CSV, anything else JSON Lines).

    Returns
    -------
    list of FrameRecord

    Raises
    ------
    RecordFormatError
        Naming the file and line that does not parse.
    ConfigError
        If ``path`` is not a path.
    FileNotFoundError
        If the file does not exist.
    """
    p = _checks.path("path", path)
    kind = fmt or ("csv" if p.suffix.lower() == ".csv" else "jsonl")
    if kind not in ("jsonl", "csv"):
        raise RecordFormatError(f"fmt: expected 'jsonl' or 'csv', got {fmt!r}")
    return list(_iter_csv(p) if kind == "csv" else _iter_jsonl(p))
