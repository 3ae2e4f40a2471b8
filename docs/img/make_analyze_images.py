"""Make the pictures of docs/analyze.md: an example ``pipetrack analyze`` run.

Renders a 10 s "survey" clip (640 x 480, 25 fps) with pipetrack.vision's
synthetic scenes: a pipe that sways left and right in hazy, vignetted
water, buried (invisible) for 1.2 s in the middle, with fish passing. Runs
``pipetrack analyze`` on it exactly as a user would (JSON Lines, summary,
annotated video) and saves three annotated frames (tracking, lost and
searching, tracking again) side by side, plus one frame at full size.

Run from the repository root: ``.venv/bin/python docs/img/make_analyze_images.py``.
It prints the first record and the summary that docs/analyze.md quotes.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

from pipetrack.vision.scenes import SceneSpec, render_scene

HERE = Path(__file__).resolve().parent
FPS = 25.0
N_FRAMES = 250
BURIED = range(120, 150)  # frames where the pipe is under the sand
PICKS = (60, 135, 175)  # tracking, lost (searching), found again


def frame(i: int) -> np.ndarray:
    """Frame i of the clip: the pipe's offset and angle sway slowly."""
    t = i / FPS
    buried = i in BURIED
    spec = SceneSpec(
        shape=(480, 640),
        angle_deg=18.0 * math.sin(2 * math.pi * t / 7.0),
        offset_frac=0.35 * math.sin(2 * math.pi * t / 5.0 + 0.6),
        pipe_bgr=(95, 112, 102) if buried else (190, 192, 180),
        seabed_bgr=(90, 110, 100),
        light="vignette",
        light_strength=0.45,
        haze=0.3,
        fish=2 if i % 50 < 20 else 0,
        noise_sigma=4.0,
        text="ROV-1 DIVE 7",
        seed=i,
    )
    return render_scene(spec).image


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        clip = root / "survey.mp4"
        writer = cv2.VideoWriter(str(clip), cv2.VideoWriter.fourcc(*"mp4v"), FPS, (640, 480))
        for i in range(N_FRAMES):
            writer.write(frame(i))
        writer.release()
        records, annotated = root / "survey.jsonl", root / "annotated.mp4"
        cmd = [sys.executable, "-m", "pipetrack", "analyze", str(clip)]
        cmd += ["-o", str(records), "--annotate", str(annotated), "-q"]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        print("$ pipetrack analyze survey.mp4 -o survey.jsonl --annotate annotated.mp4")
        print("exit code", done.returncode, done.stderr.strip())
        lines = records.read_text().splitlines()
        print("first record:", lines[PICKS[0]])
        print("lost record:", lines[PICKS[1]])
        summary = json.loads((root / "survey.summary.json").read_text())
        print("summary:", json.dumps(summary, indent=2))
        cap = cv2.VideoCapture(str(annotated))
        picked: dict[int, np.ndarray] = {}
        k = 0
        while True:
            ok, image = cap.read()
            if not ok:
                break
            if k in PICKS:
                picked[k] = image
            k += 1
        cap.release()
        print("annotated frames:", k, "records:", len(lines))
    strip = np.concatenate([cv2.resize(picked[i], (427, 320)) for i in PICKS], axis=1)
    cv2.imwrite(str(HERE / "analyze_strip.png"), strip)
    cv2.imwrite(str(HERE / "analyze_frame.png"), picked[PICKS[0]])
    print("wrote", HERE / "analyze_strip.png", "and", HERE / "analyze_frame.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
