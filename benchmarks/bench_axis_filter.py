"""The axis filter on simulator videos: axis error raw against filtered (issue 19).

Development data only: the built-in scenarios ``straight``, ``bend``,
``s-curve``, ``dim``, ``turbid`` and ``gap`` (not ``holdout``). For each a
vehicle flies along the pipe at ``STEP_M`` per frame, swaying across it and
yawing (sines, so the pipe moves in the picture as under a steering loop),
and the simulator renders the frames (``pipetrack.sim.render_frame``). The
true axis is the pipe's centreline projected into the picture
(``pipetrack.sim.camera``), read as ``(u_near, u_far)`` at the reference rows
(``pipetrack.vision.axis_filter.REFERENCE_ROWS_FRAC``).

Every sequence is perceived once (``Tracker(axis_filter=None)``); the filter
is then run on the measured axes for each candidate (model, q, r), so the
grid costs no extra perception. Reported per candidate: the RMS error of the
axis in picture widths over the frames where the truth is in the picture,
raw (the measurement; a lost frame counts as the last measured axis) and
filtered (the filter's axis; a frame where it gave up counts as the
measurement); a "gap" variant blanks frames 40-43 of each sequence (the
perception is replaced by "lost") to compare the models through gaps. The
defaults of ``AxisFilterOptions`` were read off this table
(docs/vision.md, *Tracking over frames*).

Run: ``.venv/bin/python benchmarks/bench_axis_filter.py [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from pipetrack.sim import World, builtin_scenario, render_frame
from pipetrack.sim.camera import project, world_to_camera
from pipetrack.sim.pipeline import point_at
from pipetrack.vision import Tracker
from pipetrack.vision.axis_filter import (
    REFERENCE_ROWS_FRAC,
    AxisFilter,
    AxisFilterOptions,
)
from pipetrack.vision.tracker import axis_of_end_points

SCENARIOS = ("straight", "bend", "s-curve", "dim", "turbid", "gap")
STEP_M = 0.04  # along the pipe per frame (a 0.4 m/s survey at 10 frames/s)
SWAY_M, SWAY_PERIOD = 0.12, 60  # lateral sway amplitude and period (frames)
YAW_DEG, YAW_PERIOD = 8.0, 45
GAP = range(40, 44)


def true_axis(world: World, x_m: float, y_m: float, heading_deg: float) -> tuple[float, float]:
    """``(u_near, u_far)`` of the projected centreline, NaN where it misses a row."""
    cam = world.camera
    path = world.path
    s = np.linspace(0.0, path.length_m, max(200, int(path.length_m / 0.005)))
    xy, _ = point_at(path, s)
    z = np.full(len(s), path.diameter_m / 2)
    pts = world_to_camera(
        np.column_stack([xy, z]), x_m=x_m, y_m=y_m, heading_deg=heading_deg, camera=cam
    )
    ahead = pts[:, 2] > 0.05
    uv = project(pts[ahead], cam)
    out = []
    for frac in REFERENCE_ROWS_FRAC:
        row = frac * cam.height_px - 0.5
        v = uv[:, 1]
        hit = np.flatnonzero((v[:-1] - row) * (v[1:] - row) <= 0)
        if hit.size == 0:
            out.append(math.nan)
            continue
        k = hit[np.argmax(v[hit])]  # the nearest crossing (lowest in the picture)
        t = (row - v[k]) / (v[k + 1] - v[k]) if v[k + 1] != v[k] else 0.0
        col = uv[k, 0] + t * (uv[k + 1, 0] - uv[k, 0])
        out.append((col + 0.5) / cam.width_px)
    return out[0], out[1]


def sequence(name: str, n_frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Truth (n, 2), measurement (n, 2, NaN when lost) and usable (n,) of one video."""
    scenario = builtin_scenario(name)
    world = World.from_scenario(scenario)
    path = world.path
    tracker = Tracker(axis_filter=None)
    truth, meas, usable = [], [], []
    for k in range(n_frames):
        s = min(0.3 + k * STEP_M, path.length_m - 0.5)
        (xy,), (tangent,) = point_at(path, np.array([s]))
        tangent = tangent / np.linalg.norm(tangent)
        normal = np.array([tangent[1], -tangent[0]])
        sway = SWAY_M * math.sin(2 * math.pi * k / SWAY_PERIOD)
        x_m, y_m = xy + sway * normal
        heading = math.degrees(math.atan2(tangent[0], tangent[1]))
        heading += YAW_DEG * math.sin(2 * math.pi * k / YAW_PERIOD)
        image = render_frame(world, (float(x_m), float(y_m), heading), frame_index=k)
        truth.append(true_axis(world, float(x_m), float(y_m), heading))
        p = tracker.update(image)
        z = None
        if p.status != "lost" and p.end_points is not None:
            z = axis_of_end_points(p.end_points, p.picture)
        meas.append((math.nan, math.nan) if z is None else z)
        usable.append(p.status == "found")
    return np.array(truth), np.array(meas), np.array(usable)


