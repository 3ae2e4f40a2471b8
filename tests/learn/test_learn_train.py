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


def test_the_network_ignores_a_per_channel_colour_cast_and_exposure() -> None:
    """The input is standardised per channel, so ``gain * x + offset`` gives the same output.

    Real footage differs from frame to frame and camera to camera mostly by
    such casts (white balance, exposure, contrast); the network must not see them.
    """
    from pipetrack.learn.net import build_net

    torch.manual_seed(1)
    net = build_net().eval()
    rng = np.random.default_rng(0)
    x = torch.from_numpy(rng.uniform(0.2, 0.6, (2, 3, *INPUT_SHAPE)).astype(np.float32))
    gain = torch.tensor([0.6, 1.3, 0.9]).view(1, 3, 1, 1)
    offset = torch.tensor([0.05, -0.1, 0.2]).view(1, 3, 1, 1)
    with torch.no_grad():
        mask_a, pres_a = net(x)
        mask_b, pres_b = net(x * gain + offset)
    # the variance floor (STANDARDISE_EPS) makes it exact only for deviations >> 0.03
    assert torch.allclose(mask_a, mask_b, atol=2e-2)
    assert torch.allclose(pres_a, pres_b, atol=2e-2)


@pytest.mark.slow
def test_the_exported_standardisation_agrees_with_torch_in_cv2_dnn(tmp_path: Path) -> None:
    """``cv2.dnn`` runs the exported network to the same outputs as PyTorch."""
    from pipetrack.learn.net import build_net
    from pipetrack.learn.train import export_onnx

    torch.manual_seed(2)
    net = build_net().eval()
    path = export_onnx(net, tmp_path / "net.onnx")
    x = np.random.default_rng(3).uniform(0, 1, (1, 3, *INPUT_SHAPE)).astype(np.float32)
    dnn = cv2.dnn.readNetFromONNX(str(path))
    dnn.setInput(x)
    mask_cv, pres_cv = dnn.forward(["mask", "presence"])
    with torch.no_grad():
        mask_t, pres_t = net(torch.from_numpy(x))
    assert np.allclose(mask_cv, mask_t.numpy(), atol=1e-3)
    assert np.allclose(np.ravel(pres_cv), pres_t.numpy().ravel(), atol=1e-3)
