"""The seeded random scenario generator."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.sim import RANDOM_KINDS, make_path, random_scenarios


def test_reproducible_and_prefix_stable() -> None:
    a = random_scenarios(12, seed=3)
    assert a == random_scenarios(12, seed=3)
    # scenario i depends only on (seed, i): a longer suite starts the same way
    assert random_scenarios(5, seed=3) == a[:5]
    b = random_scenarios(12, seed=4)
    assert all(x.pipeline != y.pipeline for x, y in zip(a, b, strict=True))
    assert len({s.name for s in a + b}) == 24


def test_kinds_water_and_options() -> None:
    suite = random_scenarios(
        40, seed=1, water=("5C", "9C"), image_size_px=(160, 120), dim_fraction=1.0, max_images=2
    )
    kinds = {
        s.name.rsplit("-", 1)[-1] if not s.name.endswith("curve") else "s-curve" for s in suite
    }
    assert kinds == set(RANDOM_KINDS)
    assert {s.water.jerlov for s in suite} == {"5C", "9C"}
    assert all(s.camera.width_px == 160 and s.camera.height_px == 120 for s in suite)
    assert all(s.light.ambient < 0.1 for s in suite)
    assert all(s.mission.max_images == 2 for s in suite)
    assert any(s.pipeline.gaps_m for s in suite if s.name.endswith("gap"))


def test_straight_pipes_respect_the_angle_and_offset() -> None:
    for sc in random_scenarios(30, seed=8, kinds=("straight",), max_angle_deg=45.0):
        pts = np.asarray(sc.pipeline.points_m)
        d = pts[-1] - pts[0]
        angle = np.degrees(np.arctan2(d[0], d[1]))
        assert abs(angle) <= 45.0 + 1e-6
        path = make_path(pts)
        # it crosses the first image: within 0.15 m of the centre line at 0.45 m
        from pipetrack.sim import x_at_y

        x = x_at_y(path, 0.45, near_x_m=sc.vehicle.start_m[0])
        assert abs(x - sc.vehicle.start_m[0]) <= 0.15 + 1e-6


def test_picklable() -> None:
    suite = random_scenarios(3, seed=2)
    assert pickle.loads(pickle.dumps(suite)) == suite


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kinds": ("zigzag",)}, "kinds"),
        ({"water": ("II",)}, "Jerlov"),
        ({"dim_fraction": 2.0}, "dim_fraction"),
        ({"max_angle_deg": 80.0}, "max_angle_deg"),
        ({"appearances": ("shiny",)}, "appearances"),
    ],
)
def test_bad_options(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        random_scenarios(2, seed=0, **kwargs)  # type: ignore[arg-type]