def run_filter(
    meas: np.ndarray, usable: np.ndarray, options: AxisFilterOptions, *, gap: bool
) -> tuple[np.ndarray, np.ndarray, int]:
    """Raw (last measurement held) and filtered axes, (n, 2) each, and frames refused."""
    f = AxisFilter(options)
    raw = np.full_like(meas, np.nan)
    out = np.full_like(meas, np.nan)
    held = np.array([np.nan, np.nan])
    refused = 0
    for k, (z, ok) in enumerate(zip(meas, usable, strict=True)):
        z_k = None if (gap and k in GAP) or not np.all(np.isfinite(z)) else z
        if z_k is not None:
            held = z_k
        raw[k] = held
        step = f.step(z_k, usable=bool(ok))
        refused += step.mode == "refused"
        out[k] = held if step.axis is None else step.axis
    return raw, out, refused


def rms(err: np.ndarray) -> float:
    """RMS over the finite entries."""
    e = err[np.isfinite(err)]
    return float(np.sqrt(np.mean(e**2))) if e.size else math.nan


CANDIDATES = (
    AxisFilterOptions(),  # the default: constant velocity, q = 0.01, r = 0.02
    AxisFilterOptions(measurement_sigma_frac=0.01),
    AxisFilterOptions(process_sigma_frac=0.005),
    AxisFilterOptions(process_sigma_frac=0.015, measurement_sigma_frac=0.015),
    AxisFilterOptions(model="random-walk", process_sigma_frac=0.02, measurement_sigma_frac=0.01),
    AxisFilterOptions(model="random-walk", process_sigma_frac=0.03, measurement_sigma_frac=0.015),
)


#: Pooled over these (``dim``: 95 of 120 frames low-confidence, so the filter
#: never starts, and 24 measured stretches too short to give an axis; its raw
#: error is that of those few frames).
POOLED = ("straight", "bend", "s-curve", "turbid", "gap")


def _label(o: AxisFilterOptions) -> str:
    return f"{o.model} q={o.process_sigma_frac:g} r={o.measurement_sigma_frac:g}"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="60 frames per scenario")
    args = parser.parse_args(argv)
    n_frames = 60 if args.quick else 120
    t0 = time.perf_counter()
    data = {name: sequence(name, n_frames) for name in SCENARIOS}
    print(f"rendered and perceived {len(SCENARIOS)} x {n_frames} frames in "
          f"{time.perf_counter() - t0:.0f} s")  # fmt: skip
    truth_all = np.concatenate([t for t, _, _ in data.values()])
    steps = np.diff(truth_all, axis=0)
    print(f"true axis: per-frame step std {np.nanstd(steps):.4f} picture widths")
    for name, (truth, meas, usable) in data.items():
        missing = int(np.sum(~np.all(np.isfinite(meas), axis=1)))
        err = meas - truth
        low = int(np.sum(~usable & np.all(np.isfinite(meas), axis=1)))
        print(
            f"  {name:9s} measurement error std {np.nanstd(err):.4f}  not measured "
            f"{missing:3d}  low_confidence {low:3d}"
        )
    variants = {"as perceived": False, "4-frame gap": True}
    print("\nRMS axis error, picture widths: raw -> filtered (frames refused)")
    for label, gap in variants.items():
        print(f"\n{label}")
        for options in CANDIDATES:
            cells, raw_e, out_e = [], [], []
            for name, (truth, meas, usable) in data.items():
                raw, out, refused = run_filter(meas, usable, options, gap=gap)
                cells.append(f"{rms(raw - truth):.4f}->{rms(out - truth):.4f} ({refused})")
                if name in POOLED:
                    raw_e.append(raw - truth)
                    out_e.append(out - truth)
            pooled = f"{rms(np.concatenate(raw_e)):.4f}->{rms(np.concatenate(out_e)):.4f}"
            print(f"  {_label(options):38s} {pooled}  " + "  ".join(cells))
    print("\nnoisy perception: measurement + N(0, 0.03^2), 1 frame in 20 jumps by 0.3")
    for options in CANDIDATES:
        rng = np.random.default_rng(19)
        cells, raw_e, out_e = [], [], []
        for name, (truth, meas, usable) in data.items():
            noisy = meas + rng.normal(0.0, 0.03, meas.shape)
            noisy[rng.random(len(meas)) < 0.05] += 0.3
            raw, out, refused = run_filter(noisy, usable, options, gap=False)
            cells.append(f"{rms(raw - truth):.4f}->{rms(out - truth):.4f} ({refused})")
            if name in POOLED:
                raw_e.append(raw - truth)
                out_e.append(out - truth)
        pooled = f"{rms(np.concatenate(raw_e)):.4f}->{rms(np.concatenate(out_e)):.4f}"
        print(f"  {_label(options):38s} {pooled}  " + "  ".join(cells))
    print("  (columns: pooled over " + ", ".join(POOLED) + "; then " + ", ".join(SCENARIOS) + ")")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
