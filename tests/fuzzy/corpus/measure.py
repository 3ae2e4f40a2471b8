"""Pass counts of pipetrack over fuzzy files with reference outputs (load + agree).

A file passes when pipetrack loads it and every reference row agrees within
``TOLERANCE`` (2e-3) of the output's range span (NaN must match NaN). Used
for the issue-22 figures, over the committed corpus and over files that
cannot be committed (FuzzyLite's own examples are GPL-3: their reference
CSVs are made locally by ``make_refs_fuzzylite.py --out DIR``)::

    PYTHONPATH=src python tests/fuzzy/corpus/measure.py \
        --refs /tmp/flrefs \
        $(find /tmp/pfl/lib/python3*/site-packages/fuzzylite/examples -name '*.fll')

Prints one line per file (``ok``, ``disagree`` with the worst error, or the
load error) and the totals.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from pipetrack.errors import PipetrackError
from pipetrack.fuzzy import load

TOLERANCE = 2e-3
"""Largest disagreement allowed, as a fraction of the output's range."""


def compare(path: Path, ref: Path) -> tuple[str, str]:
    """``(status, detail)`` of one file against its reference CSV."""
    try:
        system = load(path)
    except PipetrackError as exc:
        return "load-error", str(exc)
    with ref.open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], rows[1:]
    n_in = len(system.inputs)
    if header[:n_in] != list(system.input_names):
        return "load-error", f"inputs {header[:n_in]} != {list(system.input_names)}"
    X = np.array([[float(v) for v in r[:n_in]] for r in data])
    Y = np.array([[float(v) for v in r[n_in:]] for r in data])
    try:
        out = system.evaluate(X)
    except PipetrackError as exc:
        return "eval-error", str(exc)
    worst = 0.0
    for o, var in enumerate(system.outputs):
        span = var.range[1] - var.range[0]
        for k in range(X.shape[0]):
            a, b = out[k, o], Y[k, o]
            if math.isnan(a) or math.isnan(b):
                if not (math.isnan(a) and math.isnan(b)):
                    return "disagree", f"row {k} output {var.name}: {a!r} vs {b!r}"
                continue
            worst = max(worst, abs(a - b) / span)
    if worst > TOLERANCE:
        return "disagree", f"worst {worst:.3g} of the span"
    return "ok", f"worst {worst:.2g}"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--refs", type=Path, default=None, help="folder of <parent>__<stem>.ref.csv")
    args = ap.parse_args(argv)
    counts: dict[str, int] = {}
    for path in args.files:
        if args.refs is None:
            ref = path.with_name(path.stem + ".ref.csv")
        else:
            ref = args.refs / f"{path.parent.name}__{path.stem}.ref.csv"
        if not ref.exists():
            continue
        status, detail = compare(path, ref)
        counts[status] = counts.get(status, 0) + 1
        print(f"{status:10s} {path.parent.name}/{path.name}: {detail}")
    total = sum(counts.values())
    print(f"total {total}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
