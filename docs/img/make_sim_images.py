"""Make the pictures of docs/simulator.md (run: .venv/bin/python docs/img/make_sim_images.py).

Writes into docs/img/:

* sim_frame.png: the paper scenario's first camera frame, raw and with the
  perception overlay and the 5 set points of paper.fis;
* sim_scenarios.png: the first frame of every built-in scenario;
* sim_water.png: one view in the five Jerlov water types;
* sim_path.png: the paper scenario's path plot (Figs. 9-10 of the paper),
  with paper.fis and, if it exists, paper_tuned.fis;
* sim_diver.png: frames of the ``diver`` scenario over the pipe, raw and
  with the default perception's overlay (``diver_strip()``).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from pipetrack.plots.mission import plot_missions
from pipetrack.sim import (
    BUILTIN_SCENARIOS,
    World,
    builtin_scenario,
    make_perceiver,
    render_frame,
    run_mission,
    x_at_y,
)
from pipetrack.steering import PAPER_FIS, PAPER_TUNED_FIS, SteeringController

HERE = Path(__file__).resolve().parent


def label(img: np.ndarray, text: str) -> np.ndarray:
    out = img.copy()
    cv2.rectangle(out, (0, out.shape[0] - 22), (out.shape[1], out.shape[0]), (0, 0, 0), -1)
    cv2.putText(
        out,
        text,
        (6, out.shape[0] - 6),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    return out


def diver_strip() -> None:
    """Frame indices 2, 4, 5, 6 of the diver scenario from over the pipe, raw and perceived."""
    sc = builtin_scenario("diver")
    world = World.from_scenario(sc)
    perceive = make_perceiver(sc)
    raw, seen = [], []
    for k in (2, 4, 5, 6):
        y = 1.125 * k
        x = float(x_at_y(world.path, y, near_x_m=1.0))
        img = render_frame(world, (x, y, 0.0), frame_index=k)
        small = (240, 180)
        raw.append(label(cv2.resize(img, small, interpolation=cv2.INTER_AREA), f"frame index {k}"))
        over = perceive(img).overlay(img)
        seen.append(cv2.resize(over, small, interpolation=cv2.INTER_AREA))
    grid = np.vstack([np.hstack(raw), np.hstack(seen)])
    cv2.imwrite(str(HERE / "sim_diver.png"), grid, [cv2.IMWRITE_PNG_COMPRESSION, 9])


def main() -> None:
    paper = builtin_scenario("paper")
    world = World.from_scenario(paper)
    frame = render_frame(world, (0.75, 0.0, 0.0))
    p = make_perceiver(paper)(frame)  # the simulator's cut: segments centred on the step rows
    d = SteeringController().decide(p)
    both = np.hstack(
        [
            label(frame, "rendered frame (paper scenario, start pose)"),
            label(
                p.overlay(frame, set_points=d.set_points),
                "perception overlay + paper.fis set points",
            ),
        ]
    )
    cv2.imwrite(str(HERE / "sim_frame.png"), both)

    tiles = []
    for name in BUILTIN_SCENARIOS:
        sc = builtin_scenario(name)
        w = World.from_scenario(sc)
        v = sc.vehicle
        img = render_frame(w, (v.start_m[0], v.start_m[1] + 0.3, v.heading_deg))
        tiles.append(label(cv2.resize(img, (320, 240), interpolation=cv2.INTER_AREA), name))
    tiles.append(np.zeros_like(tiles[0]))
    grid = np.vstack([np.hstack(tiles[i : i + 4]) for i in (0, 4)])
    cv2.imwrite(str(HERE / "sim_scenarios.png"), grid)

    water = []
    for jerlov in ("I", "III", "3C", "5C", "9C"):
        sc = paper.updated({"water.jerlov": jerlov, "camera.marine_snow": 0})
        img = render_frame(World.from_scenario(sc), (0.75, 0.0, 0.0), noise=False)
        water.append(
            label(cv2.resize(img, (256, 192), interpolation=cv2.INTER_AREA), f"Jerlov {jerlov}")
        )
    cv2.imwrite(str(HERE / "sim_water.png"), np.hstack(water))

    systems = [("paper.fis", PAPER_FIS)]
    if PAPER_TUNED_FIS.is_file():
        systems.append(("paper_tuned.fis", PAPER_TUNED_FIS))
    results = [run_mission(paper, fis=path, world=world) for _, path in systems]
    fig = plot_missions(results)
    fig.savefig(HERE / "sim_path.png", dpi=100)
    diver_strip()
    print("wrote", ", ".join(f.name for f in sorted(HERE.glob("sim_*.png"))))


if __name__ == "__main__":
    main()
