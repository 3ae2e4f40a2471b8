"""Run every benchmark in this folder, one after another (``make bench``).

Each ``bench_*.py`` is a standalone script that prints its own table: the
absolute medians and the ratio against the peer or the bare OpenCV call it
is compared with, measured in the same run. Run one alone with
``.venv/bin/python benchmarks/bench_fuzzy.py``.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    here = Path(__file__).resolve().parent
    wanted = set(argv)
    scripts = sorted(p for p in here.glob("bench_*.py") if not wanted or p.stem in wanted)
    failed: list[str] = []
    for script in scripts:
        print(f"\n=== {script.stem} ===", flush=True)
        start = time.perf_counter()
        rc = subprocess.call([sys.executable, str(script)])
        print(f"--- {script.stem}: {time.perf_counter() - start:.1f} s, exit {rc}", flush=True)
        if rc != 0:
            failed.append(script.stem)
    if failed:
        print(f"\nbenchmarks that failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
