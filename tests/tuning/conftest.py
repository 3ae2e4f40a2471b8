"""Shared fixtures of the tuning tests."""

from __future__ import annotations

import pytest

from pipetrack.fuzzy import FuzzySystem
from pipetrack.steering import PAPER_FIS, load_steering_fis


@pytest.fixture(scope="session")
def paper_system() -> FuzzySystem:
    """The shipped hand-written steering system (src/pipetrack/data/paper.fis)."""
    return load_steering_fis(PAPER_FIS)
