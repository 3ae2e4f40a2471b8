"""The set point -> motion model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.sim import Pose, VehicleSpec, execute_step
from pipetrack.sim.camera import CameraModel
from pipetrack.sim.scenario import CameraSpec

HEADING = "heading"


def step(
    pose: Pose,
    sp: float,
    spec: VehicleSpec,
    *,
    prev: float | None = None,
    row: int = 1,
    capture: Pose | None = None,
) -> Pose:
    return execute_step(
        pose,
        sp,
        capture_heading_deg=(capture or pose).heading_deg,
        previous_direction_deg=pose.heading_deg if prev is None else prev,
        spec=spec,
        capture_pose=capture or pose,
        row=row,
    ).pose


def test_straight_set_point_advances_one_step() -> None:
    p = step(Pose(0.75, 0.0, 0.0), 90.0, VehicleSpec(set_point_mode=HEADING))
    assert (p.x_m, p.y_m, p.heading_deg) == pytest.approx((0.75, 0.225, 0.0))


def test_right_turn_lands_on_the_next_row() -> None:
    # 90 + 26.57 deg: tan = 0.5 -> 0.1125 m to the right, still 0.225 m ahead
    sp = 90.0 + np.degrees(np.arctan(0.5))
    p = step(Pose(0.0, 0.0, 0.0), sp, VehicleSpec(set_point_mode=HEADING))
    assert (p.x_m, p.y_m) == pytest.approx((0.1125, 0.225))
    assert p.heading_deg == pytest.approx(np.degrees(np.arctan(0.5)))


def test_step_angle_and_turn_rate_limits() -> None:
    spec = VehicleSpec(max_step_angle_deg=30.0, max_turn_deg_per_step=10.0, set_point_mode=HEADING)
    mv = execute_step(
        Pose(0, 0, 0), 180.0, capture_heading_deg=0.0, previous_direction_deg=0.0, spec=spec
    )
    assert mv.limited
    assert mv.theta_deg == pytest.approx(10.0)  # turn-rate limit bites first
    mv = execute_step(
        Pose(0, 0, 0), 180.0, capture_heading_deg=0.0, previous_direction_deg=25.0, spec=spec
    )
    assert mv.theta_deg == pytest.approx(30.0)  # then the step-angle limit


def test_heading_mode_k_steps_land_on_rows_along_capture_heading() -> None:
    spec = VehicleSpec(set_point_mode=HEADING)
    cap = Pose(0.0, 0.0, 30.0)
    pose, prev = cap, cap.heading_deg
    for k in range(1, 6):
        mv = execute_step(
            pose, 80.0 + 4 * k, capture_heading_deg=30.0, previous_direction_deg=prev, spec=spec
        )
        pose, prev = mv.pose, mv.pose.heading_deg
        ahead = pose.x_m * np.sin(np.radians(30)) + pose.y_m * np.cos(np.radians(30))
        assert ahead == pytest.approx(k * 0.225)


def test_bearing_mode_goes_to_the_bearing_point_of_each_row() -> None:
    spec = VehicleSpec(set_point_mode="bearing", max_turn_deg_per_step=180.0)
    cap = Pose(1.0, 0.0, 0.0)
    pose, prev = cap, 0.0
    for k, bearing in enumerate([10.0, -5.0, 3.0], start=1):
        mv = execute_step(
            pose,
            90 + bearing,
            capture_heading_deg=0.0,
            previous_direction_deg=prev,
            spec=spec,
            capture_pose=cap,
            row=k,
        )
        pose, prev = mv.pose, mv.pose.heading_deg
        assert pose.y_m == pytest.approx(k * 0.225)
        assert pose.x_m - 1.0 == pytest.approx(k * 0.225 * np.tan(np.radians(bearing)))


def test_lateral_mode_goes_to_the_fraction_of_the_row_half_width() -> None:
    # docs/simulator.md: Delta X = (s - 90) / 90 * half-width seen on the row,
    # so s = 180 * position puts the vehicle on a pipe at that image position.
    spec = VehicleSpec(max_turn_deg_per_step=180.0)
    assert spec.set_point_mode == "lateral"
    cap = Pose(1.0, 0.0, 0.0)
    pose, prev = cap, 0.0
    for k, frac in enumerate([0.2, -0.1, 0.0, 0.3], start=1):
        half = 0.3 + 0.05 * k
        mv = execute_step(
            pose,
            90.0 + 90.0 * frac,
            capture_heading_deg=0.0,
            previous_direction_deg=prev,
            spec=spec,
            capture_pose=cap,
            row=k,
            row_half_width_m=half,
        )
        pose, prev = mv.pose, mv.pose.heading_deg
        assert pose.y_m == pytest.approx(k * 0.225)
        assert pose.x_m - 1.0 == pytest.approx(frac * half)


def test_lateral_mode_needs_the_row_width() -> None:
    with pytest.raises(ValueError, match="row_half_width_m"):
        step(Pose(0.0, 0.0, 0.0), 100.0, VehicleSpec())


def test_ground_half_width_matches_the_projection_of_the_image_edge() -> None:
    # Pinhole geometry: the seabed point at the image's right edge on the row
    # d ahead projects to column W - 1 / 2 ... i.e. x_cam / z_cam = (W / 2) / fx.
    cam = CameraModel.from_spec(CameraSpec())
    d = 0.45
    half = cam.ground_half_width_m(d)
    pitch = np.radians(cam.pitch_deg)
    z_cam = d * np.cos(pitch) + cam.height_m * np.sin(pitch)
    assert half / z_cam == pytest.approx((cam.width_px / 2) / cam.fx)
    assert cam.ground_half_width_m(0.9) > half  # wider further away


def test_current_and_seeded_noise() -> None:
    spec = VehicleSpec(
        current_m_per_step=(0.01, -0.005),
        noise_angle_deg=2.0,
        noise_step_frac=0.05,
        set_point_mode=HEADING,
    )
    a = [
        execute_step(
            Pose(0, 0, 0),
            95.0,
            capture_heading_deg=0.0,
            previous_direction_deg=0.0,
            spec=spec,
            rng=np.random.default_rng(7),
        ).pose
        for _ in range(2)
    ]
    assert a[0] == a[1]
    b = execute_step(
        Pose(0, 0, 0),
        95.0,
        capture_heading_deg=0.0,
        previous_direction_deg=0.0,
        spec=spec,
        rng=np.random.default_rng(8),
    ).pose
    assert b != a[0]
    quiet = VehicleSpec(current_m_per_step=(0.01, -0.005), set_point_mode=HEADING)
    c = execute_step(
        Pose(0, 0, 0), 90.0, capture_heading_deg=0.0, previous_direction_deg=0.0, spec=quiet
    ).pose
    assert (c.x_m, c.y_m) == pytest.approx((0.01, 0.22))


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0, 180),
    st.floats(-60, 60),
    st.floats(-30, 30),
    st.sampled_from(["heading", "bearing", "lateral"]),
)
def test_mirror_symmetry(sp: float, heading: float, prev_offset: float, mode: str) -> None:
    # a mirrored pose with the mirrored set point 180 - s gives the mirrored step
    spec = VehicleSpec(set_point_mode=mode)  # type: ignore[arg-type]
    w = 1.5
    pose = Pose(0.4, 0.3, heading)
    a = execute_step(
        pose,
        sp,
        capture_heading_deg=heading,
        previous_direction_deg=heading + prev_offset,
        spec=spec,
        capture_pose=pose,
        row=2,
        row_half_width_m=0.4,
    ).pose
    mp = pose.mirrored(w)
    b = execute_step(
        mp,
        180.0 - sp,
        capture_heading_deg=-heading,
        previous_direction_deg=-heading - prev_offset,
        spec=spec,
        capture_pose=mp,
        row=2,
        row_half_width_m=0.4,
    ).pose
    m = b.mirrored(w)
    assert (m.x_m, m.y_m) == pytest.approx((a.x_m, a.y_m), abs=1e-9)
    assert ((m.heading_deg - a.heading_deg + 180) % 360 - 180) == pytest.approx(0.0, abs=1e-9)
