"""Benchmark of pipetrack.vision: speed against bare OpenCV, and segmentation quality.

Speed (issue 4, point 7), one core (``cv2.setNumThreads(1)``), the same frames
for both sides, measured interleaved in the same run:

* ``perceive()`` on 640 x 480 colour frames: target median <= 1.5 ms, and
  <= 2 x the bare ``cvtColor + inRange + connectedComponentsWithStats``
  (the default ``max_width_px=480`` works on them at 320 x 240; also shown:
  ``max_width_px=640``, the full resolution);
* ``perceive()`` on 1920 x 1080 colour frames (shrunk internally): target
  median <= 6 ms (also shown: the same plus building the full-size mask,
  which ``Perception.mask`` does lazily on first access).

Also shown, without a target: a lost frame (the speed scenes with the pipe
painted as seabed), which is perceived a second time with the other polarity
(``retry_min_contrast``), against the same call without that retry; and a
frame whose pipe ends inside the picture (the speed scenes with the far end
at 30 % of the height), where the kept region tries to grow beyond its far
end (``far_hysteresis``), against the same call without the growth.

Quality: the mean and worst IoU of the kept mask against the drawn pipe, per
scene family (``pipetrack.vision.SCENE_PRESETS``, 6 random variants each),
for every automatic method; the numbers behind docs/vision.md.

Run: ``.venv/bin/python benchmarks/bench_vision.py [--quick] [--lenient]``;
like every bench script it exits 1 when a target fails (``--lenient``:
always 0).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from collections.abc import Callable

import cv2
import numpy as np

from pipetrack.vision import AUTO_METHODS, SCENE_PRESETS, perceive, render_scene

SPEED_SCENES = ("staged", "haze", "weedy", "vignette", "snow_fish", "letterbox")
BARE_BAND = (150, 255)  # a fixed band as a user of the paper's method would set


def _bare(image: np.ndarray) -> int:
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    mask = cv2.inRange(gray, BARE_BAND[0] + 1, BARE_BAND[1])
    n, _, _, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    return int(n)


def _frames(shape: tuple[int, int]) -> list[np.ndarray]:
    scale = shape[1] / 640
    out = []
    for name in SPEED_SCENES:
        spec = SCENE_PRESETS[name]
        spec = dataclasses.replace(
            spec,
            shape=shape,
            width_near_px=spec.width_near_px * scale,
            width_far_px=spec.width_far_px * scale,
            letterbox_px=round(spec.letterbox_px * scale),
            blur_px=spec.blur_px * scale,
        )
        out.append(render_scene(spec).image)
    return out


def _bare_seabed_frames(shape: tuple[int, int]) -> list[np.ndarray]:
    """The speed scenes with the pipe painted as seabed: frames perceive() loses."""
    out = []
    for name in SPEED_SCENES[:-1]:  # the letterbox preset keeps a bar-edge speck
        spec = dataclasses.replace(
            SCENE_PRESETS[name],
            shape=shape,
            pipe_bgr=SCENE_PRESETS[name].seabed_bgr,
            weed_frac=0.0,
        )
        out.append(render_scene(spec).image)
    return out


def _far_end_frames(shape: tuple[int, int]) -> list[np.ndarray]:
    """The speed scenes with the pipe ending at 30 % of the height: the far growth runs."""
    return [
        render_scene(dataclasses.replace(SCENE_PRESETS[name], shape=shape, far_row_frac=0.3)).image
        for name in SPEED_SCENES
    ]


def _time_ms(fn: object, image: np.ndarray) -> float:
    start = time.perf_counter()
    fn(image)  # type: ignore[operator]
    return (time.perf_counter() - start) * 1e3


def _paired_medians(
    frames: list[np.ndarray], rounds: int, other: Callable[[np.ndarray], object]
) -> tuple[float, float]:
    """Median ms of ``perceive`` and of ``other`` on ``frames``, interleaved."""
    t_default: list[float] = []
    t_other: list[float] = []
    for _ in range(rounds):
        for image in frames:
            t_default.append(_time_ms(perceive, image))
            t_other.append(_time_ms(other, image))
    return statistics.median(t_default), statistics.median(t_other)


def speed(repeats: int) -> dict[str, float]:
    cv2.setNumThreads(1)
    small, big = _frames((480, 640)), _frames((1080, 1920))
    for image in small + big:  # warm-up: caches, first-call costs
        perceive(image)
        _bare(image)
    t_small: list[float] = []
    t_half: list[float] = []
    stages: dict[str, list[float]] = {}
    t_bare: list[float] = []
    t_big: list[float] = []
    t_big_mask: list[float] = []
    t_bare_big: list[float] = []
    for _ in range(repeats):
        for image in small:
            t_small.append(_time_ms(perceive, image))
            t_bare.append(_time_ms(_bare, image))
            t_half.append(_time_ms(lambda im: perceive(im, max_width_px=640), image))
            for stage, ms in perceive(image).timings_ms.items():
                stages.setdefault(stage, []).append(ms)
        for image in big:
            t_big.append(_time_ms(perceive, image))
            t_big_mask.append(_time_ms(lambda im: perceive(im).mask, image))
            t_bare_big.append(_time_ms(_bare, image))
    rounds = max(repeats // 2, 1)
    lost, lost_once = _paired_medians(
        _bare_seabed_frames((480, 640)),
        rounds,
        lambda im: perceive(im, retry_min_contrast=None),
    )
    far, far_off = _paired_medians(
        _far_end_frames((480, 640)), rounds, lambda im: perceive(im, far_hysteresis=None)
    )
    med = statistics.median
    out = {f"stage_{k}": med(v) for k, v in stages.items()}
    return out | {
        "far_640": far,
        "far_640_off": far_off,
        "lost_640": lost,
        "lost_640_once": lost_once,
        "perceive_640_work640": med(t_half),
        "perceive_640": med(t_small),
        "bare_640": med(t_bare),
        "perceive_1080": med(t_big),
        "perceive_1080_mask": med(t_big_mask),
        "bare_1080": med(t_bare_big),
    }


def quality(variants: int) -> dict[tuple[str, str], tuple[float, float]]:
    rng = np.random.default_rng(5)
    scenes = []
    for name, spec in SCENE_PRESETS.items():
        for _ in range(variants):
            varied = dataclasses.replace(
                spec,
                angle_deg=float(rng.uniform(-30, 30)),
                offset_frac=float(rng.uniform(-0.4, 0.4)),
                width_near_px=float(rng.uniform(60, 140)),
                width_far_px=float(rng.uniform(20, 50)),
                seed=int(rng.integers(1 << 30)),
            )
            scenes.append((name, render_scene(varied)))
    out: dict[tuple[str, str], tuple[float, float]] = {}
    for method in AUTO_METHODS:
        per: dict[str, list[float]] = {}
        for name, scene in scenes:
            mask = perceive(scene.image, auto_method=method).mask
            union = np.logical_or(mask, scene.truth_mask).sum()
            per.setdefault(name, []).append(
                float(np.logical_and(mask, scene.truth_mask).sum() / max(union, 1))
            )
        for name, values in per.items():
            out[(method, name)] = (float(np.mean(values)), float(np.min(values)))
        every = [v for values in per.values() for v in values]
        out[(method, "all")] = (float(np.mean(every)), float(np.min(every)))
    return out


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and variants")
    parser.add_argument("--lenient", action="store_true", help="exit 0 even if a target fails")
    args = parser.parse_args(argv)

    s = speed(20 if args.quick else 60)
    ratio_640 = s["perceive_640"] / s["bare_640"]
    targets = [
        ("perceive 640x480 median <= 1.5 ms", s["perceive_640"] <= 1.5),
        ("perceive / bare OpenCV (640x480) <= 2", ratio_640 <= 2.0),
        ("perceive 1920x1080 median <= 6 ms", s["perceive_1080"] <= 6.0),
    ]
    print("speed, one thread, medians over the same frames (ms)")
    print(f"  {'':34s} {'640x480':>9s} {'1920x1080':>10s}")
    print(f"  {'perceive()':34s} {s['perceive_640']:9.3f} {s['perceive_1080']:10.3f}")
    print(f"  {'perceive() + full-size .mask':34s} {'':9s} {s['perceive_1080_mask']:10.3f}")
    print(f"  {'perceive(max_width_px=640), no shrink':34s} {s['perceive_640_work640']:9.3f}")
    print(
        f"  {'bare cvtColor+inRange+CCwithStats':34s} {s['bare_640']:9.3f} {s['bare_1080']:10.3f}"
    )
    print(
        f"  {'ratio perceive / bare':34s} {ratio_640:9.2f} "
        f"{s['perceive_1080'] / s['bare_1080']:10.2f}"
    )
    print(
        f"  {'lost frame (bare seabed), retry':34s} {s['lost_640']:9.3f}   "
        f"(without the other polarity {s['lost_640_once']:.3f}, "
        f"ratio {s['lost_640'] / s['lost_640_once']:.2f})"
    )
    print(
        f"  {'far end inside, growth tried':34s} {s['far_640']:9.3f}   "
        f"(without far_hysteresis {s['far_640_off']:.3f}, "
        f"ratio {s['far_640'] / s['far_640_off']:.2f})"
    )
    for label, ok in targets:
        print(f"  [{'PASS' if ok else 'FAIL'}] {label}")
    stage_line = ", ".join(
        f"{k[6:]} {v:.3f}" for k, v in s.items() if k.startswith("stage_") and k != "stage_total"
    )
    print(f"  perceive() stages at 640x480 (ms, medians): {stage_line}")

    q = quality(3 if args.quick else 6)
    names = [*SCENE_PRESETS, "all"]
    print("\nquality: IoU of the kept mask with the drawn pipe, mean / worst")
    print("  " + f"{'method':9s}" + "".join(f" {n[:9]:>11s}" for n in names))
    for method in AUTO_METHODS:
        cells = "".join(f" {q[(method, n)][0]:5.2f}/{q[(method, n)][1]:4.2f}" for n in names)
        print(f"  {method:9s}{cells}")
    failed = [label for label, ok in targets if not ok]
    return 1 if (failed and not args.lenient) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
