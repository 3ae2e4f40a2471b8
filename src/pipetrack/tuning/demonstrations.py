"""Demonstrations: an operator's decisions as rows of features and set points.

Demonstrations CSV format
-------------------------
A UTF-8 CSV file, one row per decision the operator made (one image
segment), with a header row:

* the six input columns ``x1, x2, x3, x4, x5, x6`` (the steering features of
  that segment, as :attr:`pipetrack.vision.Perception.features` gives them;
  when the system's inputs have other names, those names), in any order;
* ``set_point``: the set point the operator chose for that segment, in
  degrees (90 = straight ahead, < 90 left, > 90 right), within the system's
  output range;
* optionally ``weight`` (>= 0, default 1): how much the row counts;
* any other columns (e.g. ``scenario``, ``image``, ``segment``, ``pose_x_m``)
  are kept as provenance and ignored by the fit.

Lines starting with ``#`` are comments (the files pipetrack writes start
with a few, saying how they were made). Empty lines are skipped.

Example::

    # pipetrack demonstrations v1
    x1,x2,x3,x4,x5,x6,set_point,weight,scenario,image,segment
    0.1,0.34,0.1,0.41,0.83,0.79,118.2,1,straight-000,0,0

The fit to them is :mod:`pipetrack.tuning.fit`; a simulated operator that
produces them, :mod:`pipetrack.tuning.dagger`.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.errors import ConfigError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.steering.fis import set_points_from_features

__all__ = [
    "DEFAULT_INPUTS",
    "DEMONSTRATION_VERSION",
    "DemonstrationError",
    "Demonstrations",
    "load_demonstrations",
    "parse_demonstrations",
    "write_demonstrations",
]

DEMONSTRATION_VERSION = 1
DEFAULT_INPUTS = ("x1", "x2", "x3", "x4", "x5", "x6")
FloatArray = npt.NDArray[np.float64]


class DemonstrationError(ConfigError):
    """A demonstrations CSV file is malformed (names the file and line)."""


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """Demonstrated decisions: features in, chosen set point out.

    Attributes
    ----------
    features
        Shape (n, n_inputs), columns in ``input_names`` order.
    set_points
        Shape (n,), degrees.
    weights
        Shape (n,), >= 0, not all 0.
    input_names
        The feature column names, in order.
    extra
        Provenance columns: name -> one string per row.
    source
        The file they came from, or None.
    """

    features: FloatArray
    set_points: FloatArray
    weights: FloatArray
    input_names: tuple[str, ...] = DEFAULT_INPUTS
    extra: dict[str, tuple[str, ...]] = field(default_factory=dict)
    source: str | None = None

    @classmethod
    def concat(
        cls, parts: Sequence[Demonstrations], *, source: str | None = None
    ) -> Demonstrations:
        """The rows of several sets, in order.

        Parameters
        ----------
        parts
            Sets with the same ``input_names``. A provenance column that a
            set lacks is empty on its rows.
        source
            The result's ``source``.

        Raises
        ------
        DemonstrationError
            No set, or sets with different input names.
        """
        if not parts:
            raise DemonstrationError("concat: got no demonstrations, expected at least one set")
        names = parts[0].input_names
        for i, d in enumerate(parts):
            if d.input_names != names:
                raise DemonstrationError(
                    f"concat: set {i} has inputs {d.input_names}, expected {names}"
                )
        columns = list(dict.fromkeys(k for d in parts for k in d.extra))
        extra = {
            k: tuple(v for d in parts for v in d.extra.get(k, ("",) * len(d))) for k in columns
        }
        return cls(
            features=np.vstack([d.features for d in parts]),
            set_points=np.concatenate([d.set_points for d in parts]),
            weights=np.concatenate([d.weights for d in parts]),
            input_names=names,
            extra=extra,
            source=source,
        )

    def __len__(self) -> int:
        return int(self.set_points.shape[0])

    def rms_error_deg(self, system: FuzzySystem) -> float:
        """Weighted RMS set-point error of ``system`` on these rows, in degrees.

        The prediction is the set point the controller would use: the
        system's output clipped into [0, 180].
        """
        predicted = set_points_from_features(system, self.features)
        err = predicted - self.set_points
        return math.sqrt(float(np.sum(self.weights * err**2) / np.sum(self.weights)))


def _where(path: str | None, line: int | None) -> str:
    where = path if path is not None else "<text>"
    return f"{where}:{line}" if line is not None else where


def load_demonstrations(
    path: str | Path,
    *,
    input_names: Sequence[str] = DEFAULT_INPUTS,
    set_point_range: tuple[float, float] = (0.0, 180.0),
) -> Demonstrations:
    """Read a demonstrations CSV file (format in the module docstring).

    Parameters
    ----------
    path
        The CSV file.
    input_names
        The feature columns expected (the steering system's input names).
    set_point_range
        Allowed range of ``set_point`` (the system's output range).

    Returns
    -------
    Demonstrations

    Raises
    ------
    DemonstrationError
        Missing columns, a non-numeric or out-of-range value, a negative
        weight, no rows: the message names the file, line and column. Also
        a file that cannot be read, or is binary or not UTF-8 (a UTF-8
        byte-order mark, as Excel's "CSV UTF-8" writes, is fine).
    """
    from pipetrack.fuzzy._text import read_text

    p = Path(path)
    text = read_text(p, what="demonstrations file", error=DemonstrationError)
    return parse_demonstrations(
        text, input_names=input_names, set_point_range=set_point_range, source=str(p)
    )


def _table(
    text: str, names: tuple[str, ...], source: str | None
) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and the numbered data rows of CSV text, the header checked."""
    rows: list[tuple[int, list[str]]] = []
    header: list[str] | None = None
    header_line = 0
    for lineno, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = [c.strip() for c in next(csv.reader([raw]))]
        if header is None:
            header, header_line = cells, lineno
            continue
        rows.append((lineno, cells))
    if header is None:
        raise DemonstrationError(
            f"{_where(source, None)}: no header row; expected columns "
            f"{', '.join(names)}, set_point"
        )
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise DemonstrationError(
            f"{_where(source, header_line)}: duplicate column(s) {', '.join(dupes)}"
        )
    missing = [c for c in (*names, "set_point") if c not in header]
    if missing:
        raise DemonstrationError(
            f"{_where(source, header_line)}: missing column(s) {', '.join(missing)}; expected "
            f"{', '.join(names)}, set_point (and optionally weight)"
        )
    if not rows:
        raise DemonstrationError(f"{_where(source, None)}: no data rows after the header")
    return header, rows


def parse_demonstrations(
    text: str,
    *,
    input_names: Sequence[str] = DEFAULT_INPUTS,
    set_point_range: tuple[float, float] = (0.0, 180.0),
    source: str | None = None,
) -> Demonstrations:
    """Parse demonstrations CSV text; see :func:`load_demonstrations`."""
    names = tuple(input_names)
    header, rows = _table(text, names, source)
    col = {h: i for i, h in enumerate(header)}
    n = len(rows)
    features = np.empty((n, len(names)))
    set_points = np.empty(n)
    weights = np.ones(n)
    extra_names = [h for h in header if h not in (*names, "set_point", "weight")]
    extra: dict[str, list[str]] = {h: [] for h in extra_names}
    lo, hi = set_point_range

    def number(cells: list[str], name: str, lineno: int) -> float:
        try:
            value = float(cells[col[name]])
        except (IndexError, ValueError):
            got = cells[col[name]] if col[name] < len(cells) else "<missing>"
            key = f"{_where(source, lineno)}: column {name!r}"
            _checks.fail(key, "a number", got, error=DemonstrationError)
        if not math.isfinite(value):
            key = f"{_where(source, lineno)}: column {name!r}"
            _checks.fail(key, "a finite number", value, error=DemonstrationError)
        return value

    for r, (lineno, cells) in enumerate(rows):
        if len(cells) != len(header):
            raise DemonstrationError(
                f"{_where(source, lineno)}: {len(cells)} cells, expected {len(header)} "
                "(one per header column)"
            )
        for j, name in enumerate(names):
            features[r, j] = number(cells, name, lineno)
        s = number(cells, "set_point", lineno)
        key = f"{_where(source, lineno)}: column 'set_point'"
        set_points[r] = _checks.number(key, s, low=lo, high=hi, error=DemonstrationError)
        if "weight" in col:
            w = number(cells, "weight", lineno)
            key = f"{_where(source, lineno)}: column 'weight'"
            weights[r] = _checks.number(key, w, low=0, error=DemonstrationError)
        for h in extra_names:
            extra[h].append(cells[col[h]])
    if not np.any(weights > 0):
        raise DemonstrationError(f"{_where(source, None)}: every weight is 0")
    return Demonstrations(
        features=features,
        set_points=set_points,
        weights=weights,
        input_names=names,
        extra={k: tuple(v) for k, v in extra.items()},
        source=source,
    )


def write_demonstrations(
    path: str | Path,
    demos: Demonstrations,
    *,
    comments: Sequence[str] = (),
) -> Path:
    """Write demonstrations in the CSV format :func:`load_demonstrations` reads.

    Parameters
    ----------
    path
        Destination (parent directories are created).
    demos
        The rows.
    comments
        Lines written as ``# ...`` comments after the format line.

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    buf.write(f"# pipetrack demonstrations v{DEMONSTRATION_VERSION}\n")
    for c in comments:
        buf.write(f"# {c}\n")
    writer = csv.writer(buf, lineterminator="\n")
    extra_names = list(demos.extra)
    writer.writerow([*demos.input_names, "set_point", "weight", *extra_names])
    for i in range(len(demos)):
        writer.writerow(
            [
                *(f"{v:.6g}" for v in demos.features[i]),
                f"{demos.set_points[i]:.4f}",
                f"{demos.weights[i]:g}",
                *(demos.extra[h][i] for h in extra_names),
            ]
        )
    p.write_text(buf.getvalue(), encoding="utf-8")
    return p
