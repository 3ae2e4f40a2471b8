"""The vehicle: pose and the set point -> motion model.

A set point ``s`` in ``[0, 180]`` is the direction of travel relative to the
vehicle's heading at the moment the image was captured, offset by 90 deg:
90 = straight on, below 90 to the left, above 90 to the right. The k-th set
point of an image (segment k, bottom = 1) drives the k-th step after the
capture. One step:

1. ``theta = s - 90``, limited to ``+-max_step_angle_deg``;
2. how theta becomes a step depends on ``set_point_mode``:

   ``"lateral"`` (default; the paper's Fig. 5, "the set point of AUV has a
   certain amount (Delta X) to the right")
       the set point is where, across the step's row, the vehicle should be:
       ``Delta X = (s - 90) / 90 * half_width`` to the right of the capture
       heading's axis, where ``half_width`` is half the seabed width the
       camera sees on that row (``CameraModel.ground_half_width_m``). Since a
       pinhole camera maps a seabed row linearly onto image columns, a
       perfect steering system is then the same straight line for every
       segment (``s = 180 * position``), which is what makes the per-image
       plan of five set points consistent and tunable. The step goes from
       the current position to that point (limited again to
       ``+-max_step_angle_deg``);
   ``"bearing"``
       theta is the bearing, seen from the capture position, of the point
       on the step's row where the vehicle should be; the step goes there
       from the current position;
   ``"heading"``
       theta is the step's direction of travel relative to the capture
       heading (simple, but inconsistent across the five steps of an image:
       each step starts where the last one ended, while every segment was
       seen from the capture position);
3. the travel direction ``delta = heading_capture + theta`` is limited to
   ``+-max_turn_deg_per_step`` around the previous step's direction (the
   heading at capture for the first step of an image): the turn-rate limit;
4. the vehicle advances ``step_m`` along the capture heading and
   ``step_m * tan(theta)`` to its right, so the k-th step of an image ends on
   the k-th row ``k * step_m`` ahead of the capture position, the row image
   segment k looks at (the paper's 22.5 cm rows);
5. actuator noise (seeded) rotates the step by ``N(0, noise_angle_deg)`` and
   scales it by ``1 + N(0, noise_step_frac)``; the water current adds
   ``current_m_per_step``;
6. the heading becomes the step's travel direction, so at the next capture
   the vehicle looks along the direction it last moved (bends can be
   followed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipetrack import _checks
from pipetrack.errors import ConfigError
from pipetrack.sim.scenario import VehicleSpec

__all__ = ["Pose", "StepMotion", "execute_step", "wrap_deg"]


def wrap_deg(angle_deg: float) -> float:
    """Wrap an angle into ``(-180, 180]``."""
    a = (angle_deg + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a


@dataclass(frozen=True)
class Pose:
    """Vehicle pose on the seabed plane.

    Attributes
    ----------
    x_m, y_m
        Position (x across the envelope, y along it).
    heading_deg
        0 = +y, positive turns right (towards +x), in ``(-180, 180]``.
    """

    x_m: float
    y_m: float
    heading_deg: float

    def mirrored(self, width_m: float) -> Pose:
        """The mirror image about ``x = width_m / 2``."""
        return Pose(width_m - self.x_m, self.y_m, wrap_deg(-self.heading_deg))


@dataclass(frozen=True)
class StepMotion:
    """The outcome of executing one set point.

    Attributes
    ----------
    pose
        Pose after the step (heading = travel direction).
    theta_deg
        Applied direction relative to the capture heading, after the limits.
    limited
        Whether a step-angle or turn-rate limit cut the command.
    length_m
        Length of the step actually travelled.
    """

    pose: Pose
    theta_deg: float
    limited: bool
    length_m: float


def execute_step(
    pose: Pose,
    set_point: float,
    *,
    capture_heading_deg: float,
    previous_direction_deg: float,
    spec: VehicleSpec,
    rng: np.random.Generator | None = None,
    noise_sign: float = 1.0,
    capture_pose: Pose | None = None,
    row: int = 1,
    row_half_width_m: float | None = None,
    planned_direction_deg: float | None = None,
) -> StepMotion:
    """Move the vehicle by one step for one set point.

    Parameters
    ----------
    pose
        Pose before the step.
    set_point
        Commanded direction, ``[0, 180]``, 90 = straight (values outside are
        clipped by the step-angle limit).
    capture_heading_deg
        Heading when the image behind this set point was captured.
    previous_direction_deg
        Travel direction of the previous step (turn-rate limit).
    spec
        Step length, limits, current and noise.
    rng
        Source of actuator noise (needed only when the spec has noise).
    noise_sign
        -1 mirrors the angular noise (used by mirrored scenarios, so that a
        mirrored mission with the same seed is the exact mirror image).
    capture_pose
        Where the image was captured; needed by ``set_point_mode="bearing"``.
    row
        Which step of the image this is (1 = first), for ``"bearing"`` and
        ``"lateral"``.
    row_half_width_m
        Half the seabed width seen on this step's row, for ``"lateral"``.
    planned_direction_deg
        The step's direction relative to the capture heading as the
        ``"plan"`` guidance planned it (:mod:`pipetrack.sim.guidance`); it
        replaces step 2 (the set point is then only recorded); the limits
        and the noise apply as usual.

    Returns
    -------
    StepMotion
    """
    cmd = float(set_point) - 90.0
    cmd = cmd if math.isfinite(cmd) else 0.0
    lim = spec.max_step_angle_deg
    theta = min(max(cmd, -lim), lim)
    limited = theta != cmd
    psi = math.radians(capture_heading_deg)
    fx, fy = math.sin(psi), math.cos(psi)  # forward
    rx, ry = math.cos(psi), -math.sin(psi)  # right
    if planned_direction_deg is not None:
        theta = min(max(float(planned_direction_deg), -lim), lim)
    elif spec.set_point_mode in ("bearing", "lateral"):
        theta = _toward_target_deg(
            pose, capture_pose, cmd, theta, (rx, ry), spec, row, row_half_width_m
        )
    direction = capture_heading_deg + theta
    if abs(wrap_deg(direction - previous_direction_deg)) > spec.max_turn_deg_per_step:
        theta = _turn_limited_deg(direction, previous_direction_deg, capture_heading_deg, spec)
        direction = capture_heading_deg + theta
        limited = True
    lateral = spec.step_m * math.tan(math.radians(theta))
    mx, my = spec.step_m * fx + lateral * rx, spec.step_m * fy + lateral * ry
    mx, my, direction = _with_noise(mx, my, direction, spec=spec, rng=rng, sign=noise_sign)
    length = math.hypot(mx, my)
    new = Pose(
        x_m=pose.x_m + mx + spec.current_m_per_step[0],
        y_m=pose.y_m + my + spec.current_m_per_step[1],
        heading_deg=wrap_deg(direction),
    )
    return StepMotion(pose=new, theta_deg=theta, limited=limited, length_m=length)


def _toward_target_deg(
    pose: Pose,
    capture_pose: Pose | None,
    cmd: float,
    theta: float,
    right: tuple[float, float],
    spec: VehicleSpec,
    row: int,
    row_half_width_m: float | None,
) -> float:
    """The step angle toward the target that ``"bearing"`` / ``"lateral"`` set points name."""
    if capture_pose is None:
        raise ConfigError(
            f"execute_step: set_point_mode {spec.set_point_mode!r} needs capture_pose"
        )
    lim = spec.max_step_angle_deg
    rx, ry = right
    if spec.set_point_mode == "lateral":
        row_half_width_m = _checks.number(
            "execute_step: row_half_width_m",
            row_half_width_m,
            low=0,
            low_open=True,
            expected="a number > 0 with set_point_mode 'lateral'",
        )
        # the target across row `row`: a fraction of the half-width seen there
        target_lat = (min(max(cmd, -90.0), 90.0) / 90.0) * row_half_width_m
    else:
        # the target on row `row` seen at bearing theta from the capture point
        target_lat = row * spec.step_m * math.tan(math.radians(theta))
    # the step goes there from the current position
    lat_now = (pose.x_m - capture_pose.x_m) * rx + (pose.y_m - capture_pose.y_m) * ry
    theta = math.degrees(math.atan2(target_lat - lat_now, spec.step_m))
    return min(max(theta, -lim), lim)


def _turn_limited_deg(
    direction: float, previous_direction_deg: float, capture_heading_deg: float, spec: VehicleSpec
) -> float:
    """The step angle after the turn-rate limit (then the step-angle limit)."""
    lim = spec.max_step_angle_deg
    rel = wrap_deg(direction - previous_direction_deg)
    limited = previous_direction_deg + math.copysign(spec.max_turn_deg_per_step, rel)
    return min(max(wrap_deg(limited - capture_heading_deg), -lim), lim)


def _with_noise(
    mx: float,
    my: float,
    direction: float,
    *,
    spec: VehicleSpec,
    rng: np.random.Generator | None,
    sign: float,
) -> tuple[float, float, float]:
    """The step ``(mx, my)`` and its direction after actuator noise (angle, then length)."""
    if rng is None or not (spec.noise_angle_deg > 0 or spec.noise_step_frac > 0):
        return mx, my, direction
    da = (
        sign * math.radians(float(rng.normal(0.0, spec.noise_angle_deg)))
        if spec.noise_angle_deg
        else 0.0
    )
    scale = 1.0 + (float(rng.normal(0.0, spec.noise_step_frac)) if spec.noise_step_frac else 0.0)
    c, s = math.cos(da), math.sin(da)
    # rotating clockwise (to the right) by da in the (x, y) plane
    mx, my = scale * (c * mx + s * my), scale * (-s * mx + c * my)
    return mx, my, direction + math.degrees(da)
