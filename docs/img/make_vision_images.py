"""Make the pictures of docs/vision.md.

Run once: ``.venv/bin/python docs/img/make_vision_images.py``.

Every picture is drawn by OpenCV from synthetic scenes (pipetrack.vision.scenes)
and ``Perception.overlay``; nothing here is hand-edited.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from pipetrack.vision import SCENE_PRESETS, perceive, render_scene
from pipetrack.vision.image import to_gray
from pipetrack.vision.morphology import filter_mask
from pipetrack.vision.regions import find_picture
from pipetrack.vision.scenes import scene_preset
from pipetrack.vision.threshold import (
    _background_coarse,
    _flattened,
    auto_threshold,
    coarse_pyramid,
)

HERE = Path(__file__).resolve().parent


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = img if img.ndim == 3 else cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    out = out.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 30), (0, 0, 0), -1)
    cv2.putText(
        out, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.65, (255, 255, 255), 1, cv2.LINE_AA
    )
    return out


def _grid(tiles: list[np.ndarray], cols: int, scale: float = 0.5) -> np.ndarray:
    small = [cv2.resize(t, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) for t in tiles]
    h, w = small[0].shape[:2]
    while len(small) % cols:
        small.append(np.zeros((h, w, 3), np.uint8))
    rows = [np.hstack(small[i : i + cols]) for i in range(0, len(small), cols)]
    return np.vstack(rows)


def steps() -> None:
    """The stages on the dark weedy pipe, from the input to the overlay."""
    scene = render_scene(scene_preset("weedy", letterbox_px=40, text="ROV-2 DIVE 14"))
    gray = to_gray(scene.image)
    pic = find_picture(gray)
    g = np.ascontiguousarray(gray[pic.row0 : pic.row1, pic.col0 : pic.col1])
    levels = coarse_pyramid(g)
    background = _background_coarse(levels[-1], "flatten", "light")
    flat = _flattened(g, background)
    th = auto_threshold(g)
    morph = filter_mask(th.mask)
    result = perceive(scene.image)

    def framed(part: np.ndarray) -> np.ndarray:
        full = np.zeros(gray.shape, np.uint8)
        full[pic.row0 : pic.row1, pic.col0 : pic.col1] = part
        return full

    tiles = [
        _label(scene.image, "1 input (BGR, letterbox, text)"),
        _label(gray, "2 gray F"),
        _label(
            framed(np.asarray(cv2.resize(background, (g.shape[1], g.shape[0])))),
            "3 background BG (robust smooth)",
        ),
        _label(framed(flat), "4 flattened F' = 128 F / BG"),
        _label(framed(th.mask), f"5 threshold {th.polarity}, band {th.band}"),
        _label(framed(morph), "6 open 3 + close 3"),
        _label((result.mask * 255).astype(np.uint8), "7 kept region (8-connected)"),
        _label(result.overlay(scene.image), "8 overlay: grid, tint, x1..x6"),
    ]
    cv2.imwrite(str(HERE / "vision_steps.png"), _grid(tiles, 4))


def overlays() -> None:
    """The overlay on each scene family."""
    tiles = []
    for name in (
        "staged",
        "haze",
        "weedy",
        "vignette",
        "hotspot",
        "letterbox",
        "snow_fish",
        "parallel",
    ):
        scene = render_scene(SCENE_PRESETS[name])
        result = perceive(scene.image)
        tiles.append(_label(result.overlay(scene.image), f"{name}: {result.status}"))
    cv2.imwrite(str(HERE / "vision_overlays.png"), _grid(tiles, 4))


def overlay_large() -> None:
    """One overlay at full size, with illustrative set points."""
    scene = render_scene(SCENE_PRESETS["staged"])
    result = perceive(scene.image)
    picture = result.overlay(scene.image, set_points=[60, 70, 80, 85, 90])
    cv2.imwrite(str(HERE / "vision_overlay.png"), picture)


def methods() -> None:
    """The automatic methods on strong vignetting and on a hot spot."""
    tiles = []
    for name, spec in (
        ("vignette", scene_preset("vignette", light_strength=0.8)),
        ("hotspot", SCENE_PRESETS["hotspot"]),
    ):
        scene = render_scene(spec)
        tiles.append(_label(scene.image, f"{name}: input"))
        for method in ("flatten", "tophat", "clahe", "otsu"):
            result = perceive(scene.image, auto_method=method)  # type: ignore[arg-type]
            inter = np.logical_and(result.mask, scene.truth_mask).sum()
            iou = inter / max(np.logical_or(result.mask, scene.truth_mask).sum(), 1)
            tiles.append(_label(result.overlay(), f"{method}: IoU {iou:.2f}"))
    cv2.imwrite(str(HERE / "vision_methods.png"), _grid(tiles, 5, scale=0.4))


def _iou(mask: np.ndarray, truth: np.ndarray) -> float:
    return float((mask & truth).sum() / max((mask | truth).sum(), 1))


def band() -> None:
    """The learned method's mask as the network gives it, and straightened into its band.

    Our own sea-like scenes (``pipetrack.synth``, seed 7), proud pipes only:
    the two where the band gains most and the one where it loses most, of
    the first 200 samples (the realset's photos may not be copied here).
    """
    from pipetrack.synth.sample import render_sample

    scored = []
    for index in range(200):
        sample = render_sample(7, index, shape=(384, 512), negative=False)
        if not sample.params.get("pipe", {}).get("proud"):
            continue
        raw = perceive(sample.image, method="learned", straighten=False)
        straight = perceive(sample.image, method="learned")
        gain = _iou(straight.mask, sample.mask) - _iou(raw.mask, sample.mask)
        scored.append((gain, index, sample, raw, straight))
    scored.sort(key=lambda item: item[0])
    gains = [item[0] for item in scored]
    print(f"band: mean IoU gain {np.mean(gains):+.3f} over {len(gains)} proud pipes, "
          f"{sum(g < -0.02 for g in gains)} worse by more than 0.02")  # fmt: skip
    tiles = []
    for _, index, sample, raw, straight in (scored[-1], scored[-2], scored[0]):
        tiles.append(_label(sample.image, f"sample {index}"))
        tiles.append(
            _label(raw.overlay(sample.image), f"network: IoU {_iou(raw.mask, sample.mask):.2f}")
        )
        tiles.append(_label(straight.overlay(sample.image),
                            f"band: IoU {_iou(straight.mask, sample.mask):.2f}"))  # fmt: skip
    cv2.imwrite(str(HERE / "vision_band.png"), _grid(tiles, 3, scale=0.6))


if __name__ == "__main__":
    steps()
    overlays()
    overlay_large()
    methods()
    band()
    print("wrote", sorted(p.name for p in HERE.glob("vision_*.png")))
