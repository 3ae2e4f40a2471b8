"""A MAVLink connection to an ArduSub vehicle, as a companion computer speaks it.

:class:`Vehicle` does the start-up of docs/vehicle.md in order: it sends a
HEARTBEAT first (as system 255, component 191: a UDP server endpoint, like
BlueOS' router on 14550, answers only after it has heard from a client),
waits for the vehicle's heartbeat (type SUBMARINE, autopilot ARDUPILOTMEGA),
checks the vehicle's system id, reads the failsafe parameters and
``MAV_GCS_SYSID``, and then keeps sending heartbeats at 1 Hz on a thread of
its own while a receiving thread follows the vehicle's heartbeats (armed bit,
mode), a topside's heartbeats, acknowledgements, parameters and status texts.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from pipetrack.errors import ConfigError, VehicleLostError, VehicleRefusedError
from pipetrack.io.closing import Closing
from pipetrack.vehicle import ardusub
from pipetrack.vehicle._mavlink import open_link
from pipetrack.vehicle.command import ManualControl

__all__ = ["FAILSAFE_PARAMS", "Vehicle", "VehicleInfo"]

#: The parameters read at start-up: the failsafes and the pilot's system id.
FAILSAFE_PARAMS: tuple[str, ...] = (
    "FS_PILOT_INPUT",
    "FS_PILOT_TIMEOUT",
    "FS_GCS_ENABLE",
    "FS_GCS_TIMEOUT",
    "MAV_GCS_SYSID",
)
#: ``MAV_GCS_SYSID``'s name before ArduPilot 4.7.
_OLD_GCS_SYSID = "SYSID_MYGCS"

_MAV_RESULT = {
    0: "accepted",
    1: "temporarily rejected",
    2: "denied",
    3: "unsupported",
    4: "failed",
    5: "in progress",
    6: "cancelled",
}


@dataclass(frozen=True, slots=True)
class VehicleInfo:
    """What the vehicle said at start-up.

    Attributes
    ----------
    system, component
        Its ids.
    mav_type, autopilot
        From its heartbeat (12 = SUBMARINE, 3 = ARDUPILOTMEGA).
    params
        The parameters read (:data:`FAILSAFE_PARAMS`), by name.
    """

    system: int
    component: int
    mav_type: int
    autopilot: int
    params: dict[str, float] = field(default_factory=dict)


class Vehicle(Closing):
    """A connection to one ArduSub vehicle (see the module's docstring).

    Parameters
    ----------
    url
        A pymavlink connection string: ``udpout:127.0.0.1:14550``,
        ``tcp:127.0.0.1:5777`` (BlueOS, host network), ``udpin:0.0.0.0:14550``,
        a serial device (``/dev/ttyACM0``).
    target_system, target_component
        The vehicle's ids (1, 1).
    source_system, source_component
        Ours: 255 (the id ArduSub takes pilot input from) and 191.
    heartbeat_hz
        Our heartbeat rate.

    Notes
    -----
    Nothing is sent before :meth:`start`. The link is shared by the
    heartbeat thread, the command streamer and the caller; every send goes
    through one lock.
    """

    def __init__(
        self,
        url: str,
        *,
        target_system: int = ardusub.VEHICLE_SYSTEM,
        target_component: int = ardusub.VEHICLE_COMPONENT,
        source_system: int = ardusub.GCS_SYSTEM,
        source_component: int = ardusub.COMPANION_COMPONENT,
        heartbeat_hz: float = 1.0,
    ) -> None:
        if not heartbeat_hz > 0:
            raise ConfigError(f"heartbeat_hz: expected a positive rate, got {heartbeat_hz!r}")
        self.url = url
        self.target_system = target_system
        self.target_component = target_component
        self.source_system = source_system
        self.source_component = source_component
        self.heartbeat_hz = heartbeat_hz
        self.info: VehicleInfo | None = None
        self._link: Any = open_link(
            url, source_system=source_system, source_component=source_component
        )
        self._send_lock = threading.Lock()
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._vehicle_seen_s: float | None = None
        self._topside_seen_s: float | None = None
        self._heartbeat: Any = None
        self._acks: deque[tuple[int, Any]] = deque(maxlen=64)
        self._ack_seq = 0
        self._params: dict[str, float] = {}
        self._rc: Any = None
        self.statustexts: deque[str] = deque(maxlen=100)
        self.heartbeats_sent = 0
        self.other_vehicles: set[tuple[int, int]] = set()
        self._rx = threading.Thread(target=self._receive, name="pipetrack-mavlink-rx", daemon=True)
        self._tx = threading.Thread(target=self._beat, name="pipetrack-mavlink-hb", daemon=True)
        self._started = False

    # -- threads ----------------------------------------------------------------
    def _send(self, fn: Callable[..., None], *args: Any) -> None:
        with self._send_lock:
            fn(*args)

    def send_heartbeat(self) -> None:
        """Send one HEARTBEAT (type GCS, autopilot INVALID)."""
        self._send(
            self._link.mav.heartbeat_send,
            ardusub.MAV_TYPE_GCS,
            ardusub.MAV_AUTOPILOT_INVALID,
            0,
            0,
            0,
        )
        self.heartbeats_sent += 1

    def _beat(self) -> None:
        period_s = 1.0 / self.heartbeat_hz
        next_s = time.monotonic()
        while not self._stop.is_set():
            # a refused UDP port or a dropped TCP link: the silence check says so
            with contextlib.suppress(OSError):
                self.send_heartbeat()
            next_s += period_s
            self._stop.wait(max(0.0, next_s - time.monotonic()))

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._link.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError):
                self._stop.wait(0.05)
                continue
            if msg is None:
                continue
            self._handle(msg)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        now = time.monotonic()
        with self._cond:
            if kind == "HEARTBEAT":
                if msg.type == ardusub.MAV_TYPE_GCS:
                    if src != (self.source_system, self.source_component):
                        self._topside_seen_s = now
                elif msg.type == ardusub.MAV_TYPE_SUBMARINE and (
                    msg.autopilot == ardusub.MAV_AUTOPILOT_ARDUPILOTMEGA
                ):
                    if src == (self.target_system, self.target_component):
                        self._vehicle_seen_s = now
                        self._heartbeat = msg
                    else:
                        self.other_vehicles.add(src)
            elif src[0] != self.target_system:
                return
            elif kind == "COMMAND_ACK":
                self._ack_seq += 1
                self._acks.append((self._ack_seq, msg))
            elif kind == "PARAM_VALUE":
                name = msg.param_id
                if isinstance(name, bytes):
                    name = name.decode("ascii", "replace")
                self._params[name.rstrip("\x00")] = float(msg.param_value)
            elif kind == "STATUSTEXT":
                self.statustexts.append(str(msg.text))
            elif kind == "RC_CHANNELS":
                self._rc = msg
            else:
                return
            self._cond.notify_all()

    # -- start-up -----------------------------------------------------------------
    def start(self, *, timeout_s: float = 10.0, params_timeout_s: float = 5.0) -> VehicleInfo:
        """Heartbeat first, wait for the vehicle, check its ids, read its parameters.

        Parameters
        ----------
        timeout_s
            How long to wait for the vehicle's heartbeat.
        params_timeout_s
            How long to wait for each parameter.

        Returns
        -------
        VehicleInfo

        Raises
        ------
        VehicleLostError
            If no ArduSub heartbeat came within ``timeout_s``.
        VehicleRefusedError
            If the only submarine heard has another system id than
            ``target_system``, or ``MAV_GCS_SYSID`` is not our system id
            (ArduSub would drop every MANUAL_CONTROL), or it cannot be read.
        """
        if self._started:
            assert self.info is not None
            return self.info
        self._started = True
        self._rx.start()
        self._tx.start()  # the first heartbeat goes out now, before anything else
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._vehicle_seen_s is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(min(left, 0.1))
            others = sorted(self.other_vehicles)
            heartbeat = self._heartbeat
        if heartbeat is None:
            if others:
                ids = ", ".join(f"{s}/{c}" for s, c in others)
                raise VehicleRefusedError(
                    f"--mavlink {self.url}: the ArduSub vehicle there is system/component "
                    f"{ids}, expected {self.target_system}/{self.target_component}; refusing to "
                    "drive it (check MAV_SYSID, or pass the vehicle's id)"
                )
            raise VehicleLostError(
                f"--mavlink {self.url}: no ArduSub heartbeat (type SUBMARINE, autopilot "
                f"ARDUPILOTMEGA) within {timeout_s:g} s"
            )
        params = self.read_params(FAILSAFE_PARAMS, timeout_s=params_timeout_s)
        if "MAV_GCS_SYSID" not in params:
            old = self.read_params((_OLD_GCS_SYSID,), timeout_s=params_timeout_s)
            if _OLD_GCS_SYSID in old:
                params["MAV_GCS_SYSID"] = old[_OLD_GCS_SYSID]
        gcs = params.get("MAV_GCS_SYSID")
        if gcs is None:
            raise VehicleRefusedError(
                f"--mavlink {self.url}: could not read MAV_GCS_SYSID (or SYSID_MYGCS) within "
                f"{params_timeout_s:g} s; refusing to drive a vehicle that may drop our commands"
            )
        if int(gcs) != self.source_system:
            raise VehicleRefusedError(
                f"--mavlink {self.url}: the vehicle's MAV_GCS_SYSID is {int(gcs)}, not our "
                f"system id {self.source_system}: ArduSub would drop every MANUAL_CONTROL; "
                f"set MAV_GCS_SYSID to {self.source_system} (refusing to start)"
            )
        self.info = VehicleInfo(
            system=heartbeat.get_srcSystem(),
            component=heartbeat.get_srcComponent(),
            mav_type=int(heartbeat.type),
            autopilot=int(heartbeat.autopilot),
            params=params,
        )
        return self.info

    def read_params(self, names: Iterable[str], *, timeout_s: float = 5.0) -> dict[str, float]:
        """Read parameters by name (PARAM_REQUEST_READ, re-asked every 0.5 s).

        Returns
        -------
        dict
            The ones the vehicle answered within ``timeout_s`` (others are missing).
        """
        wanted = list(names)
        deadline = time.monotonic() + timeout_s
        asked_s = 0.0
        while True:
            with self._cond:
                missing = [n for n in wanted if n not in self._params]
            now = time.monotonic()
            if not missing or now >= deadline:
                break
            if now - asked_s >= 0.5:
                for name in missing:
                    self._send(
                        self._link.mav.param_request_read_send,
                        self.target_system,
                        self.target_component,
                        name.encode("ascii"),
                        -1,
                    )
                asked_s = now
            with self._cond:
                self._cond.wait(0.05)
        with self._cond:
            return {n: self._params[n] for n in wanted if n in self._params}

    # -- commands -------------------------------------------------------------------
    def _command_long(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self._send(
            self._link.mav.command_long_send,
            self.target_system,
            self.target_component,
            command,
            0,
            *p,
        )

    def _wait_ack(self, command: int, *, since: int, timeout_s: float) -> Any:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for seq, msg in self._acks:
                    if seq > since and msg.command == command:
                        return msg
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(min(left, 0.1))

    def _ack_count(self) -> int:
        with self._cond:
            return self._ack_seq

    def _command(self, command: int, *params: float, what: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            since = self._ack_count()
            self._command_long(command, *params)
            left = deadline - time.monotonic()
            ack = self._wait_ack(command, since=since, timeout_s=min(1.0, max(0.0, left)))
            if ack is not None:
                if ack.result != 0:
                    label = _MAV_RESULT.get(int(ack.result), f"result {ack.result}")
                    texts = "; ".join(list(self.statustexts)[-2:])
                    raise VehicleRefusedError(
                        f"--mavlink {self.url}: the vehicle refused {what} ({label})"
                        + (f": {texts}" if texts else "")
                    )
                return
            if time.monotonic() >= deadline:
                raise VehicleLostError(
                    f"--mavlink {self.url}: no acknowledgement of {what} within {timeout_s:g} s"
                )

    def set_mode(self, mode: str, *, timeout_s: float = 5.0) -> None:
        """Set the flight mode by COMMAND_LONG MAV_CMD_DO_SET_MODE and wait for its ACK.

        Parameters
        ----------
        mode
            A name of :data:`pipetrack.vehicle.ardusub.MODES` (``"alt_hold"``, ...).

        Raises
        ------
        ConfigError
            For an unknown mode name.
        VehicleRefusedError
            If the vehicle refuses (GUIDED or POSHOLD without a position estimate).
        VehicleLostError
            If no ACK arrives.
        """
        if mode not in ardusub.MODES:
            raise ConfigError(
                f"mode: expected one of {', '.join(sorted(ardusub.MODES))}, got {mode!r}"
            )
        number = ardusub.MODES[mode]
        self._command(
            ardusub.DO_SET_MODE_COMMAND,
            float(ardusub.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
            float(number),
            what=f"mode {mode.upper()} ({number})",
            timeout_s=timeout_s,
        )
        self._wait_heartbeat(
            lambda hb: int(hb.custom_mode) == number,
            what=f"mode {mode.upper()}",
            timeout_s=timeout_s,
        )

    def arm(self, *, timeout_s: float = 5.0) -> None:
        """Arm (MAV_CMD_COMPONENT_ARM_DISARM 1) and wait for the heartbeat's armed bit."""
        self._command(ardusub.ARM_COMMAND, 1.0, what="arming", timeout_s=timeout_s)
        self._wait_heartbeat(lambda hb: _armed(hb), what="arming", timeout_s=timeout_s)

    def disarm(self, *, timeout_s: float = 5.0) -> None:
        """Disarm (MAV_CMD_COMPONENT_ARM_DISARM 0) and wait for the heartbeat to say so."""
        self._command(ardusub.ARM_COMMAND, 0.0, what="disarming", timeout_s=timeout_s)
        self._wait_heartbeat(lambda hb: not _armed(hb), what="disarming", timeout_s=timeout_s)

    def _wait_heartbeat(self, test: Callable[[Any], bool], *, what: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._heartbeat is None or not test(self._heartbeat):
                left = deadline - time.monotonic()
                if left <= 0:
                    raise VehicleLostError(
                        f"--mavlink {self.url}: {what} acknowledged but the vehicle's heartbeat "
                        f"did not confirm it within {timeout_s:g} s"
                    )
                self._cond.wait(min(left, 0.1))

    def send_manual_control(self, command: ManualControl) -> None:
        """Send one MANUAL_CONTROL to the vehicle (target = its system id)."""
        self._send(
            self._link.mav.manual_control_send,
            self.target_system,
            command.x,
            command.y,
            command.z,
            command.r,
            0,
        )

    # -- state ----------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        """The armed bit of the vehicle's last heartbeat."""
        with self._cond:
            return self._heartbeat is not None and _armed(self._heartbeat)

    @property
    def mode(self) -> str | None:
        """The mode of the vehicle's last heartbeat."""
        with self._cond:
            hb = self._heartbeat
        return None if hb is None else ardusub.mode_name(int(hb.custom_mode))

    def vehicle_silent_s(self) -> float:
        """Seconds since the vehicle's last heartbeat (inf before the first)."""
        with self._cond:
            seen = self._vehicle_seen_s
        return float("inf") if seen is None else time.monotonic() - seen

    def topside_silent_s(self) -> float:
        """Seconds since a topside's last heartbeat (a GCS other than us; inf before one)."""
        with self._cond:
            seen = self._topside_seen_s
        return float("inf") if seen is None else time.monotonic() - seen

    @property
    def rc_channels(self) -> Any:
        """The vehicle's last RC_CHANNELS message, or ``None``."""
        with self._cond:
            return self._rc

    def close(self) -> None:
        """Stop the threads and close the link (idempotent)."""
        self._stop.set()
        for thread in (self._tx, self._rx):
            if thread.is_alive():
                thread.join(2.0)
        with contextlib.suppress(OSError):
            self._link.close()


def _armed(heartbeat: Any) -> bool:
    return bool(int(heartbeat.base_mode) & ardusub.MAV_MODE_FLAG_SAFETY_ARMED)
