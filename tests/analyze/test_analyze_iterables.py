"""Python iterables of images as sources, as docs/analyze.md lists them (issue 24, point 3)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

import pipetrack
from pipetrack.errors import ConfigError, SourceError
from pipetrack.io import IterableSource, open_source
from pipetrack.vision import render_scene
from pipetrack.vision.scenes import SCENE_PRESETS

SCENE = render_scene(SCENE_PRESETS["staged"]).image


def _set_points(source: object, **kw: object) -> list[tuple[float, ...] | None]:
    with pipetrack.analyze(source, **kw) as run:  # type: ignore[arg-type]
        return [r.set_points for r in run]


def test_an_iterator_a_generator_and_a_list_give_the_same_results() -> None:
    frames = [SCENE, SCENE[:, ::-1].copy(), SCENE]
    as_list = _set_points(frames, fps=5.0)
    assert len(as_list) == 3
    assert all(s is not None for s in as_list)
    assert _set_points(iter(frames), fps=5.0) == as_list
    assert _set_points((f for f in frames), fps=5.0) == as_list
    assert _set_points(tuple(frames), fps=5.0) == as_list


def test_timestamps_follow_fps_and_missing_frames_are_error_records() -> None:
    with pipetrack.analyze([SCENE, None, SCENE[:, :, 1].copy()], fps=4.0) as run:
        results = list(run)
    assert [r.timestamp_s for r in results] == [0.0, 0.25, 0.5]
    assert [r.error is None for r in results] == [True, False, True]
    assert run.summary.frames_failed == 1


def test_open_source_picks_the_iterable_source_and_keeps_paths_as_paths(tmp_path: Path) -> None:
    assert isinstance(open_source([SCENE]), IterableSource)
    assert isinstance(open_source(iter([SCENE])), IterableSource)
    images = []
    for i in range(2):
        path = tmp_path / f"f{i}.png"
        cv2.imwrite(str(path), SCENE)
        images.append(path)
    assert not isinstance(open_source(images), IterableSource)
    assert not isinstance(open_source([str(p) for p in images]), IterableSource)


def test_bad_iterables_are_clear_errors(tmp_path: Path) -> None:
    path = tmp_path / "f.png"
    cv2.imwrite(str(path), SCENE)
    with pytest.raises(SourceError, match="both paths and images"):
        open_source([path, SCENE])
    with pytest.raises(ConfigError, match="numpy array"):
        open_source(np.stack([SCENE, SCENE]))
    with pytest.raises(ConfigError, match="expected a path"):
        open_source(1.5)  # type: ignore[arg-type]
