"""Benchmark: ``pipetrack.analyze`` on 1280 x 720 and 1920 x 1080 video vs bare OpenCV decoding.

Target (issue 7, point 9): perception and decision together cost less than
decoding the same frames, i.e.

    (analyze time per frame - decode time per frame) / decode time per frame < 1

and issue 24's goal, at most half of it (``< 0.5``), at 720p and at 1080p
(60 frames there).

measured in the same run on the same generated file (mp4v, 1280 x 720, 25 fps:
a pipe drifting over a noisy, vignetted seabed), with the analysis reading
and analysing in turn on one thread (``prefetch=0``), so the difference is
what perception and decision cost. Runs alternate between bare decoding and
analysis, seven rounds; the table shows medians over rounds. Both are timed
per frame from the second frame on: opening the file and the first frame
(for the analysis also the luma probe, which decodes the first frame twice,
and the controller's fuzzy system, compiled on the first decision) are a
cost per run, not per frame, which a 6-second clip would spread over its
frames; that cost is printed on its own line.

The ratio is judged on CPU time (``time.process_time``: the work of every
thread of the process) and printed for wall time too. FFmpeg decodes on its
own threads, so in wall time part of the decoding overlaps perception, and
on a shared machine the wall ratio mostly measures the other load; CPU time
counts the work either way. The default analysis (``prefetch=2``: the next
frame decodes on a reading thread while the current one is analysed) is
timed as well: that is the throughput a user gets. The stage medians that
analyze records per frame are shown too (its ``decode`` is only the time
``read()`` blocks, shorter than the bare loop's per-frame time for the same
reason).

The target has a stated margin for the noise of a shared machine (paired
runs gave 0.92, 1.07 and 1.04 on the same code): a ratio within 1 passes,
one within 10 % beyond it is reported as ``NEAR`` and passes, one beyond
fails (exit 1).

Run alone with ``.venv/bin/python benchmarks/bench_analyze.py``.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import pipetrack
from _targets import judge

N_FRAMES = 150
WIDTH, HEIGHT = 1280, 720
ROUNDS = 7


def make_video(path: Path) -> Path:
    """Write the benchmark video: 8 recycled noisy backgrounds, a moving light pipe."""
    rng = np.random.default_rng(11)
    rows, cols = np.mgrid[0:HEIGHT, 0:WIDTH]
    vignette = 1.0 - 0.45 * (
        ((rows - HEIGHT / 2) / HEIGHT) ** 2 + ((cols - WIDTH / 2) / WIDTH) ** 2
    )
    backgrounds = []
    for _ in range(8):
        base = rng.normal(85.0, 14.0, (HEIGHT, WIDTH, 3)) * vignette[..., None]
        base[..., 0] += 15.0  # blue water cast
        backgrounds.append(cv2.GaussianBlur(np.clip(base, 0, 255).astype(np.uint8), (3, 3), 0))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 25.0, (WIDTH, HEIGHT))
    if not writer.isOpened():
        raise SystemExit(f"cannot write {path}")
    for i in range(N_FRAMES):
        image = backgrounds[i % 8].copy()
        bottom = int(WIDTH * 0.35 + 2 * i)
        cv2.line(image, (bottom, HEIGHT - 1), (bottom + 160, 0), (190, 200, 205), 90, cv2.LINE_AA)
        writer.write(image)
    writer.release()
    return path


def time_decode(path: Path, *, luma: bool = False) -> tuple[float, float]:
    """Wall and CPU seconds per frame to read and decode the frames with cv2.VideoCapture.

    ``luma``: with ``CAP_PROP_CONVERT_RGB`` off (the decoder's luma plane, no BGR).
    Timed from the second frame on: opening the file and decoding the first
    frame are a cost per run, not per frame (:func:`time_setup`).
    """
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if luma:
        cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
    ok, _ = cap.read()
    assert ok
    start, cpu = time.perf_counter(), time.process_time()
    n = 0
    while True:
        ok, _ = cap.read()
        if not ok:
            break
        n += 1
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    cap.release()
    assert n == N_FRAMES - 1, n
    return elapsed / n, cpu / n


def time_analyze(
    path: Path, *, prefetch: int, decode: str = "auto"
) -> tuple[float, float, dict[str, float]]:
    """Wall and CPU seconds per frame for pipetrack.analyze, and its recorded stage medians.

    Timed from the second result on, as :func:`time_decode`.
    """
    with pipetrack.analyze(path, prefetch=prefetch, decode=decode) as run:  # type: ignore[arg-type]
        frames = iter(run)
        next(frames)
        start, cpu = time.perf_counter(), time.process_time()
        n = sum(1 for _ in frames)
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    assert n == N_FRAMES - 1, n
    stats = run.summary.timings_ms
    medians = {k: v.median_ms or 0.0 for k, v in stats.items() if v.count}
    return elapsed / n, cpu / n, medians


def time_setup(path: Path) -> tuple[float, float]:
    """CPU milliseconds, once per run, until the first frame: bare decoding and the analysis.

    Opening the file and decoding its first frame, and for the analysis also
    the luma probe (the first frame decoded twice), the tracker and the
    controller (its fuzzy system compiled on the first decision).
    """
    cpu = time.process_time()
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    ok, _ = cap.read()
    decode_ms = (time.process_time() - cpu) * 1e3
    cap.release()
    assert ok
    cpu = time.process_time()
    with pipetrack.analyze(path, prefetch=0) as run:
        next(iter(run))
        analyze_ms = (time.process_time() - cpu) * 1e3
    return decode_ms, analyze_ms


#: The sizes measured: (width, height, frames). The first is issue 7's.
SIZES = ((1280, 720, 150), (1920, 1080, 60))
#: Issue 24's goal: perception + decision at most half of decoding's CPU, at 720p and 1080p.
HALF_DECODE = 0.5


def measure(width: int, height: int, n_frames: int) -> dict[str, float]:
    """Medians per frame (ms) of bare decoding and of the analysis, at one size."""
    global WIDTH, HEIGHT, N_FRAMES
    WIDTH, HEIGHT, N_FRAMES = width, height, n_frames
    with tempfile.TemporaryDirectory() as tmp:
        path = make_video(Path(tmp) / f"bench_{height}p.mp4")
        time_decode(path)  # warm-up: codec and file cache
        time_analyze(path, prefetch=0)
        decode_s, analyze_s, decode_cpu, analyze_cpu, stage_ms = [], [], [], [], []
        piped_s, luma_cpu, color_cpu, setup = [], [], [], []
        for _ in range(ROUNDS):
            wall, cpu = time_decode(path)
            decode_s.append(wall)
            decode_cpu.append(cpu)
            wall, cpu, medians = time_analyze(path, prefetch=0)
            analyze_s.append(wall)
            analyze_cpu.append(cpu)
            stage_ms.append(medians)
            piped_s.append(time_analyze(path, prefetch=2)[0])
            luma_cpu.append(time_decode(path, luma=True)[1])
            color_cpu.append(time_analyze(path, prefetch=0, decode="color")[1])
            setup.append(time_setup(path))
    med = statistics.median
    out = {
        "decode": med(decode_s) * 1e3,
        "analyze": med(analyze_s) * 1e3,
        "decode_cpu": med(decode_cpu) * 1e3,
        "analyze_cpu": med(analyze_cpu) * 1e3,
        "piped": med(piped_s) * 1e3,
        # paired per round, then the median: a drifting machine moves both of a pair
        "ratio_cpu": med((a - d) / d for a, d in zip(analyze_cpu, decode_cpu, strict=True)),
        "ratio": med((a - d) / d for a, d in zip(analyze_s, decode_s, strict=True)),
        "luma_cpu": med(luma_cpu) * 1e3,
        "color_cpu": med(color_cpu) * 1e3,
        "ratio_color_cpu": med((a - d) / d for a, d in zip(color_cpu, decode_cpu, strict=True)),
        "setup_decode_cpu": med(d for d, _ in setup),
        "setup_analyze_cpu": med(a for _, a in setup),
    }
    for key in stage_ms[0]:
        out[f"record_{key}"] = med(m[key] for m in stage_ms)
    return out


def report(width: int, height: int, n_frames: int, r: dict[str, float]) -> None:
    """Print one size's table."""
    print(f"analyze on {n_frames} frames of {width} x {height} mp4v, medians of {ROUNDS} rounds")
    print(f"{'measure (per frame)':<46}{'wall ms':>9}{'fps':>8}{'CPU ms':>9}")
    rows = [
        ("bare cv2.VideoCapture.read (decode)", r["decode"], r["decode_cpu"]),
        ("pipetrack.analyze, prefetch=0 (in turn)", r["analyze"], r["analyze_cpu"]),
        (
            "difference: perception + decision + loop",
            r["analyze"] - r["decode"],
            r["analyze_cpu"] - r["decode_cpu"],
        ),
    ]
    for name, wall_ms, cpu_ms in rows:
        fps = f"{1e3 / wall_ms:8.1f}" if name.startswith(("bare", "pipe")) else " " * 8
        print(f"{name:<46}{wall_ms:>9.3f}{fps}{cpu_ms:>9.3f}")
    print(
        f"{'pipetrack.analyze, prefetch=2 (default)':<46}{r['piped']:>9.3f}{1e3 / r['piped']:8.1f}"
    )
    blank = " " * 17  # no wall time or fps: these rows are judged on CPU
    print(f"{'bare read, CONVERT_RGB off (luma plane)':<46}{blank}{r['luma_cpu']:>9.3f}")
    print(f"{'pipetrack.analyze, prefetch=0, decode=color':<46}{blank}{r['color_cpu']:>9.3f}")
    for key in ("decode", "perception", "decision", "latency"):
        if f"record_{key}" in r:
            print(f"{'  analyze records, median ' + key:<46}{r[f'record_{key}']:>9.3f}")
    print(
        "once per run, until the first frame (CPU ms): bare decoding "
        f"{r['setup_decode_cpu']:.1f}, analyze {r['setup_analyze_cpu']:.1f} "
        "(not in the per-frame figures)"
    )
    print(f"ratio (analyze - decode) / decode, CPU  = {r['ratio_cpu']:.2f}")
    if "record_perception" in r and "record_decision" in r:
        stages = (r["record_perception"] + r["record_decision"]) / r["decode_cpu"]
        print(
            f"the stages alone (median perception + decision per frame, one thread) / decode "
            f"CPU = {stages:.2f} (not judged: the judged ratio also counts the loop, the "
            "records and the luma mapping)"
        )
    print(
        f"the same with decode='color' (BGR frames, as before luma decoding) = "
        f"{r['ratio_color_cpu']:.2f}"
    )
    print(
        f"ratio (analyze - decode) / decode, wall = {r['ratio']:.2f}  (wall time also "
        "measures the machine's other load)"
    )


def main() -> int:
    checks = []
    for width, height, n_frames in SIZES:
        r = measure(width, height, n_frames)
        report(width, height, n_frames, r)
        label = f"{height}p perception + decision / decoding, CPU"
        if height == 720:  # issue 7: cheaper than decoding
            checks.append(judge(f"{label} (issue 7)", r["ratio_cpu"], 1.0, 0.1))
        checks.append(judge(f"{label} (issue 24)", r["ratio_cpu"], HALF_DECODE, 0.1))
        print()
    for line, _ in checks:
        print(f"target {line}")
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
