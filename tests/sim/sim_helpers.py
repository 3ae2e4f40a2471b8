"""Shared helpers for the simulator tests (imported as ``sim_helpers``)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from pipetrack.sim import Scenario


def small(scenario: Scenario, width_px: int = 160, height_px: int = 120) -> Scenario:
    """The same scenario with a small camera image (cheap to render)."""
    return scenario.updated({"camera.width_px": width_px, "camera.height_px": height_px})


class FixedController:
    """A controller with the SteeringController shape that always answers the same."""

    def __init__(self, set_points: Any = 90.0, n: int = 5) -> None:
        self.set_points = np.broadcast_to(np.asarray(set_points, dtype=float), (n,)).copy()
        self.calls = 0
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def decide(self, perception: Any) -> SimpleNamespace:
        self.calls += 1
        return SimpleNamespace(
            set_points=self.set_points.copy(), mode="track", lost=False, reason="fixed"
        )
