"""Fixtures for the robotics tests (bags, MCAP, batches, Dask)."""

from __future__ import annotations

from pathlib import Path

import pytest
from robotics_helpers import write_video


@pytest.fixture
def video(tmp_path: Path) -> Path:
    return write_video(tmp_path / "clip.mp4", 6)
