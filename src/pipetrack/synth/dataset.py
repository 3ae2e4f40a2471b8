"""Write many samples to a folder, in parallel and reproducibly."""

from __future__ import annotations

import json
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pipetrack.errors import ConfigError, SourceError

__all__ = ["sample_record", "write_dataset", "write_sample"]

_CHUNK = 16


def sample_record(sample: Any) -> dict[str, Any]:
    """The JSON record of a :class:`~pipetrack.synth.sample.SynthSample`."""
    return {
        "shape": list(sample.mask.shape),
        "pipe_px": int(np.count_nonzero(sample.mask)),
        "centreline_rc": [
            [round(float(r), 1), round(float(c), 1)] for r, c in sample.centreline[::8]
        ],
        "params": sample.params,
    }


#: A sample renderer: ``render(seed, index, *, shape, negatives)`` -> a sample
#: with ``image``, ``mask``, ``centreline`` and ``params``.
Renderer = Callable[..., Any]


def write_sample(
    out: Path,
    seed: int,
    index: int,
    negatives: float,
    shape: tuple[int, int],
    render: Renderer | None = None,
) -> int:
    """Render and write sample ``index`` (``NNNNNN.png``, ``_mask.png``, ``.json``); return it."""
    from pipetrack.synth.sample import render_sample

    s = (render or render_sample)(seed, index, shape=shape, negatives=negatives)
    stem = out / f"{index:06d}"
    cv2.imwrite(str(stem) + ".png", s.image)
    cv2.imwrite(str(stem) + "_mask.png", s.mask.astype(np.uint8) * 255)
    text = json.dumps(sample_record(s), sort_keys=True, indent=1)
    Path(str(stem) + ".json").write_text(text + "\n", encoding="utf-8")
    return index


def _write_chunk(
    args: tuple[str, int, list[int], float, tuple[int, int], Renderer | None],
) -> int:
    out, seed, indices, negatives, shape, render = args
    for i in indices:
        write_sample(Path(out), seed, i, negatives, shape, render)
    return len(indices)


def _check_settings(*, n: object, seed: object, workers: object, negatives: object) -> None:
    for name, v, low in (("n", n, 1), ("seed", seed, 0), ("workers", workers, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise ConfigError(f"{name}: expected an integer >= {low}, got {v!r}")
    if not isinstance(negatives, int | float) or not 0.0 <= float(negatives) <= 1.0:
        raise ConfigError(f"negatives: expected a fraction in [0, 1], got {negatives!r}")


def _run(
    jobs: list[tuple[str, int, list[int], float, tuple[int, int], Renderer | None]],
    *,
    workers: int,
    progress: Callable[[int], None] | None,
) -> None:
    """Write the chunks in this process (``workers == 1``) or in a process pool."""
    if workers == 1:
        for job in jobs:
            done = _write_chunk(job)
            if progress is not None:
                progress(done)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for done in pool.map(_write_chunk, jobs):
                if progress is not None:
                    progress(done)


def write_dataset(
    out: str | Path,
    *,
    n: int,
    seed: int = 0,
    workers: int = 1,
    negatives: float = 0.2,
    shape: tuple[int, int] = (192, 256),
    progress: Callable[[int], None] | None = None,
    render: Renderer | None = None,
    settings: dict[str, Any] | None = None,
) -> Path:
    """Write ``n`` samples to ``out`` and ``out/dataset.json`` with the settings.

    Each sample is a function of ``(seed, index)`` only, so the files are
    byte-identical whatever ``workers`` is.

    Parameters
    ----------
    out
        The folder (created if needed).
    n
        Number of samples, at least 1.
    seed
        The dataset's seed.
    workers
        Processes (1 = in this process).
    negatives
        Share of pipe-free samples, in [0, 1].
    shape
        ``(rows, cols)`` of the images.
    progress
        Called with the number of samples just written, after each chunk.
    render
        The sample renderer, ``render(seed, index, *, shape, negatives)``
        returning a sample with ``image``, ``mask``, ``centreline`` and
        ``params`` (a module-level function or a ``functools.partial`` of
        one, so that worker processes can receive it); ``None`` is
        :func:`~pipetrack.synth.sample.render_sample`.
        :func:`pipetrack.learn.scenes.write_scenes` passes one that mixes in
        the simulator's frames.
    settings
        Entries added to ``dataset.json`` (the renderer's own settings).

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    ConfigError
        If ``n``, ``seed``, ``workers`` or ``negatives`` is out of range.
    SourceError
        If the folder cannot be created.
    """
    _check_settings(n=n, seed=seed, workers=workers, negatives=negatives)
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SourceError(f"out: cannot create {folder}: {exc}") from exc
    shape = (int(shape[0]), int(shape[1]))
    chunks = [list(range(i, min(i + _CHUNK, n))) for i in range(0, n, _CHUNK)]
    jobs = [(str(folder), int(seed), c, float(negatives), shape, render) for c in chunks]
    _run(jobs, workers=workers, progress=progress)
    record = {"n": n, "seed": int(seed), "negatives": float(negatives),
              "shape": list(shape), "generator": "pipetrack.synth.render_sample"}  # fmt: skip
    record.update(settings or {})
    (folder / "dataset.json").write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    return folder
