"""Annotated frames are drawn and encoded on a writer thread (issue 24, point 1).

What is written must not change: every record gets its frame, in order,
drawn exactly as ``FrameResult.annotate`` draws it, and an error of the
annotated output still reaches the caller.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

import pipetrack
from pipetrack.analysis import ResultWriter
from pipetrack.analysis.output import ANNOTATE_QUEUE_FRAMES
from pipetrack.io.writers import OutputError
from pipetrack.vision import render_scene
from pipetrack.vision.scenes import SCENE_PRESETS

FRAMES = [render_scene(SCENE_PRESETS[name]).image for name in ("staged", "haze", "weedy")] * 4


def test_every_frame_is_written_in_order_as_annotate_draws_it(tmp_path: Path) -> None:
    records, folder = tmp_path / "r.jsonl", tmp_path / "ann"
    with pipetrack.analyze([*FRAMES[:5], None, *FRAMES[5:]], fps=2.0) as run:
        results = list(run)
    with ResultWriter(records=records, annotate=folder, frame_count=len(results)) as writer:
        for result in results:
            writer.write(result)
    lines = records.read_text(encoding="utf-8").splitlines()
    assert [json.loads(line)["index"] for line in lines] == list(range(len(results)))
    written = sorted(folder.iterdir())
    assert len(written) == len(results) > ANNOTATE_QUEUE_FRAMES
    for result, path in zip(results, written, strict=True):
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        assert np.array_equal(image, result.overlay(size_hw=(480, 640)))  # PNG: lossless
    assert writer.annotate_ms > 0
    assert writer.write_ms > 0


def test_an_annotation_error_reaches_the_caller(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pipetrack.analyze(FRAMES, fps=2.0) as run:
        results = list(run)
    writer = ResultWriter(records=tmp_path / "r.jsonl", annotate=tmp_path / "ann")
    assert writer.images is not None
    calls: list[int] = []

    def full_disk(image: np.ndarray, *, index: int, name: str | None = None) -> None:
        calls.append(index)
        raise OutputError(f"{tmp_path / 'ann'}: no space left on device")

    monkeypatch.setattr(writer.images, "write", full_disk)

    def write_all() -> None:
        try:
            for result in results:
                writer.write(result)
        finally:
            writer.close()

    with pytest.raises(OutputError, match="no space left"):  # by a later write() or close()
        write_all()
    assert calls[0] == 0
    writer.discard()
    assert not (tmp_path / "ann").exists()


def test_frames_of_another_size_get_their_own_buffer(tmp_path: Path) -> None:
    # the writer thread draws every frame in one buffer while the size stays
    small = cv2.resize(FRAMES[0], (320, 240), interpolation=cv2.INTER_AREA)
    frames = [FRAMES[0], small, FRAMES[1], small, None, FRAMES[2]]
    with pipetrack.analyze(frames, fps=2.0) as run:
        results = list(run)
    folder = tmp_path / "ann"
    with ResultWriter(annotate=folder, frame_count=len(results)) as writer:
        for result in results:
            writer.write(result)
    written = sorted(folder.iterdir())
    for result, path in zip(results, written, strict=True):
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        # the missing frame's placeholder takes the size of the frame before it
        assert np.array_equal(image, result.overlay(size_hw=(240, 320)))
