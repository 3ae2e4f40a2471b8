"""The learned segmenter at run time (cv2.dnn, no PyTorch) and perceive(method=...)."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError, SourceError
from pipetrack.vision import perceive, render_scene
from pipetrack.vision.learned import INPUT_SHAPE, load_segmenter, segment_learned, shipped_model
from pipetrack.vision.scenes import SCENE_PRESETS, SceneSpec


def test_the_shipped_model_loads_in_cv2_dnn_and_is_small() -> None:
    path = shipped_model()
    assert path.is_file()
    assert path.stat().st_size <= 2 * 1024 * 1024
    assert isinstance(load_segmenter(None), cv2.dnn.Net)
    record = json.loads(path.with_suffix(".json").read_text())
    assert 100_000 <= record["network"]["parameters"] <= 500_000


def test_the_network_segments_a_rendered_frame() -> None:
    scene = render_scene(SceneSpec())
    out = segment_learned(scene.image)
    assert out.probability.shape == (INPUT_SHAPE[0] // 2, INPUT_SHAPE[1] // 2)
    assert 0.0 <= out.presence <= 1.0
    p = perceive(scene.image, method="learned")
    assert p.status != "lost"
    truth = scene.truth_mask
    iou = (p.mask & truth).sum() / (p.mask | truth).sum()
    assert iou > 0.3
    assert p.features.shape == (5, 6)
    assert p.method == "learned"


def test_a_pipe_free_frame_is_lost() -> None:
    rng = np.random.default_rng(0)
    seabed = np.full((192, 256, 3), (150, 140, 90), np.uint8)
    noise = cv2.GaussianBlur(rng.normal(0, 12, (192, 256)).astype(np.float32), (0, 0), 3)
    seabed = np.clip(seabed + noise[..., None], 0, 255).astype(np.uint8)
    p = perceive(seabed, method="learned")
    assert p.status == "lost"
    assert not p.mask.any()
    assert p.confidence < 0.5


def test_auto_falls_back_to_the_threshold_method_when_the_network_is_unsure() -> None:
    scene = render_scene(SceneSpec())
    threshold = perceive(scene.image)
    auto = perceive(
        scene.image, method="auto", auto_order="learned-first", learned_confidence=1.0
    )  # never sure
    assert auto.method == threshold.method != "learned"
    assert auto.status == threshold.status
    assert np.array_equal(auto.features, threshold.features)
    assert "threshold method" in auto.reason
    assert 0.0 <= auto.confidence <= 1.0
    assert np.isnan(threshold.confidence)


def test_auto_keeps_the_threshold_method_where_it_is_found() -> None:
    scene = render_scene(SceneSpec())
    threshold = perceive(scene.image)
    assert threshold.status == "found"
    auto = perceive(scene.image, method="auto")  # threshold-first, the default
    assert auto.method == threshold.method
    assert auto.reason == threshold.reason
    assert np.array_equal(auto.features, threshold.features)
    assert np.isnan(auto.confidence)  # the network was not asked


@pytest.mark.parametrize("preset", sorted(SCENE_PRESETS))
def test_auto_is_the_threshold_method_on_every_frame_it_finds(preset: str) -> None:
    # issue 19's speed goal rests on it: where the threshold method is sure,
    # auto is that answer and no network is run
    image = render_scene(SCENE_PRESETS[preset]).image
    threshold = perceive(image)
    auto = perceive(image, method="auto")
    if threshold.status == "found":
        assert np.array_equal(auto.mask, threshold.mask)
        assert np.isnan(auto.confidence)
    else:
        assert 0.0 <= auto.confidence <= 1.0


def test_auto_asks_the_network_where_the_threshold_method_is_not_found() -> None:
    rng = np.random.default_rng(0)
    seabed = np.full((192, 256, 3), (150, 140, 90), np.uint8)
    noise = cv2.GaussianBlur(rng.normal(0, 12, (192, 256)).astype(np.float32), (0, 0), 3)
    seabed = np.clip(seabed + noise[..., None], 0, 255).astype(np.uint8)
    assert perceive(seabed).status != "found"
    auto = perceive(seabed, method="auto")
    assert 0.0 <= auto.confidence <= 1.0  # the network's presence
    assert auto.status == "lost"


def test_options_are_checked() -> None:
    image = np.zeros((64, 64, 3), np.uint8)
    with pytest.raises(ConfigError, match="method"):
        perceive(image, method="neural")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="learned_confidence"):
        perceive(image, method="learned", learned_confidence=0.2)
    with pytest.raises(ConfigError, match="auto_order"):
        perceive(image, method="auto", auto_order="both")  # type: ignore[arg-type]
    with pytest.raises(SourceError, match="model"):
        perceive(image, method="learned", model="/nonexistent/model.onnx")


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys, json\n{statement}\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60)  # fmt: skip
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_the_learned_method_runs_without_torch_and_vision_does_not_render() -> None:
    loaded = _loaded_after(
        "import numpy as np, pipetrack, pipetrack.learn, pipetrack.vision\n"
        "pipetrack.vision.perceive(np.zeros((64, 64, 3), np.uint8), method='learned')"
    )
    assert not any(m == "torch" or m.startswith("torch.") for m in loaded)
    assert not any(m.startswith("pipetrack.synth") for m in loaded)


def test_training_without_torch_says_what_to_install() -> None:
    code = (
        "import sys\nsys.modules['torch'] = None\n"
        "from pipetrack.learn.net import import_torch\n"
        "try:\n    import_torch()\nexcept ImportError as e:\n    print(type(e).__name__, e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60)  # fmt: skip
    assert "MissingDependencyError" in out.stdout
    assert "pipetrack[train]" in out.stdout
