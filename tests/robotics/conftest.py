"""Fixtures for the robotics tests (bags, MCAP, batches, Dask)."""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest
from robotics_helpers import pipe_image


def write_video(path: Path, n: int, *, fps: float = 10.0) -> Path:
    """``n`` frames of :func:`pipe_image` (120 x 160) as an mp4v video."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, (160, 120))
    assert writer.isOpened(), path
    for i in range(n):
        writer.write(pipe_image(i))
    writer.release()
    return path


@pytest.fixture
def video(tmp_path: Path) -> Path:
    return write_video(tmp_path / "clip.mp4", 6)
