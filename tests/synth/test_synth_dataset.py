"""Sea-like randomized scenes (pipetrack.synth) and the ``pipetrack dataset`` command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.synth import render_sample, write_dataset


def test_a_sample_is_a_function_of_seed_and_index() -> None:
    a = render_sample(7, 3)
    b = render_sample(7, 3)
    c = render_sample(7, 4)
    assert np.array_equal(a.image, b.image)
    assert np.array_equal(a.mask, b.mask)
    assert a.params == b.params
    assert not np.array_equal(a.image, c.image)


def test_sample_types_and_shapes() -> None:
    s = render_sample(0, 0, shape=(96, 128), negative=False)
    assert s.image.dtype == np.uint8
    assert s.image.shape == (96, 128, 3)
    assert s.mask.dtype == np.bool_
    assert s.mask.shape == (96, 128)
    json.dumps(s.params)  # serialisable
    if s.centreline.size:
        assert (s.centreline[:, 0] >= 0).all()
        assert (s.centreline[:, 0] <= 95).all()
        assert (s.centreline[:, 1] >= 0).all()
        assert (s.centreline[:, 1] <= 127).all()


def test_negatives_have_no_pipe_and_most_positives_show_one() -> None:
    for i in range(4):
        neg = render_sample(1, i, shape=(96, 128), negative=True)
        assert not neg.mask.any()
        assert neg.params["negative"] is True
    shown = [render_sample(1, i, shape=(96, 128), negative=False).mask.any() for i in range(10)]
    assert sum(shown) >= 7  # a pipe can leave the view or be buried


def test_the_centreline_lies_on_the_mask() -> None:
    s = render_sample(2, 5, negative=False)
    for i in range(20):
        s = render_sample(2, i, negative=False)
        if s.mask.sum() > 2000 and s.centreline.shape[0] > 10:
            break
    rc = np.round(s.centreline).astype(int)
    near = cv2.dilate(s.mask.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    assert near[rc[:, 0], rc[:, 1]].mean() > 0.5  # burial and occluders hide some of it


def test_bad_settings_raise_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="negatives"):
        render_sample(0, 0, negatives=1.5)
    with pytest.raises(ConfigError, match="shape"):
        render_sample(0, 0, shape=(8, 8))
    with pytest.raises(ConfigError, match="workers"):
        write_dataset(tmp_path, n=2, workers=0)


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pipetrack", *args], capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip


def test_dataset_command_writes_what_it_says_reproducibly(tmp_path: Path) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    r1 = _cli("dataset", "--n", "6", "--out", str(one), "--seed", "3", "--workers", "1",
              "--negatives", "0.5")  # fmt: skip
    r2 = _cli("dataset", "--n", "6", "--out", str(two), "--seed", "3", "--workers", "2",
              "--negatives", "0.5")  # fmt: skip
    assert r1.returncode == 0, r1.stderr
    assert r2.returncode == 0, r2.stderr
    names = sorted(p.name for p in one.iterdir())
    expected = sorted([f"{i:06d}{s}" for i in range(6) for s in (".png", "_mask.png", ".json")])
    assert names == sorted([*expected, "dataset.json"])
    for name in names:  # byte-identical whatever the number of workers
        assert (one / name).read_bytes() == (two / name).read_bytes(), name
    settings = json.loads((one / "dataset.json").read_text())
    assert settings["n"] == 6
    assert settings["seed"] == 3
    assert settings["negatives"] == 0.5
    for i in range(6):
        mask = cv2.imread(str(one / f"{i:06d}_mask.png"), cv2.IMREAD_GRAYSCALE)
        image = cv2.imread(str(one / f"{i:06d}.png"), cv2.IMREAD_COLOR)
        record = json.loads((one / f"{i:06d}.json").read_text())
        assert set(np.unique(mask)) <= {0, 255}
        assert image.shape[:2] == mask.shape == tuple(record["shape"])
        assert record["pipe_px"] == int((mask > 0).sum())
        assert record["params"]["negative"] == (record["pipe_px"] == 0)
    other = _cli("dataset", "--n", "1", "--out", str(tmp_path / "three"), "--seed", "4")
    assert other.returncode == 0
    assert (tmp_path / "three" / "000000.png").read_bytes() != (one / "000000.png").read_bytes()
