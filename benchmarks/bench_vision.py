"""Benchmark of pipetrack.vision: speed against bare OpenCV, and segmentation quality.

Speed (issue 4, point 7), one core (``cv2.setNumThreads(1)``), the same frames
for both sides, measured interleaved in the same run, in CPU time of the
calling thread (``time.thread_time``: on a shared machine, wall time also
counts the other processes' turns; the stage table uses ``perceive``'s own
wall-clock ``timings_ms``):

* ``perceive()`` on 640 x 480 colour frames: target median <= 1.5 ms, and
  <= 2 x the bare ``cvtColor + inRange + connectedComponentsWithStats``
  (the default ``max_width_px=480`` works on them at 320 x 240; also shown:
  ``max_width_px=640``, the full resolution);
* ``perceive()`` on 1920 x 1080 colour frames (shrunk internally): target
  median <= 6 ms (also shown: the same plus building the full-size mask,
  which ``Perception.mask`` does lazily on first access).

The 1.5 ms and 6 ms were set on a faster machine; they are judged as ratios
to the bare full-size chain measured in the same run (issue 24): in the run
that met them (issue 4's closing note, docs/vision.md) the chain took
2.32 ms at 640 x 480 and 15.7 ms at 1920 x 1080, so the budgets are 0.65 and
0.38 bare chains; the absolute medians are printed beside them. The
companion computer's 3 ms (below) is an absolute goal and judged as one.

Honest baselines beside the bare chain above (issue 24): the same chain at
``perceive``'s working size (shrunk by area averaging to at most 480 columns,
as ``perceive`` does) and with the fastest labelling of this OpenCV build
(``connectedComponentsWithStatsWithAlgorithm`` with ``CCL_BBDT`` or
``CCL_SPAGHETTI``, whichever is faster here; the default algorithm of
``connectedComponentsWithStats`` is much slower on large masks).

A companion computer's budget (issue 24, point 5): perception + decision
(``SteeringController.decide``) at most 3 ms per 640 x 480 frame on one core
for the default method (a Raspberry Pi 4 is about 5 x slower than this
machine), the learned method's cost beside it; a per-stage table at 640 x 480
and 1920 x 1080 with each stage's scaling exponent ``log(t_1080 / t_480) /
log(pixels_1080 / pixels_480)`` (0: independent of the frame size, 1:
proportional to it).

Issue 19's speed goals: the learned method (``method="learned"``: the
network through ``cv2.dnn`` and the band it is straightened into) at most
10 ms per 640 x 480 frame on one core, and ``method="auto"`` at most 2 x the
threshold method on the speed scenes where the threshold method is
``"found"`` (paired per frame, the median of the ratios).

Every target has a stated margin for the noise of a shared machine: a value
within the limit passes, one beyond the limit but within the margin is
reported as ``NEAR`` and passes, one beyond the margin fails (exit 1).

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
import math
import statistics
import sys
import time
from collections.abc import Callable

import cv2
import numpy as np

from _targets import judge
from pipetrack.steering import SteeringController
from pipetrack.vision import AUTO_METHODS, SCENE_PRESETS, perceive, render_scene
from pipetrack.vision.image import downscale_gray

SPEED_SCENES = ("staged", "haze", "weedy", "vignette", "snow_fish", "letterbox")
BARE_BAND = (150, 255)  # a fixed band as a user of the paper's method would set
WORK_WIDTH_PX = 480  # perceive's default max_width_px
# issue 4's absolute budgets and the bare full-size chain in the run that met them
BUDGET_MS = {"640": 1.5, "1080": 6.0}
REFERENCE_BARE_MS = {"640": 2.32, "1080": 15.7}


def _bare(image: np.ndarray) -> int:
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    mask = cv2.inRange(gray, BARE_BAND[0] + 1, BARE_BAND[1])
    n, _, _, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    return int(n)


def _bare_at_work_size(algorithm: int | None) -> Callable[[np.ndarray], int]:
    """The bare chain on ``perceive``'s working image, labelled with ``algorithm``."""

    def chain(image: np.ndarray) -> int:
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        work, _ = downscale_gray(gray, max_width_px=WORK_WIDTH_PX)
        mask = cv2.inRange(work, BARE_BAND[0] + 1, BARE_BAND[1])
        if algorithm is None:
            n, _, _, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        else:
            n, _, _, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
                mask, 8, cv2.CV_32S, algorithm
            )
        return int(n)

    return chain


