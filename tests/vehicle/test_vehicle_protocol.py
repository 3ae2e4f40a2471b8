"""The start-up and commands of :class:`pipetrack.vehicle.Vehicle` against the mock ArduSub.

Over loopback UDP only. The rules come from the issue and ArduSub's source
(GCS_Mavlink.cpp, failsafe.cpp, joystick.cpp, mode.h); the tests check
order, ids, signs and transitions, never timings tighter than the failsafes'.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from conftest import wait_for

from pipetrack.errors import VehicleLostError, VehicleRefusedError
from pipetrack.vehicle import CommandStreamer, ManualControl, Vehicle
from pipetrack.vehicle.mock import MockArduSub

Connect = Callable[..., Vehicle]
MakeMock = Callable[..., MockArduSub]


@pytest.fixture
def raw() -> Iterator[Callable[..., Any]]:
    """Plain pymavlink clients of the mock (closed after the test)."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    made: list[Any] = []

    def make(mock: MockArduSub, *, system: int, component: int = 191) -> Any:
        link = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{mock.port}", source_system=system, source_component=component
        )
        made.append(link)
        return link

    yield make
    for link in made:
        link.close()


def test_startup_sends_a_heartbeat_first_as_255_191(mock: MockArduSub, connect: Connect) -> None:
    vehicle = connect(mock)
    info = vehicle.start(timeout_s=20)
    first = mock.received[0]
    assert first[1:] == ("HEARTBEAT", 255, 191)
    assert (info.system, info.component, info.mav_type, info.autopilot) == (1, 1, 12, 3)
    assert info.params["FS_PILOT_TIMEOUT"] == 3.0
    assert info.params["FS_GCS_TIMEOUT"] == 5.0
    assert info.params["MAV_GCS_SYSID"] == 255.0
    assert not mock.armed
    assert not vehicle.armed


def test_heartbeats_keep_coming_at_about_1_hz(mock: MockArduSub, connect: Connect) -> None:
    vehicle = connect(mock)
    vehicle.start(timeout_s=20)
    wait_for(lambda: vehicle.heartbeats_sent >= 3, what="3 heartbeats")
    beats = [t for t, kind, _, _ in mock.received if kind == "HEARTBEAT"]
    gaps = [b - a for a, b in itertools.pairwise(beats)]
    assert gaps
    assert min(gaps) > 0.5


def test_wrong_system_id_is_refused(make_mock: MakeMock, connect: Connect) -> None:
    mock = make_mock(system=2)
    with pytest.raises(VehicleRefusedError, match="2/1, expected 1/1"):
        connect(mock).start(timeout_s=5)


def test_gcs_sysid_other_than_ours_is_refused(make_mock: MakeMock, connect: Connect) -> None:
    mock = make_mock(params={"MAV_GCS_SYSID": 254})
    with pytest.raises(VehicleRefusedError, match="MAV_GCS_SYSID is 254"):
        connect(mock).start(timeout_s=20)


def test_no_vehicle_is_a_runtime_error(connect: Connect, make_mock: MakeMock) -> None:
    mock = make_mock()
    mock.go_silent()
    with pytest.raises(VehicleLostError, match="no ArduSub heartbeat"):
        connect(mock).start(timeout_s=1.5)


def test_modes_and_refusals(make_mock: MakeMock, connect: Connect) -> None:
    mock = make_mock()
    vehicle = connect(mock)
    vehicle.start(timeout_s=20)
    assert mock.mode == "manual"  # ArduSub starts in MANUAL
    vehicle.set_mode("alt_hold", timeout_s=20)
    assert mock.mode == vehicle.mode == "alt_hold"
    for mode in ("guided", "poshold"):  # no position estimate
        with pytest.raises(VehicleRefusedError, match="refused mode"):
            vehicle.set_mode(mode, timeout_s=20)
    assert mock.mode == "alt_hold"
    vehicle.set_mode("surftrak", timeout_s=20)
    assert mock.mode == "surftrak"
    positioned = make_mock(has_position=True)
    other = connect(positioned)
    other.start(timeout_s=20)
    other.set_mode("poshold", timeout_s=20)
    assert positioned.mode == "poshold"


def test_set_mode_message_is_acked_with_11(mock: MockArduSub, raw: Callable[..., Any]) -> None:
    link = raw(mock, system=255)
    link.mav.heartbeat_send(6, 8, 0, 0, 0)
    link.mav.set_mode_send(1, 1, 2)
    ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=20)
    assert ack is not None
    assert (ack.command, ack.result) == (11, 0)
    assert mock.mode == "alt_hold"


