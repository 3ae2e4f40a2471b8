"""The sample clip shipped in ``pipetrack/data`` (issue 18): it decodes, analyze follows the
pipe through it, the README's commands run on it, and it is what its script renders.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import cv2
import numpy as np
import pytest

import pipetrack
from pipetrack.data import SAMPLE_CLIP, data_path, sample_clip
from pipetrack.errors import ConfigError

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "make_sample_clip.py"


@pytest.fixture(scope="module")
def maker() -> ModuleType:
    """benchmarks/make_sample_clip.py, imported as a module."""
    spec = importlib.util.spec_from_file_location("make_sample_clip", SCRIPT)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def decoded_frames(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    out = []
    while True:
        ok, image = cap.read()
        if not ok:
            break
        out.append(image)
    cap.release()
    return out


def test_the_clip_is_shipped_small_and_decodes(maker: ModuleType) -> None:
    path = sample_clip()
    assert path.name == SAMPLE_CLIP
    assert path.stat().st_size < 400_000  # a few hundred kB at most
    cap = cv2.VideoCapture(str(path))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(maker.FPS)
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == maker.N_FRAMES
    cap.release()
    frames = decoded_frames(path)
    assert len(frames) == maker.N_FRAMES
    assert {f.shape for f in frames} == {(maker.HEIGHT_PX, maker.WIDTH_PX, 3)}


def test_analyze_follows_the_pipe_through_the_clip(maker: ModuleType) -> None:
    statuses = [r.status for r in pipetrack.analyze(sample_clip())]
    assert len(statuses) == maker.N_FRAMES
    assert "error" not in statuses
    # The buried stretch (0.25 m) passes under the camera in 0.25 / 0.02 = 13 frames;
    # the pipe beyond it stays in view, so at most those frames may lose it.
    start_m, end_m = maker.BURIED_M
    buried_frames = int(np.ceil((end_m - start_m) / maker.SPEED_M_PER_FRAME))
    found = sum(s in ("found", "low_confidence") for s in statuses)
    assert found >= maker.N_FRAMES - buried_frames


def test_readme_commands_run_on_a_copy(tmp_path: Path) -> None:
    clip = tmp_path / "survey.mp4"
    path = subprocess.run(
        [sys.executable, "-m", "pipetrack.data"],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stdout.strip()
    assert Path(path) == sample_clip()
    shutil.copy(path, clip)
    command = ["analyze", "survey.mp4", "-o", "survey.jsonl", "--annotate", "annotated.mp4"]
    done = subprocess.run(
        [sys.executable, "-m", "pipetrack", *command, "-q"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert len((tmp_path / "survey.jsonl").read_text().splitlines()) == 100
    summary = json.loads((tmp_path / "survey.summary.json").read_text())
    assert summary["records"] == 100
    assert len(decoded_frames(tmp_path / "annotated.mp4")) == 100


def test_data_paths() -> None:
    assert data_path("paper.fis").is_file()
    with pytest.raises(ConfigError, match=r"sample_clip\.mp4"):
        data_path("nope.mp4")
    done = subprocess.run(
        [sys.executable, "-m", "pipetrack.data", "nope.mp4"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert "nope.mp4" in done.stderr


def test_the_shipped_clip_is_what_the_script_renders(maker: ModuleType) -> None:
    """Golden-file check: re-render the frames and compare them with the decoded clip.

    The comparison is on 40 x 30 gray thumbnails, mean absolute difference in
    digital numbers: the thumbnail averages away the sensor noise and the
    codec's blocks (at 400 kbit/s the full frames differ by about 5.6 DN, the
    thumbnails by about 2; the frames of another seed differ by 6.5 on
    average). A failure means the renderer changed: remake the clip with
    ``python benchmarks/make_sample_clip.py``.
    """

    def thumb(image: np.ndarray) -> np.ndarray:
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        return cv2.resize(gray, (40, 30), interpolation=cv2.INTER_AREA).astype(np.float64)

    shipped = decoded_frames(sample_clip())
    rendered = list(maker.frames())
    assert len(rendered) == len(shipped)
    errors = [np.abs(thumb(a) - thumb(b)).mean() for a, b in zip(shipped, rendered, strict=True)]
    assert max(errors) < 4.0