LABELLINGS = {"BBDT": cv2.CCL_BBDT, "SPAGHETTI": cv2.CCL_SPAGHETTI}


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


#: The clock of every timing here: this thread's CPU time, so that a busy shared
#: machine's other processes (preemption) do not count; one OpenCV thread makes it
#: the whole cost of a call.
_clock = time.thread_time


def _time_ms(fn: object, image: np.ndarray) -> float:
    start = _clock()
    fn(image)  # type: ignore[operator]
    return (_clock() - start) * 1e3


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
    controller = SteeringController()
    bares: dict[str, Callable[[np.ndarray], int]] = {
        "bare": _bare,
        "work": _bare_at_work_size(None),
        **{f"work_{name}": _bare_at_work_size(algo) for name, algo in LABELLINGS.items()},
    }
    for image in small + big:  # warm-up: caches, first-call costs
        controller.decide(perceive(image))
        for chain in bares.values():
            chain(image)
    perceive(small[0], method="learned")
    times: dict[str, list[float]] = {}

    def add(key: str, ms: float) -> None:
        times.setdefault(key, []).append(ms)

    for _ in range(repeats):
        for size, frames in (("640", small), ("1080", big)):
            for image in frames:
                start = _clock()
                p = perceive(image)
                mid = _clock()
                controller.decide(p)
                add(f"perceive_{size}", (mid - start) * 1e3)
                add(f"decision_{size}", (_clock() - mid) * 1e3)
                for stage, ms in p.timings_ms.items():
                    add(f"stage{size}_{stage}", ms)
                for name, chain in bares.items():
                    add(f"{name}_{size}", _time_ms(chain, image))
                if size == "640":
                    add(
                        "perceive_640_work640",
                        _time_ms(lambda im: perceive(im, max_width_px=640), image),
                    )
                else:
                    add("perceive_1080_mask", _time_ms(lambda im: perceive(im).mask, image))
    for _ in range(max(2, repeats // 10)):
        for image in small:
            start = _clock()
            p = perceive(image, method="learned")
            mid = _clock()
            controller.decide(p)
            add("learned_640", (mid - start) * 1e3)
            add("learned_decision_640", (_clock() - mid) * 1e3)
            if perceive(image).status == "found":  # issue 19: auto where the threshold is sure
                add("auto_found_640", _time_ms(lambda im: perceive(im, method="auto"), image))
                add("threshold_found_640", _time_ms(perceive, image))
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
    out = {k: med(v) for k, v in times.items()}
    for size in ("640", "1080"):
        out[f"work_fastest_{size}"] = min(out[f"work_{name}_{size}"] for name in LABELLINGS)
        out[f"both_{size}"] = med(
            a + b
            for a, b in zip(times[f"perceive_{size}"], times[f"decision_{size}"], strict=True)
        )
    pairs = zip(times["auto_found_640"], times["threshold_found_640"], strict=True)
    out["auto_over_threshold"] = med(a / t for a, t in pairs)
    out["learned_both_640"] = med(
        a + b for a, b in zip(times["learned_640"], times["learned_decision_640"], strict=True)
    )
    return out | {
        "far_640": far,
        "far_640_off": far_off,
        "lost_640": lost,
        "lost_640_once": lost_once,
    }


def stage_table(s: dict[str, float]) -> list[str]:
    """Per-stage medians at 640x480 and 1920x1080, with each stage's scaling exponent."""
    pixels = math.log((1920 * 1080) / (640 * 480))
    rows = [f"  {'stage (ms, medians)':22s} {'640x480':>9s} {'1920x1080':>10s} {'exponent':>9s}"]
    # perceive's own stage timings (wall clock; short, so rarely preempted), its total in CPU time
    stages = [
        k[len("stage640_") :] for k in s if k.startswith("stage640_") and k != "stage640_total"
    ]
    entries = [(name, s[f"stage640_{name}"], s[f"stage1080_{name}"]) for name in stages]
    entries.append(("perceive (CPU time)", s["perceive_640"], s["perceive_1080"]))
    entries.append(("decision", s["decision_640"], s["decision_1080"]))
    entries.append(("perception + decision", s["both_640"], s["both_1080"]))
    for name, small, big in entries:
        exponent = (
            f"{math.log(big / small) / pixels:9.2f}" if small > 1e-3 and big > 1e-3 else " " * 9
        )
        rows.append(f"  {name:22s} {small:9.3f} {big:10.3f} {exponent}")
    return rows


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
    budget = {k: BUDGET_MS[k] / REFERENCE_BARE_MS[k] for k in BUDGET_MS}
    checks = [
        judge(
            f"perceive 640x480 / bare chain ({BUDGET_MS['640']} ms then)",
            ratio_640,
            round(budget["640"], 2),
            0.2,
        ),
        judge("perceive / bare OpenCV chain (640x480)", ratio_640, 2.0, 0.15),
        judge(
            f"perceive 1920x1080 / bare chain ({BUDGET_MS['1080']} ms then)",
            s["perceive_1080"] / s["bare_1080"],
            round(budget["1080"], 2),
            0.2,
        ),
        judge("perception + decision 640x480, one core (ms)", s["both_640"], 3.0, 0.15),
        judge("learned method, 640x480, one core (ms; issue 19)", s["learned_640"], 10, 0.15),
        judge(
            "method='auto' / threshold where it is found (issue 19)",
            s["auto_over_threshold"],
            2.0,
            0.15,
        ),
    ]
    budget_lines = [
        f"  [info] perceive {s[f'perceive_{k}']:.3f} ms at {label}; issue 4's {BUDGET_MS[k]:g} ms "
        f"is {budget[k] * s[f'bare_{k}']:.2f} ms on this machine (bare chain "
        f"{s[f'bare_{k}']:.2f} ms, {REFERENCE_BARE_MS[k]:g} ms then)"
        for k, label in (("640", "640x480"), ("1080", "1920x1080"))
    ]
    print("speed, one thread, medians over the same frames (ms)")
    print(f"  {'':40s} {'640x480':>9s} {'1920x1080':>10s}")
    print(f"  {'perceive()':40s} {s['perceive_640']:9.3f} {s['perceive_1080']:10.3f}")
    print(f"  {'perceive() + full-size .mask':40s} {'':9s} {s['perceive_1080_mask']:10.3f}")
    print(f"  {'perceive(max_width_px=640), no shrink':40s} {s['perceive_640_work640']:9.3f}")
    baselines = [
        ("bare", "bare chain, full size, CCwithStats"),
        ("work", "bare chain, working size, CCwithStats"),
        *((f"work_{n}", f"bare chain, working size, CCL_{n}") for n in LABELLINGS),
    ]
    for key, label in baselines:
        small, big = s[f"{key}_640"], s[f"{key}_1080"]
        print(
            f"  {label:40s} {small:9.3f} {big:10.3f}   perceive / it: "
            f"{s['perceive_640'] / small:.2f} / {s['perceive_1080'] / big:.2f}"
        )
    print(
        f"  {'ratio perceive / fastest bare chain':40s} "
        f"{s['perceive_640'] / s['work_fastest_640']:9.2f} "
        f"{s['perceive_1080'] / s['work_fastest_1080']:10.2f}   (same working size)"
    )
    print(
        f"  {'lost frame (bare seabed), retry':40s} {s['lost_640']:9.3f}   "
        f"(without the other polarity {s['lost_640_once']:.3f}, "
        f"ratio {s['lost_640'] / s['lost_640_once']:.2f})"
    )
    print(
        f"  {'far end inside, growth tried':40s} {s['far_640']:9.3f}   "
        f"(without far_hysteresis {s['far_640_off']:.3f}, "
        f"ratio {s['far_640'] / s['far_640_off']:.2f})"
    )
    print("\ncompanion computer: one core, per stage (a Raspberry Pi 4: about 5 x these)")
    for row in stage_table(s):
        print(row)
    print(
        f"  default method: perception + decision {s['both_640']:.3f} ms at 640x480 "
        f"(budget 3 ms); learned method (method='learned', cv2.dnn): "
        f"{s['learned_both_640']:.3f} ms ({s['learned_both_640'] / s['both_640']:.1f} x)"
    )
    for line, _ in checks:
        print(f"  {line}")
    for line in budget_lines:
        print(line)
    targets = [ok for _, ok in checks]

    q = quality(3 if args.quick else 6)
    names = [*SCENE_PRESETS, "all"]
    print("\nquality: IoU of the kept mask with the drawn pipe, mean / worst")
    print("  " + f"{'method':9s}" + "".join(f" {n[:9]:>11s}" for n in names))
    for method in AUTO_METHODS:
        cells = "".join(f" {q[(method, n)][0]:5.2f}/{q[(method, n)][1]:4.2f}" for n in names)
        print(f"  {method:9s}{cells}")
    return 1 if (not all(targets) and not args.lenient) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
