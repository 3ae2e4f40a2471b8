"""The oracle: missions flown with the true pipe in place of perception's measurements.

Reference values are geometry worked by hand (a straight pipe's crossings of
the rows ahead) and the module's definitions (docs/simulator.md, "Oracle").
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from sim_helpers import small

from pipetrack.cli import main
from pipetrack.errors import ConfigError
from pipetrack.sim import builtin_scenario, cached_world, run_mission
from pipetrack.sim.camera import CameraModel
from pipetrack.sim.oracle import apply_oracle, check_oracle, pipe_laterals, true_positions
from pipetrack.vision import perceive


def test_pipe_laterals_of_a_straight_pipe() -> None:
    # a pipe through (0.9, 0) heading 30 deg right of +y: at forward distance d from a vehicle at
    # (0.75, 0) heading 0, its lateral offset is 0.15 + d tan(30 deg)
    d = np.linspace(0.0, 3.0, 31)
    points = np.column_stack([0.9 + d * math.tan(math.radians(30)), d])
    lat = pipe_laterals(points, (0.75, 0.0), 0.0, 0.225, 5)
    expected = 0.15 + 0.225 * np.arange(1, 6) * math.tan(math.radians(30))
    np.testing.assert_allclose(lat, expected, atol=1e-9)
    # seen from a vehicle heading along the pipe, it is a constant offset
    along = pipe_laterals(points, (0.75, 0.0), 30.0, 0.225, 5)
    np.testing.assert_allclose(along, 0.15 * math.cos(math.radians(30)), atol=1e-9)
    # rows past the end of the pipe have no target
    short = pipe_laterals(points[:4], (0.75, 0.0), 0.0, 0.225, 5)
    assert np.isnan(short[-1])
    assert np.isfinite(short[0])


def test_true_positions_are_fractions_of_the_rows_seabed_width() -> None:
    # a pipe parallel to the heading, 0.1 m to the right; rows see 0.4 .. 0.8 m half-widths
    points = np.array([[0.6, -1.0], [0.6, 3.0]])
    half = np.array([0.4, 0.5, 0.6, 0.7, 0.8])
    x = true_positions(points, (0.5, 0.0), 0.0, step_m=0.225, half_widths_m=half)
    np.testing.assert_allclose(x, 0.5 + 0.1 / (2 * half))
    # a pipe 2 m to the left of a 0.4 m half-width row is outside the picture
    far = true_positions(points - [2.6, 0.0], (0.5, 0.0), 0.0, step_m=0.225, half_widths_m=half)
    assert np.all(far < 0)
    short = np.array([[0.6, -1.0], [0.6, 0.5]])  # ends 0.5 m ahead: rows 3-5 have no crossing
    ended = true_positions(short, (0.5, 0.0), 0.0, step_m=0.225, half_widths_m=half)
    assert np.isfinite(ended[:2]).all()
    assert np.isnan(ended[2:]).all()


def _perception(visible: list[bool], status: str = "found") -> Any:
    image = np.zeros((120, 160), np.uint8)
    image[:, 70:90] = 200
    p = perceive(image)
    features = np.tile([0.2, 0.3, 0.4, 0.5, 0.45, 0.47], (5, 1))
    return dataclasses.replace(
        p, features=features, visible=np.array(visible), status=status, reason="test"
    )


def test_positions_oracle_replaces_the_seen_positions_only() -> None:
    p = _perception([True, True, False, True, False], status="low_confidence")
    truth = np.array([0.3, 1.2, 0.6, np.nan, 0.7])
    out = apply_oracle(p, truth, mode="positions")
    f = out.features
    np.testing.assert_array_equal(f[:, :4], p.features[:, :4])  # areas are perception's
    np.testing.assert_array_equal(out.visible, p.visible)
    np.testing.assert_allclose(f[0, 4:], [0.3, 0.3])
    np.testing.assert_allclose(f[1, 4:], [1.0, 1.0])  # clipped into the picture
    np.testing.assert_allclose(f[2, 4:], [0.45, 0.47])  # not seen: kept
    np.testing.assert_allclose(f[3, 4:], [0.45, 0.47])  # no crossing: kept
    assert out.status == "low_confidence"
    assert out.reason == "oracle: positions"
    assert not f.flags.writeable
    assert apply_oracle(p, truth, mode="off") is p


def test_full_oracle_sees_every_row_the_pipe_crosses_in_the_picture() -> None:
    p = _perception([True, False, False, True, True])
    truth = np.array([0.3, 0.55, 1.2, np.nan, 0.7])
    out = apply_oracle(p, truth, mode="full")
    np.testing.assert_array_equal(out.visible, [True, True, False, False, True])
    np.testing.assert_allclose(out.features[[0, 1, 4], 4], [0.3, 0.55, 0.7])
    assert out.status == "found"
    gone = apply_oracle(p, np.full(5, np.nan), mode="full")
    assert gone.status == "lost"
    assert not gone.visible.any()


def test_unknown_oracle_modes_and_wrong_lengths_are_errors() -> None:
    with pytest.raises(ConfigError, match="oracle: expected one of off, positions, full"):
        check_oracle("truth")
    with pytest.raises(ConfigError, match="3 true positions for 5 segments"):
        apply_oracle(_perception([True] * 5), np.zeros(3), mode="full")
    with pytest.raises(ConfigError, match="oracle"):
        run_mission(small(builtin_scenario("straight")), oracle="truth")  # type: ignore[arg-type]


class _DirectMap:
    """Steers onto the position the features give: s = 90 (x5 + x6) ("lateral" set points)."""

    def reset(self) -> None:
        pass

    def decide(self, perception: Any) -> SimpleNamespace:
        f = np.asarray(perception.features)
        seen = np.asarray(perception.visible)
        s = np.where(seen, 90.0 * (f[:, 4] + f[:, 5]), 90.0)
        return SimpleNamespace(set_points=s, mode="track", lost=False, reason="direct")


def test_a_mission_with_the_full_oracle_steers_onto_the_pipe() -> None:
    # the direct map is exact on true positions, so the vehicle lands on the pipe's row
    # crossings wherever the planner can reach them. On the paper's pipe (26 deg off the axis,
    # 17 cm to the right of the start) steps 1 and 2 would need a turn of more than the
    # vehicle's 60 deg, so the planner misses step 2's row by 1.5 cm and hits the others.
    sc = small(builtin_scenario("paper"))
    flown = run_mission(sc, controller=_DirectMap(), oracle="full")
    assert flown.summary["oracle"] == "full"
    drift = np.abs([row[3] for row in flown.table_rows()])
    np.testing.assert_allclose(drift, [0.0, 1.5, 0.0, 0.0, 0.0], atol=0.06)
    # what the controller saw is recorded: x5 = x6 = the truth on every step row
    camera = CameraModel.from_spec(sc.camera)
    step = sc.vehicle.step_m
    half = np.array([camera.ground_half_width_m(k * step) for k in range(1, 6)])
    first = flown.images[0]
    truth = true_positions(
        cached_world(sc).path.points_m,
        (first.x_m, first.y_m),
        first.heading_deg,
        step_m=step,
        half_widths_m=half,
    )
    np.testing.assert_allclose(np.asarray(first.features)[:, 4], truth)
    np.testing.assert_allclose(np.asarray(first.features)[:, 5], truth)
    # as perceived, the same controller is off by more: the oracle changed the flight
    perceived = run_mission(sc, controller=_DirectMap())
    assert perceived.summary["oracle"] == "off"
    assert perceived.summary["mean_abs_drift_cm"] > 2 * flown.summary["mean_abs_drift_cm"]


def test_simulate_cli_flies_with_an_oracle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["simulate", "--scenario", "straight", "--json", "--no-plot", "--out", str(tmp_path)]
    args += ["--set", "camera.width_px=160", "--set", "camera.height_px=120"]
    with pytest.raises(SystemExit) as info:
        main([*args, "--oracle", "positions"])
    assert info.value.code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["oracle"] == "positions"
    # the shipped non-fuzzy baseline by name, with the full oracle: only the planner's error
    with pytest.raises(SystemExit) as info:
        main([*args, "--fis", "direct", "--oracle", "full"])
    assert info.value.code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["fis"] == "direct"
    assert summary["max_abs_drift_cm"] < 1.0
    with pytest.raises(SystemExit) as info:
        main([*args, "--oracle", "truth"])
    assert info.value.code == 2
    assert "'truth' is not one of 'off', 'positions', 'full'" in capsys.readouterr().err
