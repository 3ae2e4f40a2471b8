"""The line method split into named stages gives what the long functions gave (issue 19).

``measure_line``, ``choose_band`` and ``perceive_lines`` were split into
stages; ``lines_reference.py`` is a verbatim copy of the module before. On
rendered simulator frames (clean, fouled, oblique, a diver
over the pipe, a bare seabed, a rope), each as rendered and mirrored, every measured
line, the chosen band, the mask and the perception must be exactly the same.
"""

from __future__ import annotations

import lines_reference as ref
import numpy as np
import pytest

from pipetrack.sim import ObjectSpec, World, builtin_scenario, render_frame
from pipetrack.vision import VisionOptions
from pipetrack.vision import lines as new
from pipetrack.vision.lines import LineOptions

#: (scenario, pose offset ahead in m, frame index): the diver frames cover the pipe.
CASES = [
    ("paper", 0.0, 0),
    ("fouled", 0.4, 0),
    ("oblique", 0.0, 0),
    ("diver", 4.5, 4),
    ("diver", 5.6, 5),
]


def _frames() -> list[tuple[str, np.ndarray]]:
    out = []
    worlds: dict[str, World] = {}
    for name, ahead_m, k in CASES:
        sc = builtin_scenario(name).updated({"camera.width_px": 320, "camera.height_px": 240})
        if name not in worlds:
            worlds[name] = World.from_scenario(sc)
        world = worlds[name]
        x, y = sc.vehicle.start_m
        frame = render_frame(world, (x, y + ahead_m, 0.0), frame_index=k)
        out.append((f"{name}+{ahead_m}", frame))
    # a bare seabed: the pipe far out of view
    sc = builtin_scenario("straight").updated({"camera.width_px": 320, "camera.height_px": 240})
    out.append(("bare", render_frame(World.from_scenario(sc), (3.0, 0.5, 90.0))))
    # the same with an orange rope lying across the view: a thin ridge
    rope = ObjectSpec(
        kind="rope", points_m=((3.25, 0.4, 0.01), (4.5, 0.75, 0.01)), diameter_m=0.02,
        rgb=(0.9, 0.5, 0.1),
    )  # fmt: skip
    sc = sc.model_copy(update={"objects": (rope,)})
    out.append(("rope", render_frame(World.from_scenario(sc), (3.0, 0.5, 90.0))))
    return out


FRAMES = _frames()


def _same_line(a: object, b: object) -> None:
    assert tuple(a) == tuple(b)  # type: ignore[arg-type]


def _same_choice(a: new.BandChoice, b: ref.BandChoice) -> None:
    assert a.kind == b.kind
    assert a.score == b.score
    assert a.reason == b.reason
    assert len(a.polygons) == len(b.polygons)
    for p, q in zip(a.polygons, b.polygons, strict=True):
        assert np.array_equal(p, q)
    assert len(a.cut) == len(b.cut)
    for p, q in zip(a.cut, b.cut, strict=True):
        assert np.array_equal(p, q)
    assert len(a.lines) == len(b.lines)
    for la, lb in zip(a.lines, b.lines, strict=True):
        _same_line(la, lb)


@pytest.mark.parametrize(("label", "frame"), FRAMES, ids=[f[0] for f in FRAMES])
def test_stages_give_the_lines_and_band_of_the_long_functions(
    label: str, frame: np.ndarray
) -> None:
    o = LineOptions()
    for img in (frame, frame[:, ::-1].copy()):
        (c_new, s_new), (c_ref, s_ref) = new.find_band(img, o), ref.find_band(img, o)
        assert s_new == s_ref
        _same_choice(c_new, c_ref)  # every measured line (measure_line) included
        assert np.array_equal(
            new.band_mask(c_new, s_new, img.shape[:2]), ref.band_mask(c_ref, s_ref, img.shape[:2])
        )


def test_the_frames_reach_every_rule() -> None:
    """The comparison covers every rule: a pair, a ridge, one edge, no band."""
    kinds = {new.find_band(f)[0].kind for _, f in FRAMES}
    assert kinds == {"pair", "ridge", "edge", "none"}


@pytest.mark.parametrize(("label", "frame"), FRAMES, ids=[f[0] for f in FRAMES])
def test_stages_give_the_perception_of_the_long_functions(label: str, frame: np.ndarray) -> None:
    options = VisionOptions().updated(method="lines")
    a = new.perceive_lines(frame, options)
    b = ref.perceive_lines(frame, options)
    assert a.status == b.status
    assert a.reason == b.reason
    assert np.array_equal(a.mask, b.mask)
    assert np.array_equal(a.features, b.features, equal_nan=True)
    assert a.method == b.method
