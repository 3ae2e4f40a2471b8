"""What ``pipetrack.analyze`` decodes a video to, and OpenCV's threads during a run (issue 24).

The paper's threshold method looks at gray only, so a video is decoded
straight to luma for it (``decode="auto"``); methods that read colour, and
the CLI's annotated outputs, get BGR frames. The luma path must give the
same decisions as the colour path: its gray is within one or two levels of
``cvtColor``'s (tests/io/test_io_luma.py).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

import pipetrack
from pipetrack.analysis import FrameResult
from pipetrack.cli import main
from pipetrack.errors import ConfigError
from pipetrack.vision import VisionOptions


def _run(video: Path, **options: object) -> tuple[list[FrameResult], object]:
    with pipetrack.analyze(video, **options) as run:  # type: ignore[arg-type]
        results = list(run)
    return results, run.summary


def test_a_video_for_the_threshold_method_is_decoded_to_luma(media: dict[str, Path]) -> None:
    results, summary = _run(media["mp4"])
    assert summary.decoded == "luma"  # type: ignore[attr-defined]
    assert all(r.frame.image is not None and r.frame.image.ndim == 2 for r in results)
    colour, colour_summary = _run(media["mp4"], decode="color")
    assert colour_summary.decoded == "color"  # type: ignore[attr-defined]
    assert all(r.frame.image is not None and r.frame.image.ndim == 3 for r in colour)


def test_luma_and_colour_decoding_give_the_same_decisions(media: dict[str, Path]) -> None:
    luma, _ = _run(media["mp4"])
    colour, _ = _run(media["mp4"], decode="color")
    assert [r.status for r in luma] == [r.status for r in colour]
    for a, b in zip(luma, colour, strict=True):
        if a.set_point is not None and b.set_point is not None:
            # one gray level of difference moves a region edge by a pixel at most
            assert a.set_point == pytest.approx(b.set_point, abs=1.0)


def test_a_method_that_reads_colour_gets_colour(media: dict[str, Path]) -> None:
    _, summary = _run(media["mp4"], vision=VisionOptions(method="lines"), max_frames=3)
    assert summary.decoded == "color"  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="decode: 'luma' with method 'lines'"):
        pipetrack.analyze(media["mp4"], vision=VisionOptions(method="lines"), decode="luma")
    with pytest.raises(ConfigError, match="decode"):
        pipetrack.analyze(media["mp4"], decode="gray")  # type: ignore[arg-type]


def test_image_folders_are_read_as_they_are(media: dict[str, Path]) -> None:
    results, summary = _run(media["folder"])
    assert summary.decoded == "color"  # type: ignore[attr-defined]
    assert all(r.frame.image is None or r.frame.image.ndim == 3 for r in results)


def test_opencv_runs_one_thread_during_a_run_and_is_restored(media: dict[str, Path]) -> None:
    before = cv2.getNumThreads()
    seen = []
    with pipetrack.analyze(media["mp4"], max_frames=3) as run:
        for _ in run:
            seen.append(cv2.getNumThreads())
    assert seen == [1, 1, 1]
    assert cv2.getNumThreads() == before
    seen.clear()
    with pipetrack.analyze(media["mp4"], max_frames=2, opencv_threads=None) as run:
        for _ in run:
            seen.append(cv2.getNumThreads())
    assert seen == [before, before]
    with pytest.raises(ConfigError, match="opencv_threads"):
        pipetrack.analyze(media["mp4"], opencv_threads=0)


def test_the_cli_decodes_to_luma_unless_frames_are_written(
    media: dict[str, Path], tmp_path: Path
) -> None:
    def summary_of(*extra: str) -> dict[str, object]:
        out = tmp_path / "run.jsonl"
        with pytest.raises(SystemExit) as info:
            main(["analyze", str(media["mp4"]), "-o", str(out), "-q", *extra])
        assert info.value.code in (0, None)
        return json.loads((tmp_path / "run.summary.json").read_text())  # type: ignore[no-any-return]

    assert summary_of()["decoded"] == "luma"
    annotated = summary_of("--annotate", str(tmp_path / "run.mp4"))
    assert annotated["decoded"] == "color"
    assert summary_of("--method", "lines")["decoded"] == "color"
