"""Training scenes: randomized sea-like scenes, with a share of the simulator's own frames.

:func:`render_training_sample` draws sample ``index`` of a dataset with seed ``seed``:
with probability ``sim_frac`` a simulator frame
(:func:`pipetrack.sim.frames.render_sim_sample`: a development scenario, a
following vehicle's pose, the exact pipe mask), otherwise a sea-like scene
(:func:`pipetrack.synth.render_sample`, the very sample a dataset without
simulator frames has at that index). :func:`write_scenes` writes many in
parallel, reproducibly (``pipetrack dataset --sim-frac F``).

This module mixes two packages that know nothing of each other; it is why
``learn`` sits above ``sim`` in docs/architecture.md.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.sim.frames import SimSample, render_sim_sample
from pipetrack.synth import DEFAULT_SHAPE, SynthSample, render_sample, write_dataset

__all__ = ["render_training_sample", "uses_sim", "write_scenes"]

_SALT = 0x5135


def _check_sim_frac(sim_frac: object) -> float:
    ok = isinstance(sim_frac, int | float) and not isinstance(sim_frac, bool)
    if not ok or not 0.0 <= float(sim_frac) <= 1.0:  # type: ignore[arg-type]
        raise ConfigError(f"sim_frac: expected a fraction in [0, 1], got {sim_frac!r}")
    return float(sim_frac)  # type: ignore[arg-type]


def uses_sim(seed: int, index: int, *, sim_frac: float) -> bool:
    """Whether sample ``index`` of the dataset ``seed`` is a simulator frame.

    Its own random stream: the sea-like samples stay those of a dataset
    without simulator frames.
    """
    if sim_frac <= 0.0:
        return False
    return bool(np.random.default_rng([int(seed), int(index), _SALT]).random() < sim_frac)


def render_training_sample(
    seed: int,
    index: int,
    *,
    shape: tuple[int, int] = DEFAULT_SHAPE,
    negatives: float = 0.2,
    sim_frac: float = 0.0,
) -> SynthSample | SimSample:
    """Render sample ``index`` of the dataset with seed ``seed``.

    Parameters
    ----------
    seed, index
        The sample is a function of ``(seed, index)`` (and the options) only.
    shape
        ``(rows, cols)`` of the image.
    negatives
        Share of pipe-free samples (of each kind).
    sim_frac
        Share of simulator frames, in [0, 1].

    Returns
    -------
    SynthSample or SimSample
        Image, exact mask, centreline and parameters (``params["source"]``
        is ``"sim"`` for a simulator frame).

    Raises
    ------
    ConfigError
        If an option is out of range.
    """
    if uses_sim(seed, index, sim_frac=_check_sim_frac(sim_frac)):
        return render_sim_sample(seed, index, shape=shape, negatives=negatives)
    return render_sample(seed, index, shape=shape, negatives=negatives)


def write_scenes(
    out: str | Path,
    *,
    n: int,
    seed: int = 0,
    workers: int = 1,
    negatives: float = 0.2,
    sim_frac: float = 0.0,
    shape: tuple[int, int] = DEFAULT_SHAPE,
    progress: Callable[[int], None] | None = None,
) -> Path:
    """Write ``n`` training scenes to ``out``, a share ``sim_frac`` of them simulator frames.

    :func:`pipetrack.synth.write_dataset` with :func:`render_training_sample`: the
    same files (``NNNNNN.png``, ``_mask.png``, ``.json``; ``dataset.json``
    records ``sim_frac``), byte-identical whatever ``workers`` is. With
    ``sim_frac = 0`` the folder is the one ``write_dataset`` writes.

    Parameters
    ----------
    out
        The folder (created if needed).
    n
        Number of samples, at least 1.
    seed
        The dataset's seed (an integer >= 0).
    workers
        Processes (1 = in this process).
    negatives
        Share of pipe-free samples, in [0, 1].
    sim_frac
        Share of simulator frames, in [0, 1].
    shape
        ``(rows, cols)`` of the images.
    progress
        Called with the number of samples just written, after each chunk.

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    ConfigError
        If an option is out of range.
    SourceError
        If the folder cannot be created.
    """
    frac = _check_sim_frac(sim_frac)
    render: Callable[..., Any] | None = None
    settings: dict[str, Any] = {"sim_frac": frac}
    if frac > 0:
        render = functools.partial(render_training_sample, sim_frac=frac)
        settings["generator"] = "pipetrack.learn.scenes.render_training_sample"
    return write_dataset(out, n=n, seed=seed, workers=workers, negatives=negatives,
                         shape=shape, progress=progress, render=render,
                         settings=settings)  # fmt: skip
