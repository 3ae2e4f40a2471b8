"""Training scenes with a share of simulator frames (pipetrack.learn.scenes, issue 19)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.learn.scenes import render_training_sample, uses_sim, write_scenes
from pipetrack.synth import render_sample

SHAPE = (96, 128)


def test_without_simulator_frames_the_samples_are_the_sea_like_ones() -> None:
    for i in range(3):
        a = render_training_sample(4, i, shape=SHAPE, negatives=0.3, sim_frac=0.0)
        b = render_sample(4, i, shape=SHAPE, negatives=0.3)
        assert np.array_equal(a.image, b.image)
        assert a.params == b.params


def test_the_share_of_simulator_frames_and_the_others_unchanged() -> None:
    picks = [uses_sim(0, i, sim_frac=0.25) for i in range(4000)]
    # a binomial share: 0.25 +- 4 standard deviations of 4000 draws (0.0068)
    assert abs(np.mean(picks) - 0.25) < 4 * np.sqrt(0.25 * 0.75 / 4000)
    assert not any(uses_sim(0, i, sim_frac=0.0) for i in range(200))
    assert all(uses_sim(0, i, sim_frac=1.0) for i in range(200))
    sim = [i for i in range(12) if uses_sim(5, i, sim_frac=0.5)]
    sea = [i for i in range(12) if i not in sim]
    assert sim
    assert sea
    s = render_training_sample(5, sim[0], shape=SHAPE, negatives=0.2, sim_frac=0.5)
    assert s.params["source"] == "sim"
    # the sea-like samples stay those of a dataset without simulator frames
    t = render_training_sample(5, sea[0], shape=SHAPE, negatives=0.2, sim_frac=0.5)
    assert np.array_equal(t.image, render_sample(5, sea[0], shape=SHAPE, negatives=0.2).image)


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan"), "0.5", True])
def test_a_bad_share_is_a_config_error(bad: object, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="sim_frac"):
        render_training_sample(0, 0, sim_frac=bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="sim_frac"):
        write_scenes(tmp_path, n=1, sim_frac=bad)  # type: ignore[arg-type]


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pipetrack", *args], capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip


def test_dataset_sim_frac_is_reproducible_and_recorded(tmp_path: Path) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    args = ("dataset", "--n", "8", "--seed", "5", "--negatives", "0.25", "--sim-frac", "0.5")
    r1 = _cli(*args, "--out", str(one), "--workers", "1")
    r2 = _cli(*args, "--out", str(two), "--workers", "2")
    assert r1.returncode == 0, r1.stderr
    assert r2.returncode == 0, r2.stderr
    names = sorted(p.name for p in one.iterdir())
    assert names == sorted(p.name for p in two.iterdir())
    for name in names:  # byte-identical whatever the number of workers
        assert (one / name).read_bytes() == (two / name).read_bytes(), name
    assert json.loads((one / "dataset.json").read_text())["sim_frac"] == 0.5
    sources = [json.loads((one / f"{i:06d}.json").read_text())["params"] for i in range(8)]
    sim = [p for p in sources if p.get("source") == "sim"]
    assert len(sim) == sum(uses_sim(5, i, sim_frac=0.5) for i in range(8)) > 0
    assert all("scenario" in p and "pose" in p for p in sim)


@pytest.mark.parametrize("bad", ["1.5", "-0.2", "abc", "nan"])
def test_dataset_bad_sim_frac_is_one_line_exit_2(bad: str, tmp_path: Path) -> None:
    r = _cli("dataset", "--n", "1", "--out", str(tmp_path / "x"), "--sim-frac", bad)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert lines == [f"pipetrack: error: --sim-frac: expected a fraction in [0, 1], got {bad!r}"]
    assert not (tmp_path / "x").exists()
