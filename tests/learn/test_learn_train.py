"""Training the segmenter (needs PyTorch: skipped without it)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipetrack.learn.data import load_dataset
from pipetrack.vision import perceive, render_scene
from pipetrack.vision.learned import INPUT_SHAPE, segment_learned
from pipetrack.vision.scenes import SceneSpec

torch = pytest.importorskip("torch")


def _scenes(folder: Path, seed: int, n: int) -> Path:
    """``n`` simple straight-pipe scenes (pipetrack.vision.scenes) written as a dataset folder."""
    rng = np.random.default_rng(seed)
    folder.mkdir()
    for i in range(n):
        spec = SceneSpec(
            angle_deg=float(rng.uniform(-40, 40)),
            offset_frac=float(rng.uniform(-0.6, 0.6)),
            width_near_px=float(rng.uniform(40, 90)),
            width_far_px=float(rng.uniform(15, 35)),
        )
        scene = render_scene(spec)
        cv2.imwrite(str(folder / f"{i:06d}.png"), scene.image)
        cv2.imwrite(str(folder / f"{i:06d}_mask.png"), scene.truth_mask.astype(np.uint8) * 255)
    return folder


@pytest.mark.slow
def test_a_network_trained_briefly_on_a_tiny_dataset_beats_chance(tmp_path: Path) -> None:
    from pipetrack.learn.train import train_segmenter

    data = _scenes(tmp_path / "train", 11, 24)
    held = _scenes(tmp_path / "held", 12, 6)
    model = tmp_path / "tiny.onnx"
    record = train_segmenter(data, model, epochs=8, seed=0, batch_size=8, lr=5e-3, threads=2)
    assert model.is_file()
    saved = json.loads(model.with_suffix(".json").read_text())
    assert saved["training"]["epochs_done"] == 8
    assert record["network"]["parameters"] == saved["network"]["parameters"]
    # held-out scenes (another seed), run through cv2.dnn as at run time
    _, masks, _ = load_dataset(held, input_shape=INPUT_SHAPE)
    learned, baseline = [], []
    for i, truth in enumerate(masks):
        t = truth >= 0.5
        image = cv2.imread(str(held / f"{i:06d}.png"))
        p = segment_learned(image, model=str(model)).probability >= 0.5
        learned.append((p & t).sum() / max((p | t).sum(), 1))
        baseline.append(t.mean())  # the IoU of the trivial "everything is pipe" mask
    assert np.mean(learned) > np.mean(baseline)


def test_the_exported_model_runs_in_perceive(tmp_path: Path) -> None:
    from pipetrack.learn.net import build_net
    from pipetrack.learn.train import export_onnx

    torch.manual_seed(0)
    path = export_onnx(build_net(), tmp_path / "untrained.onnx")
    image = np.full((120, 160, 3), 90, np.uint8)
    p = perceive(image, method="learned", model=str(path))
    assert p.status in ("found", "low_confidence", "lost")
    assert p.mask.shape == (120, 160)
