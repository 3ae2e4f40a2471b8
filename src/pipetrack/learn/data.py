"""Read a folder written by :func:`pipetrack.synth.write_dataset` into arrays (no torch)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pipetrack.errors import SourceError

__all__ = ["load_dataset"]


def load_dataset(
    folder: str | Path, *, input_shape: tuple[int, int], limit: int | None = None
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Images and masks of a dataset folder, resized for the network.

    Parameters
    ----------
    folder
        A folder with ``NNNNNN.png`` and ``NNNNNN_mask.png`` files (and
        usually ``dataset.json``).
    input_shape
        ``(rows, cols)`` of the network's input; the masks come back at half
        of it (the network's output).
    limit
        Read at most this many samples (the first, in index order).

    Returns
    -------
    tuple
        uint8 images ``(n, rows, cols, 3)`` BGR, float32 masks
        ``(n, rows / 2, cols / 2)`` in [0, 1] (area-averaged), and the
        settings of ``dataset.json`` (empty if absent).

    Raises
    ------
    SourceError
        If the folder holds no samples or a file cannot be read.
    """
    root = Path(folder)
    images = sorted(p for p in root.glob("[0-9]*.png") if not p.stem.endswith("_mask"))
    if limit is not None:
        images = images[:limit]
    if not images:
        raise SourceError(f"--data {root}: no NNNNNN.png samples found")
    rows, cols = input_shape
    xs = np.empty((len(images), rows, cols, 3), np.uint8)
    ys = np.empty((len(images), rows // 2, cols // 2), np.float32)
    for i, path in enumerate(images):
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        mask = cv2.imread(str(path.with_name(path.stem + "_mask.png")), cv2.IMREAD_GRAYSCALE)
        if img is None or mask is None:
            raise SourceError(f"{path}: cannot read the image or its _mask.png")
        xs[i] = cv2.resize(img, (cols, rows), interpolation=cv2.INTER_AREA)
        small = cv2.resize(mask.astype(np.float32) / 255.0, (cols // 2, rows // 2),
                           interpolation=cv2.INTER_AREA)  # fmt: skip
        ys[i] = small
    meta_path = root / "dataset.json"
    meta: dict[str, Any] = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    return xs, ys, meta
