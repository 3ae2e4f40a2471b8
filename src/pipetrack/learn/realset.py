"""Score a model on the realset (real photos with masks, kept outside the repository).

The realset's licences allow evaluation only: it is read from its folder
(``$PIPETRACK_REALSET`` or ``../shared/realset``) and nothing of it is
written anywhere but the scores. ``benchmarks/bench_real.py`` is the full
benchmark; this is the summary recorded in the model's JSON.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

import cv2

from pipetrack.errors import SourceError

__all__ = ["default_realset", "score_realset"]


def default_realset() -> Path:
    """``$PIPETRACK_REALSET`` if set, else ``../shared/realset`` from the current folder."""
    env = os.environ.get("PIPETRACK_REALSET", "")
    return Path(env).expanduser() if env else Path("..") / "shared" / "realset"


def score_realset(
    folder: str | Path, *, model: str | None, methods: tuple[str, ...] = ("learned", "auto")
) -> dict[str, Any]:
    """Per method and split: images judged ok, pipes ok, negatives lost, mean IoU over pipes.

    Parameters
    ----------
    folder
        The realset folder (with ``manifest.csv``).
    model
        The ONNX model (``None``: the shipped one).
    methods
        ``perceive`` methods to score.

    Returns
    -------
    dict
        ``{method: {split: {"n", "ok", "pipes_ok", "pipes", "negatives_lost",
        "negatives", "iou"}}}``.

    Raises
    ------
    SourceError
        If the manifest or an image cannot be read.
    """
    from pipetrack.vision import judge, perceive, score_mask

    root = Path(folder)
    manifest = root / "manifest.csv"
    if not manifest.is_file():
        raise SourceError(f"realset: no manifest.csv in {root}")
    with manifest.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    out: dict[str, Any] = {}
    for method in methods:
        per: dict[str, dict[str, Any]] = {}
        for row in rows:
            image = cv2.imread(str(root / row["file"]), cv2.IMREAD_COLOR)
            truth = cv2.imread(str(root / row["mask_file"]), cv2.IMREAD_GRAYSCALE)
            if image is None or truth is None:
                raise SourceError(f"{manifest}: cannot read {row['file']} or {row['mask_file']}")
            p = perceive(image, method=method, model=model)  # type: ignore[arg-type]
            score = score_mask(p.mask, truth > 0)
            ok = judge(score, p.status).ok
            zero = {"n": 0, "ok": 0, "pipes": 0, "pipes_ok": 0, "negatives": 0}
            s = per.setdefault(row["split"], {**zero, "negatives_lost": 0, "iou_sum": 0.0})
            s["n"] += 1
            s["ok"] += int(ok)
            if score.negative:
                s["negatives"] += 1
                s["negatives_lost"] += int(p.status == "lost")
            else:
                s["pipes"] += 1
                s["pipes_ok"] += int(ok)
                s["iou_sum"] += score.iou
        for s in per.values():
            s["iou"] = round(s.pop("iou_sum") / s["pipes"], 3) if s["pipes"] else None
        out[method] = per
    return out
