"""Real footage as the judge (issue 19, point 1): perception scored on labelled real photos.

The images are the ``realset`` (README.md and manifest.csv there): real
underwater photos of pipes, cables and bare seabed with hand-made masks,
each in split ``dev`` or ``test``. Their licences allow evaluation only, so
they live outside the repository and are read from ``../shared/realset/``
next to the repository's folder, or from the folder ``PIPETRACK_REALSET``
names. When that folder (or its manifest.csv) is absent the script prints
``skipped: realset folder not found at ...`` and exits 0. Nothing derived
from them may enter the repository: the overlay sheets go to
``pipetrack-out/bench/`` (git-ignored).

Every method in ``METHODS`` is a function from a BGR image to a bool mask
of the image's size and a status (``"found"``, ``"low_confidence"`` or
``"lost"``): the shipped ``perceive()`` and ``perceive()`` with one option
changed (each other ``auto_method``, a fixed polarity, without the polarity
retry, the far-end growth, the collinear join or the shape checks, at full
resolution), the learned methods (``method="learned"``, ``"auto"``: the
shipped ONNX segmenter) and the classical line methods (``method="lines"``,
``"hybrid"``: :mod:`pipetrack.vision.lines`). A new segmenter is one more
line in that list.

Per image the scores of :mod:`pipetrack.vision.scoring`: IoU, hit rows
(share of the rows the true pipe crosses in which the predicted mask's
centre, the mean column of its pixels, lies within 0.06 x the width of the
true one), false rows (share of the image's rows holding a predicted pixel
more than 0.08 x the height from the nearest true pixel), the status, and
the judgement: a negative is ok when ``lost``; a pipe or cable image when it
is not ``lost`` with hit rows >= 0.60 and false rows <= 0.15. Tables per
category (pipe, cable, negative) and overall, for ``dev`` and ``test``
apart: choose on dev, report test. Per method an overlay sheet
``pipetrack-out/bench/real_<method>.png`` (the true mask's outline in
green, the predicted mask tinted magenta, a caption per image), and all
figures in ``pipetrack-out/bench/real.json``.

Goals (issue 19), on the test split:

* a pipe in view (category pipe or cable, the issue's 11 real cases: 5 in
  test) is judged ok in >= 90 % of the images;
* a negative (no pipe in view: 2 in test) is ``lost`` in >= 90 % of them.

They are judged for the shipped ``perceive()`` and for the method that
does best on dev. **Exit code:** unlike the other bench scripts, a missed
goal here prints ``MISS (goal of issue 19, not yet met)`` and still exits 0:
perception on real footage is known to fall short today (the later points of
issue 19), and ``make bench`` must keep running the other benchmarks' gates;
the figures are printed and written either way. ``--strict`` exits 1 on a
miss, for when the goals are met and should be kept. A broken realset (a
missing file, a mask of another size) is an error, exit 1.

Run: ``.venv/bin/python benchmarks/bench_real.py [--out DIR] [--strict]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from pipetrack.vision import (
    AUTO_METHODS,
    RECOVERIES,
    Judgement,
    MaskScore,
    VisionOptions,
    judge,
    perceive_with,
    score_mask,
)

ROOT = Path(__file__).resolve().parents[1]
REALSET_ENV = "PIPETRACK_REALSET"
DEFAULT_REALSET = ROOT.parent / "shared" / "realset"
SPLITS = ("dev", "test")
CATEGORIES = ("pipe", "cable", "negative")
GOAL_SHARE = 0.90  # issue 19: >= 90 % of the pipe images ok, >= 90 % of the negatives lost

Status = Literal["found", "low_confidence", "lost"]
Segmenter = Callable[[np.ndarray], tuple[np.ndarray, Status]]


@dataclass(frozen=True)
class Method:
    """A segmenter under test: BGR image -> (bool mask of the image's size, status)."""

    name: str
    segment: Segmenter
    note: str


def perceive_method(name: str, note: str, **options: object) -> Method:
    """``perceive()`` with ``options`` (validated once) as a :class:`Method`."""
    prepared = VisionOptions.from_flat(**options)

    def segment(image: np.ndarray) -> tuple[np.ndarray, Status]:
        p = perceive_with(image, prepared)
        return p.mask, p.status

    return Method(name, segment, note)


METHODS: list[Method] = [
    perceive_method("default", "perceive(), the shipped defaults (auto_method='flatten')"),
    *(perceive_method(m, f"auto_method={m!r}", auto_method=m) for m in AUTO_METHODS[1:]),
    perceive_method("light", "polarity='light'", polarity="light"),
    perceive_method("dark", "polarity='dark'", polarity="dark"),
    # The ablation: each recovery heuristic of pipetrack.vision.RECOVERIES off, alone.
    *(
        perceive_method(
            "no-" + name.replace("_", "-"),
            f"VisionOptions().without({name!r}): {entry.option}={entry.off!r}",
            **{entry.option: entry.off},
        )
        for name, entry in RECOVERIES.items()
    ),
    perceive_method("no-shape-checks", "shape_checks=False", shape_checks=False),
    perceive_method("full-res", "max_width_px=None (no shrinking)", max_width_px=None),
    perceive_method(
        "learned", "method='learned' (the shipped ONNX U-Net, cv2.dnn)", method="learned"
    ),
    perceive_method(
        "learned-unstraightened",
        "method='learned', straighten=False (the network's mask, not its band)",
        method="learned",
        straighten=False,
    ),
    perceive_method(
        "auto",
        "method='auto' (threshold where found, else learned where confident, else threshold)",
        method="auto",
    ),
    perceive_method(
        "auto-learned-first",
        "method='auto', auto_order='learned-first' (learned where confident, else threshold)",
        method="auto",
        auto_order="learned-first",
    ),
    perceive_method(
        "lines", "method='lines' (the band between two straight edges, Hough)", method="lines"
    ),
    perceive_method(
        "hybrid", "method='hybrid' (threshold when found, else lines)", method="hybrid"
    ),
]


@dataclass(frozen=True)
class Item:
    """One labelled image of the realset."""

    name: str
    split: str
    category: str
    image: np.ndarray
    truth: np.ndarray


@dataclass(frozen=True)
class Result:
    """One method on one image."""

    item: Item
    mask: np.ndarray
    status: Status
    score: MaskScore
    verdict: Judgement
    ms: float


@dataclass
class Run:
    """One method on every image."""

    method: Method
    results: list[Result] = field(default_factory=list)


def find_realset() -> Path:
    """The realset folder: ``$PIPETRACK_REALSET`` if set, else ``../shared/realset``."""
    env = os.environ.get(REALSET_ENV, "")
    return Path(env).expanduser() if env else DEFAULT_REALSET


def load_realset(folder: Path) -> list[Item]:
    """Every image and mask the manifest lists (masks as bool: ``> 0``)."""
    items = []
    with (folder / "manifest.csv").open(newline="", encoding="utf-8") as f:
        for line, row in enumerate(csv.DictReader(f), start=2):
            where = f"{folder / 'manifest.csv'}:{line}"
            if row["split"] not in SPLITS or row["category"] not in CATEGORIES:
                raise SystemExit(
                    f"{where}: unknown split or category {row['split']!r}, "
                    f"{row['category']!r}; expected {SPLITS}, {CATEGORIES}"
                )
            image = cv2.imread(str(folder / row["file"]), cv2.IMREAD_COLOR)
            mask = cv2.imread(str(folder / row["mask_file"]), cv2.IMREAD_GRAYSCALE)
            if image is None or mask is None:
                raise SystemExit(f"{where}: cannot read {row['file']} or {row['mask_file']}")
            if mask.shape != image.shape[:2]:
                raise SystemExit(
                    f"{where}: mask {mask.shape} differs from the image {image.shape[:2]}"
                )
            items.append(
                Item(Path(row["file"]).stem, row["split"], row["category"], image, mask > 0)
            )
    return items


def run_method(method: Method, items: list[Item]) -> Run:
    run = Run(method)
    for item in items:
        start = time.perf_counter()
        mask, status = method.segment(item.image)
        ms = (time.perf_counter() - start) * 1e3
        score = score_mask(mask, item.truth)
        run.results.append(Result(item, mask, status, score, judge(score, status), ms))
    return run


def _fmt(value: float, width: int = 5) -> str:
    return f"{'-':>{width}s}" if math.isnan(value) else f"{value:{width}.2f}"


def _mean(values: list[float]) -> float:
    kept = [v for v in values if not math.isnan(v)]
    return statistics.fmean(kept) if kept else math.nan


_SHORT = {"found": "found", "low_confidence": "low", "lost": "lost"}


def print_images(run: Run) -> None:
    print(f"\n{run.method.name}: {run.method.note}")
    print(
        f"  {'image':24s} {'split':5s} {'category':8s} {'status':6s} "
        f"{'IoU':>5s} {'hit':>5s} {'false':>5s}  judged"
    )
    for split in SPLITS:
        for r in (r for r in run.results if r.item.split == split):
            s = r.score
            verdict = "ok" if r.verdict.ok else f"miss ({r.verdict.reason})"
            print(
                f"  {r.item.name:24s} {split:5s} {r.item.category:8s} "
                f"{_SHORT[r.status]:6s} {_fmt(s.iou)} {_fmt(s.hit_rows)} "
                f"{_fmt(s.false_rows)}  {verdict}"
            )


def summary(results: list[Result]) -> dict[str, float | int]:
    """Counts and means of a group of results (IoU and hit rows over pipe images only)."""
    pipes = [r for r in results if not r.score.negative]
    return {
        "n": len(results),
        "ok": sum(r.verdict.ok for r in results),
        "found": sum(r.status == "found" for r in results),
        "low_confidence": sum(r.status == "low_confidence" for r in results),
        "lost": sum(r.status == "lost" for r in results),
        "iou": _mean([r.score.iou for r in pipes]),
        "hit_rows": _mean([r.score.hit_rows for r in pipes]),
        "false_rows": _mean([r.score.false_rows for r in results]),
        "median_ms": statistics.median(r.ms for r in results) if results else math.nan,
    }


def groups(run: Run, split: str) -> dict[str, list[Result]]:
    here = [r for r in run.results if r.item.split == split]
    out = {c: [r for r in here if r.item.category == c] for c in CATEGORIES}
    out["pipe+cable"] = out["pipe"] + out["cable"]
    out["all"] = here
    return out


def print_summary(run: Run) -> None:
    print(
        f"  {'':5s} {'group':10s} {'n':>2s} {'ok':>3s} {'found':>5s} {'low':>4s} "
        f"{'lost':>4s} {'IoU':>5s} {'hit':>5s} {'false':>5s} {'ms':>6s}"
    )
    for split in SPLITS:
        for name, results in groups(run, split).items():
            if not results:
                continue
            s = summary(results)
            print(
                f"  {split:5s} {name:10s} {s['n']:2d} {s['ok']:3d} {s['found']:5d} "
                f"{s['low_confidence']:4d} {s['lost']:4d} {_fmt(s['iou'])} "
                f"{_fmt(s['hit_rows'])} {_fmt(s['false_rows'])} "
                f"{s['median_ms']:6.1f}"
            )


def goals(run: Run, split: str) -> list[tuple[str, float, bool]]:
    """(label, share, met) of the issue-19 goals on ``split``."""
    g = groups(run, split)
    out = []
    for name, label in (
        ("pipe+cable", "pipe in view judged ok (hit >= 0.60, false <= 0.15)"),
        ("negative", "no pipe in view judged lost"),
    ):
        results = g[name]
        share = sum(r.verdict.ok for r in results) / len(results) if results else math.nan
        ok = bool(results) and share >= GOAL_SHARE
        out.append(
            (f"{label}: {share:.0%} of {len(results)} {split} images, goal >= 90 %", share, ok)
        )
    return out


# --- the overlay sheet: OpenCV drawing only -------------------------------------------------

_CELL_W = 320
_TRUTH_BGR = (0, 255, 0)
_PRED_BGR = (255, 0, 255)
_STATUS_BGR = {"found": (80, 255, 80), "low_confidence": (0, 215, 255), "lost": (80, 80, 255)}


def _thumbnail(r: Result) -> np.ndarray:
    rows, cols = r.item.truth.shape
    size = (_CELL_W, max(round(rows * _CELL_W / cols), 1))
    image = cv2.resize(r.item.image, size, interpolation=cv2.INTER_AREA)
    pred = cv2.resize(r.mask.astype(np.float32), size, interpolation=cv2.INTER_AREA) >= 0.25
    truth = cv2.resize(r.item.truth.astype(np.float32), size, interpolation=cv2.INTER_AREA) > 0
    image[pred] = (image[pred] * 0.45 + np.array(_PRED_BGR) * 0.55).astype(np.uint8)
    contours, _ = cv2.findContours(
        truth.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
    )
    cv2.drawContours(image, contours, -1, _TRUTH_BGR, 1, cv2.LINE_AA)
    return image


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour: tuple[int, ...]) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)


