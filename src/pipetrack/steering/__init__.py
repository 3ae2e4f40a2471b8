"""Steering: from one image's perception to five set points.

The paper's decision maker is a Mamdani fuzzy system; pipetrack ships it as
data (``paper.fis``), adds a tuned version (``paper_tuned.fis``, the
default), a non-fuzzy baseline to compare against (``direct.fis``) and a
lost-pipeline policy. See ``docs/steering.md``.
"""

from pipetrack.steering.controller import (
    EXTRAPOLATE_SEGMENTS,
    Decision,
    SteeringController,
    fill_invisible,
)
from pipetrack.steering.fis import (
    DATA_DIR,
    DEFAULT_FIS,
    DIRECT_FIS,
    PAPER_FIS,
    PAPER_TUNED_FIS,
    SHIPPED_SYSTEMS,
    SteeringFisError,
    load_steering_fis,
    set_points_from_features,
)
from pipetrack.steering.policy import LostPolicy, search_side

__all__ = [
    "DATA_DIR",
    "DEFAULT_FIS",
    "DIRECT_FIS",
    "EXTRAPOLATE_SEGMENTS",
    "PAPER_FIS",
    "PAPER_TUNED_FIS",
    "SHIPPED_SYSTEMS",
    "Decision",
    "LostPolicy",
    "SteeringController",
    "SteeringFisError",
    "fill_invisible",
    "load_steering_fis",
    "search_side",
    "set_points_from_features",
]
