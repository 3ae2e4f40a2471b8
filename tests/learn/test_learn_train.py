"""Training the segmenter (needs PyTorch: skipped without it)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipetrack.learn.data import load_dataset
from pipetrack.synth import write_dataset
from pipetrack.vision import perceive
from pipetrack.vision.learned import INPUT_SHAPE, segment_learned

torch = pytest.importorskip("torch")


@pytest.mark.slow
def test_a_network_trained_briefly_on_a_tiny_dataset_beats_chance(tmp_path: Path) -> None:
    from pipetrack.learn.train import train_segmenter

    data = write_dataset(tmp_path / "train", n=48, seed=11, negatives=0.0)
    held = write_dataset(tmp_path / "held", n=48, seed=12, negatives=0.0)
    model = tmp_path / "tiny.onnx"
    record = train_segmenter(data, model, epochs=6, seed=0, batch_size=8, lr=5e-3, threads=2)
    assert model.is_file()
    saved = json.loads(model.with_suffix(".json").read_text())
    assert saved["data"]["seed"] == 11
    assert saved["training"]["epochs_done"] == 6
    assert record["network"]["parameters"] == saved["network"]["parameters"]
    # held-out samples (another seed), run through cv2.dnn as at run time
    _, masks, _ = load_dataset(held, input_shape=INPUT_SHAPE, limit=12)
    images = sorted(p for p in held.glob("[0-9]*.png") if "_mask" not in p.name)[:12]
    learned, baseline = [], []
    for path, truth in zip(images, masks, strict=True):
        t = truth >= 0.5
        if not t.any():
            continue
        prob = segment_learned(cv2.imread(str(path)), model=str(model)).probability
        p = prob >= 0.5
        learned.append((p & t).sum() / max((p | t).sum(), 1))
        baseline.append(t.mean())  # the trivial "everything is pipe" mask's IoU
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
