"""Make the sample clip shipped as ``src/pipetrack/data/sample_clip.mp4``.

The clip is what a down-looking ROV camera would record while flying along
a pipeline, rendered by the simulator (``pipetrack.sim``): a pale 8 cm pipe
that bends gently on rippled sand with rocks and weed, in Jerlov III coastal
water, with a 0.25 m stretch buried under a sand mound. The vehicle moves
at 0.5 m/s (2 cm a frame at 25 fps), weaving +-0.10 m across the pipe and
yawing +-8 degrees, so the pipe slides and turns in the picture.

100 frames, 320 x 240, 25 fps (4 s), MPEG-4 part 2 (``mp4v``) at 400 kbit/s
in an ``.mp4``: about 200 kB. ``mp4v`` is the codec the OpenCV wheels both
write and read back (they have no H.264 encoder); an MJPG ``.avi`` of the
same frames is five times larger. Everything follows from ``--seed``
(default 18): the same seed gives the same frames (the encoder may place
the bytes differently from build to build; ``tests/analyze/
test_analyze_sample.py`` compares the decoded frames with freshly rendered
ones).

Run from the repository root, after a change to the renderer::

    .venv/bin/python benchmarks/make_sample_clip.py            # rewrites the shipped clip
    .venv/bin/python benchmarks/make_sample_clip.py --out /tmp/clip.mp4 --seed 7

It prints the file's size and what ``pipetrack.analyze`` finds in it.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack.sim import Pose, World, loads_scenario, render_frame
from pipetrack.sim.pipeline import point_at

HERE = Path(__file__).resolve().parent
SHIPPED = HERE.parent / "src" / "pipetrack" / "data" / "sample_clip.mp4"

SEED = 18
FPS = 25.0
N_FRAMES = 100
WIDTH_PX, HEIGHT_PX = 320, 240
BITRATE = 400_000  # bit/s: ~200 kB for the 4 s clip
SPEED_M_PER_FRAME = 0.02  # 0.5 m/s at 25 fps
START_S_M = 0.3  # arc length of the pipe under the vehicle at frame 0
WEAVE_M, WEAVE_FRAMES = 0.10, 70.0  # across the pipe: amplitude, period
YAW_DEG, YAW_FRAMES = 8.0, 45.0  # heading about the pipe's: amplitude, period
BURIED_M = (1.55, 1.80)  # arc length of the pipe under a sand mound

# Stated in full (not a built-in scenario), so a change to a built-in does not
# change the shipped clip; only the renderer's own defaults apply.
SCENARIO_TOML = f"""
name = "sample-clip"
description = "pipetrack's sample clip: a gently bending pipe, partly buried, Jerlov III"
seed = {{seed}}

[envelope]
width_m = 2.5
length_m = 4.5

[pipeline]
points_m = [[1.20, -0.5], [1.20, 0.6], [1.35, 1.6], [1.65, 2.6], [1.80, 4.6]]
shape = "smooth"
diameter_m = 0.08
appearance = "pale"
gaps_m = [[{BURIED_M[0]}, {BURIED_M[1]}]]
mound = true

[seabed]
rocks_per_m2 = 1.2
weeds_per_m2 = 0.6

[water]
jerlov = "III"

[camera]
width_px = {WIDTH_PX}
height_px = {HEIGHT_PX}

[vehicle]
start_m = [1.20, 0.0]
"""


def poses(world: World, n_frames: int = N_FRAMES) -> list[Pose]:
    """The vehicle's pose at each frame: along the pipe, weaving across it and yawing."""
    out = []
    for i in range(n_frames):
        xy, tangent = point_at(world.path, START_S_M + SPEED_M_PER_FRAME * i)
        right = np.array([tangent[1], -tangent[0]])  # heading 0 = +y, right = +x
        across = WEAVE_M * math.sin(2 * math.pi * i / WEAVE_FRAMES)
        x_m, y_m = xy + across * right
        heading = math.degrees(math.atan2(tangent[0], tangent[1]))
        heading += YAW_DEG * math.sin(2 * math.pi * i / YAW_FRAMES + 1.0)
        out.append(Pose(float(x_m), float(y_m), heading))
    return out


def frames(*, seed: int = SEED, n_frames: int = N_FRAMES) -> Iterator[npt.NDArray[np.uint8]]:
    """The clip's frames (BGR ``uint8``), rendered by the simulator."""
    world = World.from_scenario(loads_scenario(SCENARIO_TOML.format(seed=seed)))
    for i, pose in enumerate(poses(world, n_frames)):
        yield render_frame(world, pose, frame_index=i)


def write_clip(path: Path, *, seed: int = SEED) -> Path:
    """Render the clip and write it as mp4v at :data:`BITRATE` (atomically)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    params = [cv2.VIDEOWRITER_PROP_BITRATE, BITRATE]
    fourcc = cv2.VideoWriter.fourcc(*"mp4v")
    writer = cv2.VideoWriter(
        str(partial), cv2.CAP_FFMPEG, fourcc, FPS, (WIDTH_PX, HEIGHT_PX), params
    )
    if not writer.isOpened():
        raise SystemExit(f"{partial}: OpenCV cannot write mp4v video here")
    for image in frames(seed=seed):
        writer.write(image)
    writer.release()
    os.replace(partial, path)
    return path


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=SHIPPED, help="default: the shipped clip")
    parser.add_argument("--seed", type=int, default=SEED, help=f"default {SEED}")
    args = parser.parse_args(argv)
    path = write_clip(args.out, seed=args.seed)
    import pipetrack

    run = pipetrack.analyze(path)
    statuses = [result.status for result in run]
    found = statuses.count("found") + statuses.count("low_confidence")
    print(f"wrote {path}: {path.stat().st_size / 1e3:.0f} kB, {len(statuses)} frames")
    print(f"pipetrack.analyze: pipe found in {found} of {len(statuses)} frames")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
