"""Follow a pipeline with a real vehicle: an analysis driving a :class:`Vehicle`.

:class:`Follower` is what ``pipetrack follow`` runs. In order:

1. start-up (:meth:`Vehicle.start`: heartbeat first, the vehicle's heartbeat,
   its system id, its failsafe parameters and ``MAV_GCS_SYSID``), the mode
   (ALT_HOLD by default, acked), the command streamer (neutral until the
   first decision), arming if asked;
2. every analysed frame: its decision becomes a command
   (:class:`~pipetrack.vehicle.command.CommandPolicy`) that the streamer
   sends at its own rate until a newer one (or neutral once stale);
3. a watchdog thread: the vehicle's heartbeat missing for longer than
   ``vehicle_timeout_s`` stops the sending and the run (exit 1); with
   ``require_gcs``, no topside heartbeat for ``topside_timeout_s`` holds
   neutral until one comes back;
4. the stop sequence at the end of the source, on a signal or on the
   duration: neutral for ``neutral_s``, disarm if it armed.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from pipetrack.errors import ConfigError, VehicleLostError
from pipetrack.io.closing import Closing
from pipetrack.vehicle.command import NEUTRAL, CommandMapping, CommandPolicy, ManualControl
from pipetrack.vehicle.connection import Vehicle, VehicleInfo
from pipetrack.vehicle.streamer import CommandStreamer

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.analysis import Analysis, FrameResult

__all__ = ["FollowOptions", "FollowStep", "Follower"]


@dataclass(frozen=True, slots=True)
class FollowOptions:
    """How :class:`Follower` drives (see the module's docstring).

    Parameters
    ----------
    mode
        Flight mode to set: ``"alt_hold"`` (depth held), ``"manual"``, ``"surftrak"``.
    arm
        Whether to arm (and disarm at the end); otherwise the vehicle's arming is left alone.
    rate_hz
        MANUAL_CONTROL rate.
    mapping
        The set point -> stick mapping.
    stale_s
        A command older than this (from its frame's capture) is replaced by neutral.
    vehicle_timeout_s
        The vehicle's heartbeat missing this long ends the run (exit 1).
    require_gcs
        Drive only while a topside heartbeat (a GCS other than us) is recent.
    topside_timeout_s
        How recent, for ``require_gcs``.
    neutral_s
        How long neutral is sent in the stop sequence before disarming.
    start_timeout_s
        How long to wait for the vehicle at start-up.
    """

    mode: str = "alt_hold"
    arm: bool = False
    rate_hz: float = 10.0
    mapping: CommandMapping = field(default_factory=CommandMapping)
    stale_s: float = 1.0
    vehicle_timeout_s: float = 3.0
    require_gcs: bool = False
    topside_timeout_s: float = 3.0
    neutral_s: float = 1.0
    start_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        for name in ("stale_s", "vehicle_timeout_s", "topside_timeout_s", "start_timeout_s"):
            value = getattr(self, name)
            if not value > 0:
                raise ConfigError(f"{name}: expected a positive number of seconds, got {value!r}")
        if not self.neutral_s >= 0:
            raise ConfigError(f"neutral_s: expected seconds >= 0, got {self.neutral_s!r}")


@dataclass(frozen=True, slots=True, eq=False)
class FollowStep:
    """One analysed frame and the command made of it.

    Attributes
    ----------
    result
        The analysis' result for the frame.
    command
        The command the frame's decision became (the streamer sends it
        until a newer one; neutral while a hold is on).
    held
        Why the vehicle is held neutral regardless (``"no topside"``), or ``None``.
    """

    result: FrameResult
    command: ManualControl
    held: str | None

    def to_dict(self) -> dict[str, object]:
        """The analysis record plus ``"command"`` (what is being sent)."""
        record = self.result.to_dict()
        command = NEUTRAL.with_reason(self.held) if self.held else self.command
        record["command"] = command.to_dict()
        return record


class Follower(Closing):
    """Drive ``vehicle`` with the decisions of ``run`` (see the module's docstring).

    Parameters
    ----------
    run
        The analysis (``pipetrack.analyze(..., realtime=True)``: a file is then
        paced at its own frame rate, as a camera would be).
    vehicle
        The connection (not started yet, or started).
    options
        How to drive.
    """

    def __init__(
        self, run: Analysis, vehicle: Vehicle, *, options: FollowOptions = FollowOptions()
    ) -> None:
        self.run = run
        self.vehicle = vehicle
        self.options = options
        self.policy = CommandPolicy(options.mapping)
        self.streamer = CommandStreamer(
            vehicle.send_manual_control, rate_hz=options.rate_hz, stale_s=options.stale_s
        )
        self.info: VehicleInfo | None = None
        self.armed_by_us = False
        self.lost: str | None = None
        self.held: str | None = None
        self.stopped = False
        self._streaming = False
        self._watch_stop = threading.Event()
        self._watch = threading.Thread(
            target=self._watchdog, name="pipetrack-watchdog", daemon=True
        )

    # -- start ----------------------------------------------------------------------
    def start(self) -> VehicleInfo:
        """Start-up, mode, streaming (neutral), arming if asked; returns the vehicle's info.

        Raises
        ------
        VehicleRefusedError
            Wrong system id, ``MAV_GCS_SYSID`` not ours, mode or arming refused.
        VehicleLostError
            No vehicle, or no acknowledgement.
        """
        self.info = self.vehicle.start(timeout_s=self.options.start_timeout_s)
        self.vehicle.set_mode(self.options.mode)
        self.streamer.start()  # neutral pilot input before arming: the pilot failsafe is fed
        self._streaming = True
        # the topside is judged before the first frame, not at the watchdog's first turn: a
        # frame analysed in between would stream a moving command with no topside in view
        self._check_topside()
        self._watch.start()
        if self.options.arm:
            self.vehicle.arm()
            self.armed_by_us = True
        return self.info

    def _watchdog(self) -> None:
        while not self._watch_stop.wait(0.05):
            if self._check_vehicle():
                return
            self._check_topside()

    def _check_vehicle(self) -> bool:
        """Whether the vehicle went silent; if so, stop sending and stop the analysis."""
        silent_s = self.vehicle.vehicle_silent_s()
        limit_s = self.options.vehicle_timeout_s
        if silent_s <= limit_s:
            return False
        self.streamer.stop()  # stop sending: nobody listens, and a router may queue
        self.lost = (
            f"--mavlink {self.vehicle.url}: no heartbeat from the vehicle for "
            f"{silent_s:.1f} s (limit {limit_s:g} s); stopped sending"
        )
        self.run.stop("vehicle silent")
        return True

    def _check_topside(self) -> None:
        """With ``require_gcs``, hold neutral while no topside is heard, release when one is."""
        if not self.options.require_gcs:
            return
        topside_s = self.vehicle.topside_silent_s()
        if topside_s > self.options.topside_timeout_s and self.held is None:
            self.held = "no topside"
            self.streamer.override(NEUTRAL.with_reason("no topside"))
        elif topside_s <= self.options.topside_timeout_s and self.held is not None:
            self.held = None
            self.streamer.override(None)

    # -- the loop ---------------------------------------------------------------------
    def steps(self) -> Iterator[FollowStep]:
        """Analyse frames and drive; ends with the source, a stop, or the vehicle lost.

        Raises
        ------
        VehicleLostError
            When the watchdog found the vehicle silent (after the loop ended).
        """
        for result in self.run:
            decision = result.decision
            if decision is None:
                command = self.policy.command(
                    None,
                    mode="track",
                    status="error",
                    images_lost=0,
                    timestamp_s=result.timestamp_s,
                )
            else:
                command = self.policy.command(
                    [float(v) for v in decision.set_points],
                    mode=str(decision.mode),
                    status=result.status,
                    images_lost=int(decision.images_lost),
                    timestamp_s=result.timestamp_s,
                )
            captured = result.frame.capture_s or time.perf_counter()
            if self.lost is None:
                self.streamer.update(command, captured_s=captured)
            yield FollowStep(result, command, self.held)
            if self.lost is not None:
                break
        if self.lost is not None:
            raise VehicleLostError(self.lost)

    # -- stop -----------------------------------------------------------------------------
    def stop_safely(self) -> None:
        """Neutral for ``neutral_s``, then disarm if this follower armed (idempotent).

        Skipped (but the threads stopped) when the vehicle is lost: nobody listens.
        """
        if self.stopped:
            return
        self.stopped = True
        self._watch_stop.set()
        if self._watch.is_alive():
            self._watch.join(2.0)
        if self.lost is None and self._streaming:
            self.streamer.override(NEUTRAL.with_reason("stop"))
            time.sleep(self.options.neutral_s)
            if self.armed_by_us and self.vehicle.armed:
                with contextlib.suppress(VehicleLostError):
                    self.vehicle.disarm()
        self.streamer.stop()

    def close(self) -> None:
        """The stop sequence, then close the analysis and the link."""
        try:
            self.stop_safely()
        finally:
            self.run.close()
            self.vehicle.close()
