"""ArduSub's side of the protocol: ids, mode numbers, parameters and stick scaling.

Plain constants and pure functions (no pymavlink), from ArduSub's source
(``ArduSub/mode.h``, ``ArduSub/joystick.cpp``, ``ArduSub/failsafe.cpp``,
``ArduSub/GCS_Mavlink.cpp``) and the MAVLink common message set; see
``docs/vehicle.md`` for what each means on a vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ARM_COMMAND",
    "COMPANION_COMPONENT",
    "DEFAULT_PARAMS",
    "DO_SET_MODE_COMMAND",
    "GCS_SYSTEM",
    "MAV_AUTOPILOT_ARDUPILOTMEGA",
    "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED",
    "MAV_MODE_FLAG_SAFETY_ARMED",
    "MAV_TYPE_GCS",
    "MAV_TYPE_SUBMARINE",
    "MODES",
    "MODES_NEEDING_POSITION",
    "SET_MODE_MESSAGE_ID",
    "VEHICLE_COMPONENT",
    "VEHICLE_SYSTEM",
    "RcChannels",
    "mode_name",
    "rc_channels_from_manual_control",
]

#: The system id ArduSub accepts pilot input from by default (``MAV_GCS_SYSID``,
#: formerly ``SYSID_MYGCS``): MANUAL_CONTROL from any other id is dropped.
GCS_SYSTEM = 255
#: MAV_COMP_ID_MISSIONPLANNER, the component id BlueOS' and QGroundControl's
#: examples use for a program that drives the vehicle.
COMPANION_COMPONENT = 191
#: The vehicle's own system and component (``MAV_SYSID`` = 1, the autopilot).
VEHICLE_SYSTEM = 1
VEHICLE_COMPONENT = 1

#: MAV_TYPE and MAV_AUTOPILOT values of an ArduSub heartbeat, and of a GCS's.
MAV_TYPE_SUBMARINE = 12
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_INVALID = 8
#: HEARTBEAT.base_mode bits.
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128

#: MAV_CMD_DO_SET_MODE (acked with 176) and MAV_CMD_COMPONENT_ARM_DISARM.
DO_SET_MODE_COMMAND = 176
ARM_COMMAND = 400
#: ArduPilot acks a SET_MODE message with a COMMAND_ACK whose command is the
#: message id, 11.
SET_MODE_MESSAGE_ID = 11

#: ArduSub's flight modes (``HEARTBEAT.custom_mode``), from ``ArduSub/mode.h``.
MODES: dict[str, int] = {
    "stabilize": 0,
    "acro": 1,
    "alt_hold": 2,
    "auto": 3,
    "guided": 4,
    "circle": 7,
    "surface": 9,
    "poshold": 16,
    "manual": 19,
    "motor_detect": 20,
    "surftrak": 21,
}
#: Modes that need a position estimate (``requires_GPS()``): refused without one.
MODES_NEEDING_POSITION = frozenset({"auto", "guided", "circle", "poshold"})

#: ArduSub's defaults for the parameters pipetrack reads (ArduSub/Parameters.cpp):
#: FS_PILOT_INPUT 2 = disarm, FS_GCS_ENABLE 2 = disarm (1 warns only, 3 depth
#: hold, 4 surface).
DEFAULT_PARAMS: dict[str, float] = {
    "MAV_GCS_SYSID": 255.0,
    "FS_PILOT_INPUT": 2.0,
    "FS_PILOT_TIMEOUT": 3.0,
    "FS_GCS_ENABLE": 2.0,
    "FS_GCS_TIMEOUT": 5.0,
    "JS_GAIN_DEFAULT": 0.5,
    "JS_THR_GAIN": 1.0,
}


def mode_name(number: int) -> str:
    """The name of an ArduSub mode number (``"mode 42"`` for an unknown one)."""
    for name, value in MODES.items():
        if value == number:
            return name
    return f"mode {number}"


@dataclass(frozen=True, slots=True)
class RcChannels:
    """The RC overrides ArduSub makes of one MANUAL_CONTROL message (PWM, microseconds).

    Attributes
    ----------
    pitch, roll, throttle, yaw, forward, lateral
        Channels 1 to 6 of ArduSub's default RCMAP.
    """

    pitch: int
    roll: int
    throttle: int
    yaw: int
    forward: int
    lateral: int

    def as_tuple(self) -> tuple[int, int, int, int, int, int]:
        """Channels 1..6 in order."""
        return (self.pitch, self.roll, self.throttle, self.yaw, self.forward, self.lateral)


def _clamp_pwm(value: float) -> int:
    # constrain_int16(value, 1100, 1900) of an expression C++ truncates to int16
    return max(1100, min(1900, int(value)))


def rc_channels_from_manual_control(
    *, x: int, y: int, z: int, r: int, gain: float = 0.5, throttle_gain: float = 1.0
) -> RcChannels:
    """ArduSub's stick scaling: MANUAL_CONTROL to RC channel PWM.

    ``Sub::transform_manual_control_to_rc_override`` (``ArduSub/joystick.cpp``):
    roll, pitch, yaw, forward and lateral are ``1500 + v * 0.4 * gain``, the
    throttle ``1500 - 500 * s + z * s`` with ``s = 0.8 * gain * throttle_gain``,
    each constrained to 1100..1900 (no trims, no input hold, no buttons).

    Parameters
    ----------
    x, y, z, r
        Forward, lateral (-1000..1000), vertical (0..1000, 500 neutral), yaw.
    gain
        The pilot gain (``JS_GAIN_DEFAULT``, 0.5 by default).
    throttle_gain
        ``JS_THR_GAIN`` (1.0 by default).

    Returns
    -------
    RcChannels
    """
    rpy_scale = 0.4 * gain
    throttle_scale = 0.8 * gain * throttle_gain
    throttle_base = int(1500 - 500 * throttle_scale)
    return RcChannels(
        pitch=1500,
        roll=1500,
        throttle=_clamp_pwm(z * throttle_scale + throttle_base),
        yaw=_clamp_pwm(r * rpy_scale + 1500),
        forward=_clamp_pwm(x * rpy_scale + 1500),
        lateral=_clamp_pwm(y * rpy_scale + 1500),
    )
