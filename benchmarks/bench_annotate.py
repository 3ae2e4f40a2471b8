"""Benchmark: ``pipetrack analyze --annotate`` against plain analysis, on 1920 x 1080 video.

Target (issue 24, point 1): writing the annotated video costs at most 2 x the
wall time of the plain analysis of the same file (records only), i.e.

    wall(analyze + annotated mp4) / wall(analyze) <= 2

measured in the same run on the same generated file (mp4v, 1920 x 1080,
25 fps, the scene of ``bench_analyze.py``), alternating, three rounds,
medians. The annotated frames are drawn and encoded on a writer thread
beside the analysis (``ResultWriter``), and the pipe's tint is blended only
within its bounding box. Also shown: the overlay alone
(``Perception.overlay``) against the blend over the whole frame that it
replaced (``cv2.addWeighted`` of the frame and a frame-sized tint, then
``canvas[mask] = blended[mask]``, about 30 ms of the old overlay at 1080p).

Like the other benches, the target has a stated margin: beyond the limit but
within the margin is ``NEAR`` and passes; beyond the margin fails (exit 1).
Run alone with ``.venv/bin/python benchmarks/bench_annotate.py``.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import bench_analyze
import pipetrack
from _targets import judge
from bench_analyze import make_video
from pipetrack.analysis import ResultWriter
from pipetrack.vision.overlay import PIPE_TINT_BGR

N_FRAMES = 60
ROUNDS = 3


def time_plain(path: Path) -> tuple[float, float]:
    """Wall and CPU seconds to analyse every frame (records to a file)."""
    start, cpu = time.perf_counter(), time.process_time()
    with pipetrack.analyze(path) as run, ResultWriter(records=path.with_suffix(".jsonl")) as w:
        for result in run:
            w.write(result)
    return time.perf_counter() - start, time.process_time() - cpu


def time_annotated(path: Path) -> tuple[float, float]:
    """Wall and CPU seconds to analyse every frame and write the annotated video too."""
    start, cpu = time.perf_counter(), time.process_time()
    with (
        pipetrack.analyze(path) as run,
        ResultWriter(
            records=path.with_suffix(".jsonl"),
            annotate=path.with_name("annotated.mp4"),
            fps=run.source.fps,
            frame_size_hw=run.source.frame_size,
        ) as w,
    ):
        for result in run:
            w.write(result)
    return time.perf_counter() - start, time.process_time() - cpu


def _whole_frame_tint(canvas: np.ndarray, mask: np.ndarray) -> None:
    """The tint as drawn before issue 24: blended over the whole frame."""
    tint = np.empty_like(canvas)
    tint[:] = PIPE_TINT_BGR
    blended = cv2.addWeighted(canvas, 0.5, tint, 0.5, 0.0)
    canvas[mask] = blended[mask]


def time_overlay(path: Path) -> tuple[float, float]:
    """Median ms of ``Perception.overlay`` and of the whole-frame blend, one frame."""
    cap = cv2.VideoCapture(str(path))
    ok, image = cap.read()
    cap.release()
    assert ok
    p = pipetrack.vision.perceive(image)
    mask = p.mask
    overlay_ms, blend_ms = [], []
    for _ in range(20):
        start = time.perf_counter()
        p.overlay(image, set_points=[90.0] * 5)
        mid = time.perf_counter()
        _whole_frame_tint(image.copy(), mask)
        overlay_ms.append((mid - start) * 1e3)
        blend_ms.append((time.perf_counter() - mid) * 1e3)
    return statistics.median(overlay_ms), statistics.median(blend_ms)


def main() -> int:
    bench_analyze.WIDTH, bench_analyze.HEIGHT, bench_analyze.N_FRAMES = 1920, 1080, N_FRAMES
    with tempfile.TemporaryDirectory() as tmp:
        path = make_video(Path(tmp) / "bench_1080p.mp4")
        time_plain(path)  # warm-up: codec and file cache
        time_annotated(path)
        plain, annotated = [], []
        for _ in range(ROUNDS):
            plain.append(time_plain(path))
            annotated.append(time_annotated(path))
        overlay_ms, blend_ms = time_overlay(path)
    p = statistics.median(w for w, _ in plain)
    a = statistics.median(w for w, _ in annotated)
    ratio = a / p
    # CPU (every thread of the process): what the annotation costs whatever the load;
    # the wall ratio can reach it only where a second core is free
    cpu_ratio = statistics.median(pa[1] / pp[1] for pp, pa in zip(plain, annotated, strict=True))
    print(f"analyze on {N_FRAMES} frames of 1920 x 1080 mp4v, medians of {ROUNDS} rounds")
    print(f"  {'measure':44s}{'wall ms/frame':>14s}{'fps':>8s}")
    print(f"  {'analyze, records only':44s}{p / N_FRAMES * 1e3:14.2f}{N_FRAMES / p:8.1f}")
    print(f"  {'analyze + annotated mp4':44s}{a / N_FRAMES * 1e3:14.2f}{N_FRAMES / a:8.1f}")
    print(f"  overlay of one frame: {overlay_ms:.2f} ms")
    print(f"  the whole-frame blend it replaced, alone: {blend_ms:.2f} ms")
    print(
        f"  CPU time, annotated / plain (paired rounds, median): {cpu_ratio:.2f} "
        "(what the wall ratio comes to when no second core is free)"
    )
    line, ok = judge("annotated / plain analyze, wall time", ratio, 2.0, 0.15)
    print(f"  {line}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
