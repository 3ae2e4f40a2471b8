"""The set point -> MANUAL_CONTROL mapping (docs/vehicle.md, *The command*); ArduSub scaling."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.vehicle import (
    NEUTRAL,
    CommandMapping,
    CommandPolicy,
    ManualControl,
    command_for,
    rc_channels_from_manual_control,
    yaw_from_set_point,
)

set_points = st.floats(min_value=0.0, max_value=180.0, allow_nan=False)
gains = st.floats(min_value=0.05, max_value=5.0, allow_nan=False)


@given(s=set_points, gain=gains)
def test_yaw_sign_matches_the_pipe_side(s: float, gain: float) -> None:
    # the issue: r = gain x (s - 90) / 90 x 1000, > 90 (pipe to the right) yaws right
    r = yaw_from_set_point(s, gain=gain)
    exact = gain * (s - 90.0) / 90.0 * 1000.0
    assert -1000 <= r <= 1000
    if exact >= 0.5:
        assert r > 0
    elif exact <= -0.5:
        assert r < 0
    if abs(exact) <= 1000:
        assert abs(r - exact) <= 0.5


def test_yaw_formula_values() -> None:
    assert yaw_from_set_point(90.0, gain=1.0) == 0
    assert yaw_from_set_point(180.0, gain=1.0) == 1000
    assert yaw_from_set_point(0.0, gain=1.0) == -1000
    assert yaw_from_set_point(135.0, gain=0.5) == 250
    assert yaw_from_set_point(180.0, gain=3.0) == 1000  # clipped


@given(s=st.lists(set_points, min_size=5, max_size=5), forward=st.integers(0, 1000))
def test_tracking_moves_forward_holds_depth_and_yaws_to_the_pipe(
    s: list[float], forward: int
) -> None:
    mapping = CommandMapping(forward=forward)
    cmd = command_for(s, mode="track", status="found", images_lost=0, mapping=mapping)
    assert (cmd.x, cmd.y, cmd.z, cmd.reason) == (forward, 0, 500, "track")
    assert cmd.r == yaw_from_set_point(s[0], gain=1.0)


def test_lookahead_blends_the_first_steps() -> None:
    mapping = CommandMapping(lookahead_steps=3)
    cmd = command_for([90, 120, 150, 0, 0], mode="track", status="found", mapping=mapping)
    assert cmd.r == yaw_from_set_point(120.0, gain=1.0)


@pytest.mark.parametrize(
    ("mode", "status", "images_lost", "reason"),
    [
        ("hold", "lost", 1, "lost"),
        ("search", "lost", 1, "lost"),  # the first image without the pipe is always neutral
        ("hold", "lost", 2, "hold"),
        ("track", "lost", 0, "lost"),
        ("track", "error", 0, "error"),
    ],
)
def test_lost_pipe_is_neutral(mode: str, status: str, images_lost: int, reason: str) -> None:
    cmd = command_for([150.0] * 5, mode=mode, status=status, images_lost=images_lost)
    assert cmd.neutral
    assert cmd.reason == reason


def test_search_yaws_towards_the_search_side_while_moving_on() -> None:
    right = command_for([120.0] * 5, mode="search", status="lost", images_lost=3)
    left = command_for([60.0] * 5, mode="search", status="lost", images_lost=3)
    assert right.reason == left.reason == "search"
    assert right.x == left.x == 500
    in_place = CommandMapping(search_forward=0)
    assert (
        command_for([120.0] * 5, mode="search", status="lost", images_lost=3, mapping=in_place).x
        == 0
    )
    assert right.z == 500
    assert right.r > 0 > left.r


def test_low_confidence_for_too_long_is_lost() -> None:
    policy = CommandPolicy(CommandMapping(low_confidence_limit_s=1.0))
    kw = {"mode": "track", "images_lost": 0}
    assert policy.command([120.0] * 5, status="low_confidence", timestamp_s=0.0, **kw).r > 0
    assert policy.command([120.0] * 5, status="low_confidence", timestamp_s=0.9, **kw).r > 0
    assert policy.command([120.0] * 5, status="low_confidence", timestamp_s=1.2, **kw).neutral
    # a found frame breaks the run of low confidence
    assert policy.command([120.0] * 5, status="found", timestamp_s=1.3, **kw).r > 0
    assert policy.command([120.0] * 5, status="low_confidence", timestamp_s=1.4, **kw).r > 0


def test_neutral_and_bounds() -> None:
    assert NEUTRAL.neutral
    assert (NEUTRAL.x, NEUTRAL.y, NEUTRAL.z, NEUTRAL.r) == (0, 0, 500, 0)
    with pytest.raises(ConfigError, match=r"ManualControl\.r"):
        ManualControl(r=1001)
    with pytest.raises(ConfigError, match=r"ManualControl\.z"):
        ManualControl(z=-1)
    with pytest.raises(ConfigError, match="gain"):
        CommandMapping(gain=0.0)
    with pytest.raises(ConfigError, match="lookahead_steps"):
        CommandMapping(lookahead_steps=6)


def test_ardusub_stick_scaling() -> None:
    # ArduSub/joystick.cpp transform_manual_control_to_rc_override, gain 0.5 (JS_GAIN_DEFAULT):
    # rpyScale = 0.4 * gain = 0.2, throttleScale = 0.8 * gain = 0.4, throttleBase = 1300
    neutral = rc_channels_from_manual_control(x=0, y=0, z=500, r=0)
    assert neutral.as_tuple() == (1500, 1500, 1500, 1500, 1500, 1500)
    rc = rc_channels_from_manual_control(x=500, y=-1000, z=1000, r=300)
    assert (rc.forward, rc.lateral, rc.throttle, rc.yaw) == (1600, 1300, 1700, 1560)
    full = rc_channels_from_manual_control(x=1000, y=0, z=0, r=-1000, gain=1.0)
    assert (full.forward, full.throttle, full.yaw) == (1900, 1100, 1100)  # constrained


@given(r=st.integers(-1000, 1000))
def test_rc_yaw_is_monotonic_and_centred(r: int) -> None:
    yaw = rc_channels_from_manual_control(x=0, y=0, z=500, r=r).yaw
    assert 1100 <= yaw <= 1900
    assert (yaw > 1500) <= (r > 0)
    assert (yaw < 1500) <= (r < 0)
    assert abs(yaw - 1500) <= abs(r) * 0.2 + 1  # C++ truncates 1499.8 to 1499
    assert abs(yaw - 1500) >= abs(r) * 0.2 - 1
