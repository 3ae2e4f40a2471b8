"""pipetrack: follow a seabed pipeline by vision and fuzzy reasoning.

The package is light to import: sub-packages (``pipetrack.fuzzy``,
``pipetrack.vision``, ``pipetrack.sim`` ...) load on first access, and
nothing here imports matplotlib, rich or the CLI.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from pipetrack._version import __version__
from pipetrack.errors import PipetrackError

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack import fuzzy, sim, steering, tuning, vision
    from pipetrack.analysis import analyze

__all__ = [
    "PipetrackError",
    "__version__",
    "analyze",
    "fuzzy",
    "sim",
    "steering",
    "tuning",
    "vision",
]

_SUBPACKAGES = {
    "fuzzy",
    "vision",
    "steering",
    "sim",
    "tuning",
    "io",
    "plots",
    "analysis",
    "data",
    "records",
}


def __getattr__(name: str) -> Any:
    if name in _SUBPACKAGES:
        return importlib.import_module(f"pipetrack.{name}")
    if name == "analyze":
        return importlib.import_module("pipetrack.analysis").analyze
    raise AttributeError(f"module 'pipetrack' has no attribute {name!r}")
