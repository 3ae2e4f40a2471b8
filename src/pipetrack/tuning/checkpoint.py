"""Checkpoints: the tuner's whole state after every generation.

A checkpoint directory holds

``checkpoint.pkl``
    The CMA-ES object, the tuner's private random state, the history and the
    best candidate so far, and a fingerprint of the run's settings. Written
    after every generation to a temporary file, flushed to disk and renamed
    over the old one, so an interruption at any moment leaves either the old
    or the new checkpoint, never a torn one.
``best.fis``
    The best system found so far (MATLAB format), written the same way; it
    is always a complete, valid file.

Resuming (``tune(..., resume=True)``) reloads the state and continues;
because CMA-ES's sampling state, the tuner's random state and the
(deterministic) cost are all restored, a resumed run ends with the same
result as an uninterrupted one with the same seed.

The checkpoint is a Python pickle: load only checkpoints you wrote.
"""

from __future__ import annotations

import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipetrack.errors import TuningError

__all__ = [
    "BEST_FIS_NAME",
    "CHECKPOINT_NAME",
    "CHECKPOINT_VERSION",
    "Checkpoint",
    "atomic_write_bytes",
    "atomic_write_text",
    "load_checkpoint",
    "save_checkpoint",
]

CHECKPOINT_NAME = "checkpoint.pkl"
BEST_FIS_NAME = "best.fis"
CHECKPOINT_VERSION = 2


@dataclass(frozen=True, slots=True)
class Checkpoint:
    """The tuner's state at the end of a generation.

    Attributes
    ----------
    version
        Format version (:data:`CHECKPOINT_VERSION`).
    settings
        The run's settings (JSON-ready); a resume must present the same.
    generation
        Generations completed.
    evaluations
        Candidate evaluations so far (including the base system's).
    es
        The ``cma.CMAEvolutionStrategy`` object.
    rng_state
        The tuner's private NumPy legacy random state (CMA-ES samples with it).
    history
        One :class:`~pipetrack.tuning.cmaes.GenerationRecord` per generation.
    best_z
        Normalised coordinates of the best candidate so far.
    best_cost
        Its cost.
    initial_cost
        The base system's cost.
    elapsed_s
        Wall time spent so far (over all sessions).
    selected
        With a selection objective: ``(z, selection_cost, training_cost,
        generation)`` of the candidate it prefers so far; otherwise None.
    """

    version: int
    settings: dict[str, Any]
    generation: int
    evaluations: int
    es: Any
    rng_state: Any
    history: tuple[Any, ...]
    best_z: tuple[float, ...]
    best_cost: float
    initial_cost: float
    elapsed_s: float
    selected: tuple[tuple[float, ...], float, float, int] | None = None


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never half.

    Parameters
    ----------
    path
        Destination.
    data
        The bytes.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:  # an error, Ctrl-C or SIGTERM mid-write: no temporary file left
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write_bytes` for UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def save_checkpoint(directory: Path, checkpoint: Checkpoint) -> Path:
    """Write ``checkpoint.pkl`` in ``directory`` atomically.

    Parameters
    ----------
    directory
        The run's output directory (created if missing).
    checkpoint
        The state.

    Returns
    -------
    pathlib.Path
        The checkpoint file.
    """
    path = Path(directory) / CHECKPOINT_NAME
    atomic_write_bytes(path, pickle.dumps(checkpoint, protocol=pickle.HIGHEST_PROTOCOL))
    return path


def load_checkpoint(directory: Path) -> Checkpoint:
    """Read ``checkpoint.pkl`` from ``directory``.

    Parameters
    ----------
    directory
        The run's output directory.

    Returns
    -------
    Checkpoint

    Raises
    ------
    TuningError
        No checkpoint there, an unreadable one, or one of another format version.
    """
    path = Path(directory) / CHECKPOINT_NAME
    if not path.is_file():
        raise TuningError(
            f"{path}: no checkpoint to resume from (expected the {CHECKPOINT_NAME} an earlier "
            "run with the same --out wrote); run without --resume to start afresh"
        )
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except Exception as exc:  # a torn or foreign file
        raise TuningError(
            f"{path}: cannot read the checkpoint ({exc}); expected a pickle "
            "written by pipetrack tune"
        ) from exc
    if not isinstance(state, Checkpoint):
        raise TuningError(f"{path}: not a pipetrack tuning checkpoint")
    if state.version != CHECKPOINT_VERSION:
        raise TuningError(
            f"{path}: checkpoint format version {state.version}, expected {CHECKPOINT_VERSION}"
        )
    return state
