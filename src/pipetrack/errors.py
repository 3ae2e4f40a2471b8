"""The exception hierarchy of pipetrack.

Every error pipetrack raises on purpose derives from :class:`PipetrackError`,
and where a builtin fits, from that builtin too, so ``except ValueError``
keeps working for callers who do not know pipetrack. Messages name the
parameter (or file and line), the bad value and what was expected.

The CLI maps these to exit code 2 (bad usage or bad input) except
:class:`PipetrackRuntimeError`, which maps to 1.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "ConfigError",
    "FisFormatError",
    "FuzzyError",
    "ImageError",
    "MissingDependencyError",
    "PipetrackError",
    "PipetrackRuntimeError",
    "ScenarioError",
    "SourceError",
    "TuningError",
    "VehicleError",
    "VehicleLostError",
    "VehicleRefusedError",
]


class PipetrackError(Exception):
    """Root of every error pipetrack raises on purpose."""


class ConfigError(PipetrackError, ValueError):
    """An option, parameter or configuration value is invalid.

    Parameters
    ----------
    message
        What was wrong: the parameter, the bad value and what was expected.
    """


class FuzzyError(ConfigError):
    """A fuzzy system, variable, term or rule is invalid."""


class FisFormatError(PipetrackError, ValueError):
    """A fuzzy-system file (``.fis``, ``.fcl``, ``.fll``) is malformed.

    Parameters
    ----------
    message
        What was expected at that place.
    path
        The file, or ``None`` for text that came from no file.
    line
        1-based line number, or ``None`` when the problem is not tied to a line.
    """

    def __init__(self, message: str, *, path: str | Path | None = None, line: int | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        self.detail = message
        where = self.path if self.path is not None else "<text>"
        if line is not None:
            where = f"{where}:{line}"
        super().__init__(f"{where}: {message}")


class ScenarioError(ConfigError):
    """A scenario file or scenario value is invalid (names the file and key)."""


class ImageError(PipetrackError, ValueError):
    """An image cannot be used: wrong shape, dtype, size or content."""


class MissingDependencyError(PipetrackError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""


class SourceError(PipetrackError, OSError):
    """A frame source (file, folder, video, camera, stream) cannot be read."""


class TuningError(PipetrackError):
    """Tuning cannot proceed (bad checkpoint, incompatible resume, ...)."""


class PipetrackRuntimeError(PipetrackError, RuntimeError):
    """A failure during a run that is not the user's input's fault (exit code 1)."""


class VehicleError(PipetrackError):
    """Root of the errors of a MAVLink vehicle (:mod:`pipetrack.vehicle`)."""


class VehicleRefusedError(VehicleError, ValueError):
    """The vehicle cannot be driven as asked: a wrong system id, a ``MAV_GCS_SYSID``
    that is not ours, a mode or arming it refused (exit code 2: fix the setup)."""


class VehicleLostError(VehicleError, PipetrackRuntimeError):
    """The vehicle went silent (no heartbeat within the limit) or never answered
    (exit code 1)."""