def test_arm_and_disarm_on_request(mock: MockArduSub, connect: Connect) -> None:
    vehicle = connect(mock)
    vehicle.start(timeout_s=20)
    vehicle.arm(timeout_s=20)
    assert mock.armed
    assert vehicle.armed
    vehicle.disarm(timeout_s=20)
    assert not mock.armed
    assert not vehicle.armed
    assert mock.event_names()[-2:] == ["armed", "disarmed"]
    assert "Arming motors" in vehicle.statustexts


def test_manual_control_from_another_system_is_dropped(
    mock: MockArduSub, raw: Callable[..., Any]
) -> None:
    intruder = raw(mock, system=254)
    intruder.mav.heartbeat_send(6, 8, 0, 0, 0)
    for _ in range(5):
        intruder.mav.manual_control_send(1, 800, 0, 500, 800, 0)
    wait_for(lambda: mock.dropped_manual_controls >= 5, what="5 dropped MANUAL_CONTROL")
    assert mock.manual_controls == 0
    assert mock.sticks.r == 0
    pilot = raw(mock, system=255)
    pilot.mav.manual_control_send(2, 800, 0, 500, 800, 0)  # wrong target
    wait_for(lambda: mock.dropped_manual_controls >= 6, what="the wrong target dropped")
    pilot.mav.manual_control_send(1, 800, 0, 500, 800, 0)
    wait_for(lambda: mock.manual_controls == 1, what="the pilot's MANUAL_CONTROL")
    assert (mock.sticks.x, mock.sticks.r) == (800, 800)


def test_rc_channels_echo_the_sticks_with_ardusub_scaling(
    mock: MockArduSub, connect: Connect
) -> None:
    vehicle = connect(mock)
    vehicle.start(timeout_s=20)
    vehicle.send_manual_control(ManualControl(x=500, r=-300, reason="track"))
    rc = wait_for(
        lambda: (m := vehicle.rc_channels) is not None and m.chan5_raw != 1500 and m,
        what="RC_CHANNELS with the sticks",
    )
    # 1500 + v * 0.4 * JS_GAIN_DEFAULT (0.5): forward 1600, yaw 1440; throttle neutral 1500
    assert (rc.chan3_raw, rc.chan4_raw, rc.chan5_raw, rc.chan6_raw) == (1500, 1440, 1600, 1500)


def test_pilot_input_failsafe_neutralises_and_disarms(
    make_mock: MakeMock, connect: Connect
) -> None:
    mock = make_mock(params={"FS_PILOT_TIMEOUT": 1.0, "FS_GCS_ENABLE": 0})
    vehicle = connect(mock)
    vehicle.start(timeout_s=20)
    streamer = CommandStreamer(vehicle.send_manual_control, rate_hz=10).start()
    streamer.update(
        ManualControl(x=400, r=200, reason="track"), captured_s=time.perf_counter() + 60
    )
    vehicle.arm(timeout_s=20)
    wait_for(lambda: mock.sticks.x == 400, what="the sticks")
    time.sleep(1.5)
    assert mock.armed  # input keeps coming: no failsafe
    streamer.stop()
    last_input = mock.received[-1][0]
    wait_for(lambda: not mock.armed, what="the pilot-input failsafe")
    disarm_t = next(t for t, e in mock.events if e == "disarmed: pilot input failsafe")
    assert disarm_t - last_input >= 1.0  # not before FS_PILOT_TIMEOUT
    assert mock.sticks.x == 0
    assert mock.sticks.r == 0
    wait_for(lambda: "Lost manual control" in vehicle.statustexts, what="the status text")


def test_gcs_failsafe_disarms_after_its_timeout(make_mock: MakeMock, connect: Connect) -> None:
    mock = make_mock(params={"FS_GCS_TIMEOUT": 1.0, "FS_PILOT_INPUT": 0})
    vehicle = connect(mock, heartbeat_hz=5.0)
    vehicle.start(timeout_s=20)
    vehicle.arm(timeout_s=20)
    time.sleep(1.5)
    assert mock.armed  # heartbeats from 255 keep the GCS failsafe off
    vehicle._stop.set()  # our heartbeat and receive threads end: the GCS goes quiet
    for thread in (vehicle._tx, vehicle._rx):
        thread.join(5)
    last = mock.received[-1][0]
    wait_for(lambda: not mock.armed, what="the GCS failsafe")
    disarm_t = next(t for t, e in mock.events if e == "disarmed: gcs failsafe")
    assert disarm_t - last >= 1.0
