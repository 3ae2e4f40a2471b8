"""Benchmark of the simulator: render + perceive + decide per image, missions per second.

Targets (issue 5, point 9):

* render + perceive + decide of one 640 x 480 image under 10 ms on one core.
  That budget was set on a faster machine; it is judged here as a ratio to
  the bare ``cv2.warpPerspective`` measured in the same run (issue 24): the
  recorded run behind it (docs/simulator.md) had the bare warp at 1.98 ms, so
  10 ms is 10 / 1.98 = 5.05 bare warps. A machine twice as slow doubles both
  and the verdict stands; the absolute time is printed beside it;
* missions per second on a 10 m pipe (reported; at 640 x 480 and at the
  160 x 120 size suites use).

Peers measured in the same run: the bare ``cv2.warpPerspective`` of the
seabed texture (the least any homography renderer must do) for the render,
and the paper's ~60 s per image (5 steps) for the whole decision.

Single thread (``cv2.setNumThreads(1)``, BLAS threads 1). The machine may
be shared, so every time is given as wall clock and as the thread's CPU
time; the targets are judged on the CPU time (one core's work).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics
import sys
import time
from collections.abc import Callable

import cv2
import numpy as np

from _targets import judge
from pipetrack.sim import World, builtin_scenario, render_frame, run_mission
from pipetrack.sim.camera import ground_homography
from pipetrack.steering import SteeringController
from pipetrack.vision import perceive

N_FRAMES = 60
TARGET_MS = 10.0
REFERENCE_WARP_MS = 1.98  # the bare warp in the run where TARGET_MS was met (docs/simulator.md)
TARGET_WARPS = round(TARGET_MS / REFERENCE_WARP_MS, 2)  # 5.05


def timed(fn: Callable[[], object], n: int) -> tuple[float, float]:
    """Median wall and CPU milliseconds of ``fn`` over ``n`` calls (after one warm-up)."""
    fn()
    wall, cpu = [], []
    for _ in range(n):
        w0, c0 = time.perf_counter(), time.thread_time()
        fn()
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall) * 1e3, statistics.median(cpu) * 1e3


def main() -> int:
    cv2.setNumThreads(1)
    sc = builtin_scenario("paper")
    world = World.from_scenario(sc)
    poses = [(0.75 + 0.1 * np.sin(i), 0.02 * i, 8.0 * np.cos(i)) for i in range(N_FRAMES)]
    frames = [render_frame(world, p, frame_index=i) for i, p in enumerate(poses)]
    ctrl = SteeringController()
    it = iter(range(10**9))

    def warp() -> object:
        x, y, h = poses[next(it) % N_FRAMES]
        hom = ground_homography(
            world.texture.world_to_texel(), x_m=x, y_m=y, heading_deg=h, camera=world.camera
        )
        return cv2.warpPerspective(
            world.texture.image,
            hom,
            (640, 480),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )

    def render() -> object:
        i = next(it) % N_FRAMES
        return render_frame(world, poses[i], frame_index=i)

    def perc() -> object:
        return perceive(frames[next(it) % N_FRAMES])

    perceptions = [perceive(f) for f in frames]

    def decide() -> object:
        return ctrl.decide(perceptions[next(it) % N_FRAMES])

    def whole() -> object:
        i = next(it) % N_FRAMES
        return ctrl.decide(perceive(render_frame(world, poses[i], frame_index=i)))

    rows = [
        ("bare cv2.warpPerspective of the seabed (peer)", *timed(warp, N_FRAMES)),
        ("render_frame", *timed(render, N_FRAMES)),
        ("vision.perceive", *timed(perc, N_FRAMES)),
        ("SteeringController.decide", *timed(decide, N_FRAMES)),
        ("render + perceive + decide", *timed(whole, N_FRAMES)),
    ]
    print(f"640 x 480, paper scenario, medians of {N_FRAMES} frames, one thread")
    print(f"{'stage (per image)':<48}{'wall ms':>9}{'CPU ms':>9}")
    for name, w, c in rows:
        print(f"{name:<48}{w:>9.3f}{c:>9.3f}")
    warp_cpu, render_cpu, whole_cpu = rows[0][2], rows[1][2], rows[4][2]
    print(f"ratio render / bare warp (CPU) = {render_cpu / warp_cpu:.2f}")
    print(f"ratio paper's 60 s per image / render + perceive + decide = {60_000 / whole_cpu:,.0f}")

    # missions per second on a 10 m pipe
    print("\nmissions on a straight 10 m pipe (44 steps, 9 images), paper.fis")
    print(f"{'image size':<14}{'world s':>9}{'mission s':>11}{'missions/s':>12}{'ms/step':>9}")
    long = builtin_scenario("straight").updated(
        {"envelope.length_m": 10.0, "pipeline.points_m": [[0.75, -0.5], [0.75, 10.5]]}
    )
    for w_px, h_px in ((640, 480), (160, 120)):
        sc10 = long.updated({"camera.width_px": w_px, "camera.height_px": h_px})
        builds, runs, n_steps = [], [], 0
        for _ in range(3):
            t0 = time.perf_counter()
            w10 = World.from_scenario(sc10)
            t1 = time.perf_counter()
            res = run_mission(sc10, world=w10)
            t2 = time.perf_counter()
            builds.append(t1 - t0)
            runs.append(t2 - t1)
            n_steps = len(res.steps)
        b, r = statistics.median(builds), statistics.median(runs)
        print(
            f"{f'{w_px} x {h_px}':<14}{b:>9.3f}{r:>11.3f}{1 / (b + r):>12.2f}"
            f"{1e3 * r / max(n_steps, 1):>9.3f}"
        )
    line, passed = judge(
        "render + perceive + decide per 640 x 480 image / bare warp (CPU)",
        whole_cpu / warp_cpu,
        TARGET_WARPS,
        0.15,
    )
    print(f"\ntarget {line}")
    print(
        f"  [info] {whole_cpu:.2f} ms CPU per image (wall {rows[4][1]:.2f} ms); issue 5's "
        f"{TARGET_MS:g} ms on the machine where the bare warp took {REFERENCE_WARP_MS} ms "
        f"is {TARGET_WARPS * warp_cpu:.2f} ms on this one"
    )
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