def _order(item: Item) -> tuple[int, int]:
    return SPLITS.index(item.split), CATEGORIES.index(item.category)


def overlay_sheet(run: Run, *, columns: int = 5) -> np.ndarray:
    """A grid of thumbnails (dev first), each with its caption, under a legend."""
    ordered = sorted(run.results, key=lambda r: _order(r.item))
    thumbs = [_thumbnail(r) for r in ordered]
    cell_h = max(t.shape[0] for t in thumbs)
    caption_h, header_h = 40, 30
    n_rows = math.ceil(len(thumbs) / columns)
    sheet = np.full((header_h + n_rows * (cell_h + caption_h), columns * _CELL_W, 3), 32, np.uint8)
    _text(sheet, f"{run.method.name}: {run.method.note}", (6, 19), (255, 255, 255))
    legend = "green outline: true mask   magenta: predicted mask"
    _text(sheet, legend, (columns * _CELL_W - 410, 19), (200, 200, 200))
    for k, (thumb, r) in enumerate(zip(thumbs, ordered, strict=True)):
        y = header_h + (k // columns) * (cell_h + caption_h)
        x = (k % columns) * _CELL_W
        sheet[y : y + thumb.shape[0], x : x + _CELL_W] = thumb
        s = r.score
        verdict = "OK" if r.verdict.ok else "MISS"
        _text(
            sheet,
            f"{r.item.name} ({r.item.split}, {r.item.category})",
            (x + 4, y + cell_h + 15),
            (255, 255, 255),
        )
        _text(
            sheet,
            f"{_SHORT[r.status]}  IoU {_fmt(s.iou, 4)} hit {_fmt(s.hit_rows, 4)} "
            f"false {_fmt(s.false_rows, 4)}  {verdict}",
            (x + 4, y + cell_h + 33),
            _STATUS_BGR[r.status],
        )
    return sheet


def to_json(runs: list[Run], chosen: str) -> dict[str, object]:
    """Every figure of the run (``nan`` as ``null``)."""
    methods: dict[str, object] = {}
    for run in runs:
        methods[run.method.name] = {
            "note": run.method.note,
            "images": [
                {
                    "name": r.item.name,
                    "split": r.item.split,
                    "category": r.item.category,
                    "status": r.status,
                    **{
                        k: (None if isinstance(v, float) and math.isnan(v) else v)
                        for k, v in r.score.to_dict().items()
                    },
                    "ok": r.verdict.ok,
                    "reason": r.verdict.reason,
                    "ms": r.ms,
                }
                for r in run.results
            ],
        }
    return {"chosen_on_dev": chosen, "methods": methods}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=ROOT / "pipetrack-out" / "bench", help="sheets and JSON here"
    )
    parser.add_argument("--strict", action="store_true", help="exit 1 when a goal is missed")
    args = parser.parse_args(argv)

    folder = find_realset()
    if not (folder / "manifest.csv").is_file():
        print(
            f"skipped: realset folder not found at {folder} "
            f"(no manifest.csv; set {REALSET_ENV} to point elsewhere)"
        )
        return 0
    cv2.setNumThreads(1)
    start = time.perf_counter()
    items = load_realset(folder)
    counts = {
        s: ", ".join(
            f"{sum(i.split == s and i.category == c for i in items)} {c}" for c in CATEGORIES
        )
        for s in SPLITS
    }
    print(f"realset: {folder} ({len(items)} images; dev: {counts['dev']}; test: {counts['test']})")
    print("choose on dev, report test: dev figures may guide a choice, test figures only report")
    print(
        "per group: IoU and hit = means over the pipe and cable images; false = mean over all "
        "(on a negative: the share of rows holding mask); ms = median time of one call"
    )

    runs = [run_method(m, items) for m in METHODS]
    for run in runs:
        print_images(run)
        print_summary(run)

    print("\njudged ok per image (o = ok, . = miss), methods in the order above")
    print(f"  {'image':24s} {'split':5s} " + " ".join(f"{k:>2d}" for k in range(len(runs))))
    for k in sorted(range(len(items)), key=lambda k: _order(items[k])):
        marks = " ".join(f"{'o' if run.results[k].verdict.ok else '.':>2s}" for run in runs)
        print(f"  {items[k].name:24s} {items[k].split:5s} {marks}")
    print("  methods: " + ", ".join(f"{k} {run.method.name}" for k, run in enumerate(runs)))

    def dev_ok(run: Run) -> int:
        return sum(r.verdict.ok for r in run.results if r.item.split == "dev")

    # The method judging the most dev images ok is a candidate only: the
    # default is chosen on dev and on the simulator's development suites
    # (docs/vision.md, *The default method*). max() keeps the first of
    # equals, and the default comes first.
    chosen = max(runs, key=dev_ok)
    missed = False
    print("\ngoals of issue 19, on the test split")
    n_dev = sum(i.split == "dev" for i in items)
    judged = [("shipped perceive()", runs[0])]
    if chosen is not runs[0]:
        judged.append((f"best on realset dev (a candidate): {chosen.method.name}", chosen))
    for label, run in judged:
        print(f"  {label} (dev: {dev_ok(run)} of {n_dev} ok)")
        for text, _, ok in goals(run, "test"):
            missed = missed or not ok
            print(f"    [{'PASS' if ok else 'MISS (goal of issue 19, not yet met)'}] {text}")
    if chosen is runs[0]:
        print("  best on realset dev: the default (no other method judged more dev images ok)")

    args.out.mkdir(parents=True, exist_ok=True)
    for run in runs:
        cv2.imwrite(str(args.out / f"real_{run.method.name}.png"), overlay_sheet(run))
    (args.out / "real.json").write_text(
        json.dumps(to_json(runs, chosen.method.name), indent=1) + "\n", encoding="utf-8"
    )
    print(
        f"\nsheets: {args.out}/real_<method>.png, figures: {args.out}/real.json "
        f"({time.perf_counter() - start:.1f} s)"
    )
    return 1 if (missed and args.strict) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
