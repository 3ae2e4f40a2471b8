"""A mock ArduSub autopilot over MAVLink, for tests and the simulated vehicle.

:class:`MockArduSub` listens where ArduSub's router would (a UDP server
endpoint, ``udpin:127.0.0.1:PORT``; port 0 picks a free one) and follows the
rules of ArduSub's source that pipetrack relies on:

- a HEARTBEAT at 1 Hz as system 1, component 1, type SUBMARINE, autopilot
  ARDUPILOTMEGA, the mode in ``custom_mode`` and the armed bit in
  ``base_mode``, sent only once a client has been heard (UDP server);
- MANUAL_CONTROL is taken only from the system id ``MAV_GCS_SYSID`` and when
  its ``target`` is the vehicle (``ArduSub/GCS_Mavlink.cpp``); each one
  counts as pilot input and as GCS traffic, and sets the RC overrides with
  ArduSub's stick scaling (:func:`~pipetrack.vehicle.ardusub.rc_channels_from_manual_control`),
  which RC_CHANNELS echoes;
- modes by COMMAND_LONG MAV_CMD_DO_SET_MODE (acked with 176) or SET_MODE
  (acked with 11); AUTO, GUIDED, CIRCLE and POSHOLD need a position estimate
  and are refused without one (``requires_GPS()``);
- arming by MAV_CMD_COMPONENT_ARM_DISARM (400), acked, with a STATUSTEXT;
- the pilot-input failsafe (``ArduSub/failsafe.cpp``): no pilot input for
  ``FS_PILOT_TIMEOUT`` s -> "Lost manual control", neutral sticks and, with
  ``FS_PILOT_INPUT`` = 2, disarm; once per loss;
- the GCS failsafe: once a GCS has been seen, no traffic from
  ``MAV_GCS_SYSID`` for ``FS_GCS_TIMEOUT`` s while armed -> the
  ``FS_GCS_ENABLE`` action (2 disarm, 3 ALT_HOLD, 4 SURFACE; 1 warns only);
- parameters by PARAM_REQUEST_READ / PARAM_REQUEST_LIST / PARAM_SET.

Not modelled: real thrusters, buttons, trims, input hold, other failsafes.
(Real ArduSub skips the pilot-input failsafe in SITL; the mock models the
vehicle.)
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pipetrack.io.closing import Closing
from pipetrack.vehicle import ardusub
from pipetrack.vehicle._mavlink import mavutil, open_link

__all__ = ["MockArduSub", "Sticks"]

_MAV_STATE_STANDBY = 3
_MAV_STATE_ACTIVE = 4
_MAV_STATE_CRITICAL = 5
_MAV_SEVERITY_CRITICAL = 2
_MAV_SEVERITY_WARNING = 4
_MAV_SEVERITY_INFO = 6
_MAV_RESULT_ACCEPTED = 0
_MAV_RESULT_UNSUPPORTED = 3
_MAV_RESULT_FAILED = 4
_MAV_PARAM_TYPE_REAL32 = 9


@dataclass(frozen=True, slots=True)
class Sticks:
    """The pilot input the mock holds (MANUAL_CONTROL units) and its RC channels."""

    x: int = 0
    y: int = 0
    z: int = 500
    r: int = 0
    rc: ardusub.RcChannels = field(
        default_factory=lambda: ardusub.rc_channels_from_manual_control(x=0, y=0, z=500, r=0)
    )

    def normalized(self) -> tuple[float, float, float, float]:
        """Forward, lateral, vertical and yaw in -1..1, from the PWM as ArduSub reads it."""
        rc = self.rc
        return (
            (rc.forward - 1500) / 400.0,
            (rc.lateral - 1500) / 400.0,
            (rc.throttle - 1500) / 400.0,
            (rc.yaw - 1500) / 400.0,
        )


class MockArduSub(Closing):
    """A mock ArduSub vehicle on a MAVLink endpoint (see the module's docstring).

    Parameters
    ----------
    url
        Where to listen; ``udpin:127.0.0.1:0`` takes a free port (:attr:`port`).
    system, component
        The vehicle's ids.
    params
        Parameters that differ from :data:`~pipetrack.vehicle.ardusub.DEFAULT_PARAMS`.
    has_position
        Whether a position estimate exists (GUIDED, POSHOLD, ... allowed).
    mode
        The start mode (ArduSub starts in MANUAL).
    rc_rate_hz
        RC_CHANNELS rate.
    """

    def __init__(
        self,
        url: str = "udpin:127.0.0.1:0",
        *,
        system: int = ardusub.VEHICLE_SYSTEM,
        component: int = ardusub.VEHICLE_COMPONENT,
        params: Mapping[str, float] | None = None,
        has_position: bool = False,
        mode: str = "manual",
        rc_rate_hz: float = 4.0,
    ) -> None:
        self.system = system
        self.component = component
        self.params: dict[str, float] = dict(ardusub.DEFAULT_PARAMS)
        self.params.update(params or {})
        self.has_position = has_position
        self.rc_rate_hz = rc_rate_hz
        self._link: Any = open_link(url, source_system=system, source_component=component)
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._silent = threading.Event()
        self.mode_number = ardusub.MODES[mode]
        self.armed = False
        self.sticks = Sticks()
        self.manual_controls = 0
        self.moving_manual_controls = 0
        self.dropped_manual_controls = 0
        self.events: list[tuple[float, str]] = []
        self.received: list[tuple[float, str, int, int]] = []
        self._client_heard = False
        self._pilot_input_s = time.monotonic()
        self._gcs_seen_s: float | None = None
        self.failsafe_pilot = False
        self.failsafe_gcs = False
        self._last_gcs_warn_s = -1e9
        self._thread = threading.Thread(
            target=self._run, name="pipetrack-mock-ardusub", daemon=True
        )
        mu = mavutil()
        # a topside GCS behind the vehicle's router (QGroundControl: 255/190), for --require-gcs
        self._topside: Any = mu.mavlink.MAVLink(self._link, srcSystem=255, srcComponent=190)
        self._topside_on = threading.Event()

    # -- control of the mock --------------------------------------------------------
    @property
    def port(self) -> int:
        """The UDP or TCP port the mock listens on."""
        return int(self._link.port.getsockname()[1])

    @property
    def mode(self) -> str:
        """The current mode's name."""
        return ardusub.mode_name(self.mode_number)

    def start(self) -> MockArduSub:
        """Start serving. Returns ``self``."""
        self._thread.start()
        return self

    def go_silent(self, silent: bool = True) -> None:
        """Stop (or resume) sending anything, as a vehicle whose link died."""
        if silent:
            self._silent.set()
        else:
            self._silent.clear()

    def relay_topside(self, on: bool = True) -> None:
        """Relay (or stop relaying) a topside GCS's 1 Hz heartbeat (255/190) to the client."""
        if on:
            self._topside_on.set()
        else:
            self._topside_on.clear()

    def _event(self, text: str) -> None:
        self.events.append((time.monotonic(), text))

    def event_names(self) -> list[str]:
        """The events so far, in order (``"armed"``, ``"mode alt_hold"``, ...)."""
        with self._lock:
            return [text for _, text in self.events]

    # -- sending ------------------------------------------------------------------------
    def _send(self, fn: Any, *args: Any) -> None:
        if self._silent.is_set() or not self._client_heard:
            return
        with contextlib.suppress(OSError):
            fn(*args)

    def _statustext(self, severity: int, text: str) -> None:
        self._send(self._link.mav.statustext_send, severity, text.encode("ascii")[:50])

    def _ack(self, command: int, result: int) -> None:
        self._send(self._link.mav.command_ack_send, command, result)

    def _heartbeat(self) -> None:
        base = ardusub.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= ardusub.MAV_MODE_FLAG_SAFETY_ARMED
        state = _MAV_STATE_ACTIVE if self.armed else _MAV_STATE_STANDBY
        if self.failsafe_pilot or self.failsafe_gcs:
            state = _MAV_STATE_CRITICAL
        self._send(
            self._link.mav.heartbeat_send,
            ardusub.MAV_TYPE_SUBMARINE,
            ardusub.MAV_AUTOPILOT_ARDUPILOTMEGA,
            base,
            self.mode_number,
            state,
        )

    def _rc_channels(self) -> None:
        ch = list(self.sticks.rc.as_tuple()) + [1500, 1500, 1100, 1100, 1100] + [0] * 7
        self._send(
            self._link.mav.rc_channels_send,
            int(time.monotonic() * 1000) & 0xFFFFFFFF,
            11,
            *ch,
            255,
        )

    def _param_value(self, name: str) -> None:
        names = sorted(self.params)
        self._send(
            self._link.mav.param_value_send,
            name.encode("ascii"),
            float(self.params[name]),
            _MAV_PARAM_TYPE_REAL32,
            len(names),
            names.index(name),
        )

    # -- the loop -------------------------------------------------------------------------
    def _run(self) -> None:
        next_hb = next_rc = time.monotonic()
        while not self._stop.is_set():
            try:
                msg = self._link.recv_match(blocking=True, timeout=0.02)
            except (OSError, ValueError):
                msg = None
            now = time.monotonic()
            with self._lock:
                if msg is not None and not self._silent.is_set():
                    self._handle(msg, now)
                self._check_failsafes(now)
                if now >= next_hb:
                    self._heartbeat()
                    if self._topside_on.is_set():
                        self._send(
                            self._topside.heartbeat_send,
                            ardusub.MAV_TYPE_GCS,
                            ardusub.MAV_AUTOPILOT_INVALID,
                            0,
                            0,
                            0,
                        )
                    next_hb = now + 1.0
                if now >= next_rc:
                    self._rc_channels()
                    next_rc = now + 1.0 / self.rc_rate_hz

    def _from_gcs(self, msg: Any) -> bool:
        return bool(msg.get_srcSystem() == int(self.params["MAV_GCS_SYSID"]))

    def _handle(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        self._client_heard = True
        self.received.append((now, kind, msg.get_srcSystem(), msg.get_srcComponent()))
        if kind == "HEARTBEAT":
            if self._from_gcs(msg):
                self._gcs_seen_s = now
        elif kind == "MANUAL_CONTROL":
            if not self._from_gcs(msg) or msg.target != self.system:
                self.dropped_manual_controls += 1  # "Only accept control from our gcs"
                return
            self._pilot_input_s = now
            self._gcs_seen_s = now  # MANUAL_CONTROL counts as a heartbeat from the GCS
            self.manual_controls += 1
            if (msg.x, msg.y, msg.z, msg.r) != (0, 0, 500, 0):
                self.moving_manual_controls += 1
            self.sticks = Sticks(
                msg.x,
                msg.y,
                msg.z,
                msg.r,
                ardusub.rc_channels_from_manual_control(
                    x=msg.x,
                    y=msg.y,
                    z=msg.z,
                    r=msg.r,
                    gain=self.params["JS_GAIN_DEFAULT"],
                    throttle_gain=self.params["JS_THR_GAIN"],
                ),
            )
        elif kind == "COMMAND_LONG":
            if msg.target_system != self.system:
                return
            self._command(int(msg.command), msg)
        elif kind == "SET_MODE":
            if msg.target_system != self.system:
                return
            ok = bool(msg.base_mode & ardusub.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and (
                self._set_mode(int(msg.custom_mode))
            )
            self._ack(
                ardusub.SET_MODE_MESSAGE_ID, _MAV_RESULT_ACCEPTED if ok else _MAV_RESULT_FAILED
            )
        elif kind == "PARAM_REQUEST_READ":
            name = _text(msg.param_id)
            if name in self.params:
                self._param_value(name)
        elif kind == "PARAM_REQUEST_LIST":
            for name in sorted(self.params):
                self._param_value(name)
        elif kind == "PARAM_SET":
            name = _text(msg.param_id)
            if name in self.params:
                self.params[name] = float(msg.param_value)
                self._param_value(name)

    def _set_mode(self, number: int) -> bool:
        name = ardusub.mode_name(number)
        if name not in ardusub.MODES:
            return False
        if name in ardusub.MODES_NEEDING_POSITION and not self.has_position:
            self._statustext(_MAV_SEVERITY_WARNING, f"{name.upper()} requires position")
            self._event(f"refused mode {name}")
            return False
        self.mode_number = number
        self._event(f"mode {name}")
        return True

    def _command(self, command: int, msg: Any) -> None:
        if command == ardusub.DO_SET_MODE_COMMAND:
            ok = bool(int(msg.param1) & ardusub.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and (
                self._set_mode(int(msg.param2))
            )
            self._ack(command, _MAV_RESULT_ACCEPTED if ok else _MAV_RESULT_FAILED)
        elif command == ardusub.ARM_COMMAND:
            arm = msg.param1 == 1.0
            if arm != self.armed:
                self.armed = arm
                self._event("armed" if arm else "disarmed")
                self._statustext(
                    _MAV_SEVERITY_INFO, "Arming motors" if arm else "Disarming motors"
                )
            self._ack(command, _MAV_RESULT_ACCEPTED)
            self._heartbeat()
        else:
            self._ack(command, _MAV_RESULT_UNSUPPORTED)

    def _disarm(self, why: str) -> None:
        if self.armed:
            self.armed = False
            self._event(f"disarmed: {why}")
            self._heartbeat()

    def _check_failsafes(self, now: float) -> None:
        # pilot input (Sub::failsafe_pilot_input_check)
        if self.params["FS_PILOT_INPUT"] != 0:
            if now < self._pilot_input_s + self.params["FS_PILOT_TIMEOUT"]:
                self.failsafe_pilot = False
            elif not self.failsafe_pilot:
                self.failsafe_pilot = True
                self._statustext(_MAV_SEVERITY_CRITICAL, "Lost manual control")
                self._event("failsafe pilot input")
                self.sticks = Sticks()
                if self.params["FS_PILOT_INPUT"] == 2:
                    self._disarm("pilot input failsafe")
        # GCS (Sub::failsafe_gcs_check)
        action = int(self.params["FS_GCS_ENABLE"])
        if action == 0 or self._gcs_seen_s is None:
            return
        if now - self._gcs_seen_s < self.params["FS_GCS_TIMEOUT"]:
            self.failsafe_gcs = False
            return
        if now - self._last_gcs_warn_s > 30.0:
            self._last_gcs_warn_s = now
            gcs = int(self.params["MAV_GCS_SYSID"])
            self._statustext(_MAV_SEVERITY_WARNING, f"MYGCS: {gcs}, heartbeat lost")
        if self.failsafe_gcs or not self.armed:
            return
        self.failsafe_gcs = True
        self._event("failsafe gcs")
        if action == 2:
            self._disarm("gcs failsafe")
        elif action == 3:
            self.mode_number = ardusub.MODES["alt_hold"]
        elif action == 4:
            self.mode_number = ardusub.MODES["surface"]

    def close(self) -> None:
        """Stop serving and close the endpoint (idempotent)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        with contextlib.suppress(OSError):
            self._link.close()


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        value = value.decode("ascii", "replace")
    return str(value).rstrip("\x00")
