"""Fixtures for the simulator tests."""

from __future__ import annotations

import pytest
from sim_helpers import small

from pipetrack.sim import Scenario, builtin_scenario


@pytest.fixture
def paper_small() -> Scenario:
    return small(builtin_scenario("paper"))
