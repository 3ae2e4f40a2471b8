"""Reference outputs from FuzzyLite 8 (``pyfuzzylite``), the engine that wrote the ``.fll`` files.

pyfuzzylite needs NumPy < 2, so it cannot share pipetrack's environment; it
runs in a throw-away virtual environment, only to produce the reference
CSVs committed next to this script (it is never imported by pipetrack or
its tests)::

    python3 -m venv /tmp/pfl && /tmp/pfl/bin/pip install pyfuzzylite   # 8.0.6 was used
    /tmp/pfl/bin/python tests/fuzzy/corpus/make_refs_fuzzylite.py \
        tests/fuzzy/corpus/fuzzylite/*.fll

For every ``name.fll`` it writes ``name.ref.csv``: one row per sample, the
inputs then FuzzyLite's outputs (``nan`` where FuzzyLite gives NaN). Samples:
a seeded grid over each input's range widened by 10 % on both sides (so
out-of-range behaviour is pinned too). With ``--out DIR`` the CSVs go to
DIR instead (used to measure pipetrack against FuzzyLite's own shipped
examples without copying them: see ``measure_fuzzylite.py``).
"""

from __future__ import annotations

import argparse
import csv
import math
import random
import sys
from pathlib import Path

N_SAMPLES = 60
SEED = 22


def samples(ranges: list[tuple[float, float]], n: int, seed: int) -> list[list[float]]:
    """Seeded samples over the widened ranges, the range ends and midpoints included."""
    rng = random.Random(seed)
    rows = [
        [lo for lo, _ in ranges],
        [hi for _, hi in ranges],
        [(lo + hi) / 2 for lo, hi in ranges],
    ]
    while len(rows) < n:
        row = []
        for lo, hi in ranges:
            w = hi - lo
            row.append(rng.uniform(lo - 0.1 * w, hi + 0.1 * w))
        rows.append(row)
    return rows


def main(argv: list[str]) -> int:
    import fuzzylite as fl
    import numpy as np

    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    for path in args.files:
        try:
            engine = fl.FllImporter().from_string(path.read_text(encoding="utf-8"))
        except Exception as exc:
            print(f"{path}: FuzzyLite cannot read it: {exc}", file=sys.stderr)
            continue
        ranges = [(v.minimum, v.maximum) for v in engine.input_variables]
        out_dir = args.out or path.parent
        out_dir.mkdir(parents=True, exist_ok=True)
        stem = path.stem if args.out is None else f"{path.parent.name}__{path.stem}"
        target = out_dir / (stem + ".ref.csv")
        with target.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([v.name for v in engine.input_variables + engine.output_variables])
            for row in samples(ranges, N_SAMPLES, SEED):
                engine.restart()
                for v, x in zip(engine.input_variables, row, strict=True):
                    v.value = x
                engine.process()
                outs = [float(np.asarray(v.value).reshape(-1)[0]) for v in engine.output_variables]
                w.writerow(
                    [repr(x) for x in row] + ["nan" if math.isnan(o) else repr(o) for o in outs]
                )
        print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
