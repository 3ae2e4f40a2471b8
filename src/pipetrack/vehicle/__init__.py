"""Drive a real vehicle: ArduSub over MAVLink (``pipetrack follow``; docs/vehicle.md).

:class:`Vehicle` is the connection (start-up, heartbeats, parameters, mode,
arming), :class:`CommandStreamer` sends MANUAL_CONTROL at a fixed rate from
the newest decision, :func:`command_for` is the documented set point ->
stick mapping, :func:`follow` runs an analysis and drives the vehicle with
it, and :mod:`pipetrack.vehicle.mock` is a mock ArduSub autopilot for tests;
:mod:`pipetrack.vehicle.simulated` puts the simulator behind the same
protocol (``pipetrack vehicle-sim``).

pymavlink (the ``[mavlink]`` extra) is imported only when a connection is
opened, never by ``import pipetrack.vehicle``.
"""

from pipetrack.vehicle.ardusub import MODES, RcChannels, rc_channels_from_manual_control
from pipetrack.vehicle.command import (
    NEUTRAL,
    CommandMapping,
    CommandPolicy,
    ManualControl,
    command_for,
    yaw_from_set_point,
)
from pipetrack.vehicle.connection import FAILSAFE_PARAMS, Vehicle, VehicleInfo
from pipetrack.vehicle.streamer import CommandStreamer, Sent, StreamStats

__all__ = [
    "FAILSAFE_PARAMS",
    "MODES",
    "NEUTRAL",
    "CommandMapping",
    "CommandPolicy",
    "CommandStreamer",
    "ManualControl",
    "RcChannels",
    "Sent",
    "StreamStats",
    "Vehicle",
    "VehicleInfo",
    "command_for",
    "rc_channels_from_manual_control",
    "yaw_from_set_point",
]
