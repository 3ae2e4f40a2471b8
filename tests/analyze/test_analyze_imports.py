"""Import discipline of pipetrack.io, pipetrack.analysis and the analyze command.

docs/architecture.md: io and analysis may import vision, steering, NumPy and
OpenCV, never matplotlib, rich, click, pipetrack.sim or pipetrack.cli; a
command's help must not load the heavy modules. Each check runs in a fresh
interpreter so modules other tests imported cannot hide a violation.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

BANNED = ("matplotlib", "rich", "click", "pipetrack.sim", "pipetrack.cli", "pipetrack.plots")


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys, json\n{statement}\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def _offenders(loaded: set[str], banned: tuple[str, ...]) -> list[str]:
    return sorted(m for m in loaded if any(m == b or m.startswith(b + ".") for b in banned))


@pytest.mark.parametrize("module", ["pipetrack.io", "pipetrack.analysis"])
def test_io_and_analysis_stay_off_the_ui_and_simulator(module: str) -> None:
    assert _offenders(_loaded_after(f"import {module}"), BANNED) == []


def test_running_an_analysis_loads_no_ui() -> None:
    statement = (
        "import numpy as np, pipetrack\n"
        "from pipetrack.io import IterableSource\n"
        "frames = [np.full((64, 80, 3), 90, np.uint8)] * 2\n"
        "list(pipetrack.analyze(IterableSource(frames, fps=5.0)))"
    )
    assert _offenders(_loaded_after(statement), BANNED) == []


def test_analyze_help_loads_nothing_heavy() -> None:
    statement = (
        "from pipetrack.cli import main\n"
        "try:\n    main(['analyze', '--help'])\nexcept SystemExit:\n    pass"
    )
    banned = ("numpy", "cv2", "rich", "pipetrack.analysis", "pipetrack.io", "pipetrack.vision")
    assert _offenders(_loaded_after(statement), banned) == []
