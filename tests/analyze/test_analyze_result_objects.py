"""Result objects of footage analysis: to_dict() and plot() everywhere (issue 20, point 2).

``Analysis``, ``FrameResult`` and ``Perception`` give plain JSON-ready values
and draw themselves (``pipetrack.plots`` imported only inside ``plot()``);
``Summary`` is a :class:`pipetrack.records.RunSummary` like the mission's;
``FrameResult.overlay()`` is the name ``Perception`` uses, ``annotate()`` its
deprecated alias.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import pipetrack
from pipetrack.analysis import FrameRecord as AnalysisFrameRecord
from pipetrack.analysis import Summary
from pipetrack.records import FrameRecord, RunSummary
from pipetrack.vision import perceive, render_scene
from pipetrack.vision.scenes import SCENE_PRESETS

SCENE = render_scene(SCENE_PRESETS["staged"]).image


@pytest.fixture(scope="module")
def run_and_results() -> tuple[pipetrack.analysis.Analysis, list[pipetrack.analysis.FrameResult]]:
    with pipetrack.analyze([SCENE, None, SCENE[:, ::-1].copy()], fps=4.0) as run:
        results = list(run)
    return run, results


def test_the_analysis_record_is_the_shared_frame_record() -> None:
    assert AnalysisFrameRecord is FrameRecord


def test_the_summary_is_a_run_summary(run_and_results) -> None:  # type: ignore[no-untyped-def]
    run, _ = run_and_results
    s = run.summary
    assert isinstance(s, Summary)
    assert isinstance(s, RunSummary)
    d = s.to_dict()
    assert run.to_dict()["records"] == d["records"] == s["records"] == s.records == 3
    assert s["frames_failed"] == 1
    assert json.loads(s.to_json())["lost_intervals"] == d["lost_intervals"]


def test_overlay_is_the_one_name_and_annotate_its_deprecated_alias(run_and_results) -> None:  # type: ignore[no-untyped-def]
    _, results = run_and_results
    good = results[0]
    image = good.overlay()
    assert image.shape == SCENE.shape
    assert image.dtype == np.uint8
    with pytest.warns(DeprecationWarning, match=r"annotate\(\) is deprecated"):
        again = good.annotate()
    assert np.array_equal(again, image)


def test_results_draw_themselves(run_and_results) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    run, results = run_and_results
    fig = run.plot()
    assert len(fig.axes) == 3
    plt.close(fig)
    for r in results[:2]:  # the second, an error frame, draws its placeholder
        fig = r.plot()
        assert fig.axes[0].get_title().startswith(f"frame {r.index}: {r.status}")
        plt.close(fig)
    p = perceive(SCENE)
    fig = p.plot(SCENE, set_points=[90.0] * 5)
    assert fig.axes[0].get_title().startswith(p.status)
    plt.close(fig)


def test_perception_to_dict_is_plain_and_matches_the_record(run_and_results) -> None:  # type: ignore[no-untyped-def]
    _, results = run_and_results
    r = results[0]
    assert r.perception is not None
    d = r.perception.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["status"] == r.record.status
    assert np.allclose(d["features"], np.asarray(r.record.features), atol=1e-6)
    assert d["visible"] == list(r.record.visible or ())
    assert tuple(d["band"]) == r.record.band


def test_overlay_draws_in_a_given_buffer() -> None:
    image = render_scene(SCENE_PRESETS["staged"]).image
    with pipetrack.analyze([image, None], fps=1.0) as run:
        found, missing = list(run)
    out = np.full((480, 640, 3), 9, np.uint8)
    assert found.overlay(out=out) is out
    assert np.array_equal(out, found.overlay())
    # an error frame's placeholder takes the buffer's size
    assert missing.overlay(out=out) is out
    assert np.array_equal(out, missing.overlay(size_hw=(480, 640)))
    with pytest.raises(pipetrack.errors.ImageError, match=r"^out: expected .* \(480, 640, 3\)"):
        found.overlay(out=np.empty((480, 640), np.uint8))
