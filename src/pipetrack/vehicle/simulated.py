"""The simulator as a vehicle behind MAVLink: ``pipetrack vehicle-sim``.

:class:`SimulatedVehicle` runs the mock ArduSub (:mod:`pipetrack.vehicle.mock`)
and moves the simulator's vehicle with the sticks it receives, through
ArduSub's PWM scaling: the forward and lateral channels are speeds, the yaw
channel a yaw rate (ALT_HOLD and MANUAL alike: depth is not simulated), with
a first-order lag, plus the scenario's water current. Disarmed, it does not
move. The camera renders the scenario from the vehicle's pose at ``fps`` and
is served as MJPEG over HTTP (:class:`~pipetrack.vehicle.mjpeg.MjpegServer`),
so ``pipetrack follow http://...`` closes the loop through the same
protocols as on a real vehicle.

The run ends at the pipe's end or the envelope's (as the in-process
mission does), when the vehicle leaves the envelope, or after a time
limit; :class:`ClosedLoopResult` holds the track and its drift from the
pipe (x of the vehicle minus the pipe's x on the vehicle's row, as
:mod:`pipetrack.sim.metrics` measures a mission).
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.io.closing import Closing
from pipetrack.vehicle.mjpeg import MjpegServer
from pipetrack.vehicle.mock import MockArduSub

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import Scenario, World

__all__ = ["ClosedLoopResult", "Dynamics", "SimulatedVehicle", "TrackPoint"]


@dataclass(frozen=True, slots=True)
class Dynamics:
    """The simulated vehicle's response to its RC channels.

    Parameters
    ----------
    max_forward_m_per_s, max_lateral_m_per_s
        Speed at full stick (PWM 1900). With ArduSub's default pilot gain
        (0.5) a forward stick of 500 is PWM 1600, a quarter of full: 0.25
        m/s, the built-in scenarios' cruise speed.
    max_yaw_deg_per_s
        Yaw rate at full stick.
    lag_s
        Time constant of the first-order lag of speeds and yaw rate.
    """

    max_forward_m_per_s: float = 1.0
    max_lateral_m_per_s: float = 0.5
    max_yaw_deg_per_s: float = 90.0
    lag_s: float = 0.3

    def __post_init__(self) -> None:
        for name in ("max_forward_m_per_s", "max_lateral_m_per_s", "max_yaw_deg_per_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name}: expected > 0, got {getattr(self, name)!r}")
        if not self.lag_s >= 0:
            raise ConfigError(f"lag_s: expected seconds >= 0, got {self.lag_s!r}")


@dataclass(frozen=True, slots=True)
class TrackPoint:
    """One physics sample: time, pose, drift from the pipe, whether armed."""

    t_s: float
    x_m: float
    y_m: float
    heading_deg: float
    drift_cm: float
    armed: bool


@dataclass
class ClosedLoopResult:
    """A closed-loop run of the simulated vehicle.

    Attributes
    ----------
    scenario
        The scenario's name.
    track
        The physics samples, in order.
    stop_reason
        ``"end_of_pipe"``, ``"end_of_envelope"``, ``"left_envelope"``,
        ``"time_limit"``, ``"stopped"``.
    tolerance_cm
        The scenario's drift tolerance.
    frames
        Camera frames served.
    manual_controls
        MANUAL_CONTROL messages the mock accepted.
    """

    scenario: str
    track: list[TrackPoint] = field(default_factory=list)
    stop_reason: str = "running"
    tolerance_cm: float = 8.0
    frames: int = 0
    manual_controls: int = 0

    def moving(self) -> list[TrackPoint]:
        """The samples from the first motion on (the vehicle waits at the start until armed)."""
        if not self.track:
            return []
        x0, y0 = self.track[0].x_m, self.track[0].y_m
        for k, p in enumerate(self.track):
            if math.hypot(p.x_m - x0, p.y_m - y0) > 1e-3:
                return self.track[k:]
        return []

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures: drift (max, mean; max after the pipe was first within
        tolerance), distance, time, within tolerance (the whole run)."""
        moving = self.moving()
        drift = np.array([p.drift_cm for p in moving], dtype=np.float64)
        fin = drift[np.isfinite(drift)]
        dist = sum(math.hypot(b.x_m - a.x_m, b.y_m - a.y_m) for a, b in itertools.pairwise(moving))
        duration = moving[-1].t_s - moving[0].t_s if len(moving) > 1 else 0.0
        max_drift = float(np.max(np.abs(fin))) if fin.size else math.nan
        # after the pipe was first reached (|drift| within tolerance): a start off the pipe
        # (the paper scenario starts 28 cm off it) is a transient the in-process mission,
        # which measures from its first step on, never shows
        inside = np.flatnonzero(np.abs(drift) <= self.tolerance_cm)
        after = np.abs(drift[inside[0] :]) if inside.size else np.array([])
        after = after[np.isfinite(after)]
        return {
            "scenario": self.scenario,
            "stop_reason": self.stop_reason,
            "completed": self.stop_reason in ("end_of_pipe", "end_of_envelope"),
            "tolerance_cm": self.tolerance_cm,
            "max_abs_drift_cm": round(max_drift, 2) if fin.size else None,
            "mean_abs_drift_cm": round(float(np.mean(np.abs(fin))), 2) if fin.size else None,
            "max_abs_drift_after_reaching_cm": (
                round(float(np.max(after)), 2) if after.size else None
            ),
            "within_tolerance": bool(fin.size) and max_drift <= self.tolerance_cm,
            "distance_m": round(dist, 3),
            "mission_time_s": round(duration, 3),
            "frames": self.frames,
            "manual_controls": self.manual_controls,
        }

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready figures (what ``summary.json`` holds): :meth:`summary`.

        Every result object of pipetrack has ``to_dict()`` and ``plot()`` (issue 20).
        """
        return self.summary()

    def plot(self) -> Any:
        """The path (pipe and vehicle, from above) and the drift along the pipe (matplotlib)."""
        from pipetrack.plots.vehicle import plot_closed_loop

        return plot_closed_loop(self)


class SimulatedVehicle(Closing):
    """The mock ArduSub moving a simulated vehicle, with its camera on HTTP.

    Parameters
    ----------
    scenario
        The simulator's scenario (world, start pose, envelope, current).
    mavlink
        The mock's endpoint (``udpin:127.0.0.1:14550``; port 0 picks one).
    camera_host, camera_port
        The MJPEG server's address (port 0 picks one).
    fps
        Camera frames per second.
    physics_hz
        Integration rate of the motion.
    dynamics
        How the sticks move the vehicle.
    time_limit_s
        Longest run (wall clock, from the first arming); ``None``: the
        scenario's length at cruise speed, three times over.
    noise
        Sensor noise and marine snow in the rendered images.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        mavlink: str = "udpin:127.0.0.1:14550",
        camera_host: str = "127.0.0.1",
        camera_port: int = 0,
        fps: float = 10.0,
        physics_hz: float = 50.0,
        dynamics: Dynamics | None = None,
        time_limit_s: float | None = None,
        noise: bool = True,
    ) -> None:
        from pipetrack.sim import World

        if not 0 < fps <= 60:
            raise ConfigError(f"fps: expected 0 < fps <= 60, got {fps!r}")
        if not 0 < physics_hz <= 1000:
            raise ConfigError(f"physics_hz: expected 0 < rate <= 1000, got {physics_hz!r}")
        self.scenario = scenario
        self.world: World = World.from_scenario(scenario)
        self.dynamics = dynamics or Dynamics()
        self.fps = float(fps)
        self.physics_hz = float(physics_hz)
        self.noise = noise
        v = scenario.vehicle
        if time_limit_s is None:
            time_limit_s = 3.0 * scenario.envelope.length_m / v.speed_m_per_s
        self.time_limit_s = float(time_limit_s)
        self.result = ClosedLoopResult(
            scenario=scenario.name, tolerance_cm=scenario.envelope.tolerance_cm
        )
        self.mock = MockArduSub(mavlink)
        try:
            self.camera = MjpegServer(camera_host, camera_port)
        except BaseException:
            self.mock.close()
            raise
        self._x, self._y = float(v.start_m[0]), float(v.start_m[1])
        self._heading = float(v.heading_deg)
        self._speed = self._lateral = self._yaw_rate = 0.0
        # the scenario's current is per step at cruise speed: as a velocity
        steps_per_s = v.speed_m_per_s / v.step_m
        self._current = (
            float(v.current_m_per_step[0]) * steps_per_s,
            float(v.current_m_per_step[1]) * steps_per_s,
        )
        self._stop = threading.Event()
        self._done = threading.Event()
        self._thread = threading.Thread(
            target=self._run, name="pipetrack-sim-vehicle", daemon=True
        )

    @property
    def mavlink_port(self) -> int:
        """The mock autopilot's port."""
        return self.mock.port

    def start(self) -> SimulatedVehicle:
        """Start the autopilot, the camera and the physics. Returns ``self``."""
        self.mock.start()
        self.camera.start()
        self._publish(0)
        self._thread.start()
        return self

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait for the run to end; whether it did."""
        return self._done.wait(timeout_s)

    def stop(self) -> None:
        """End the run now (reason ``"stopped"``)."""
        self._stop.set()

    # -- the loop ---------------------------------------------------------------------
    def _pose(self) -> Any:
        from pipetrack.sim import Pose

        return Pose(self._x, self._y, self._heading)

    def _publish(self, index: int) -> None:
        from pipetrack.sim import render_frame

        image = render_frame(self.world, self._pose(), frame_index=index, noise=self.noise)
        self.camera.publish(image)

    def _drift_cm(self) -> float:
        from pipetrack.sim import x_at_y

        pipe_x = x_at_y(self.world.path, self._y, near_x_m=self._x)
        return 100.0 * (self._x - pipe_x) if math.isfinite(pipe_x) else math.nan

    def _step(self, dt: float, armed: bool) -> None:
        d = self.dynamics
        fwd, lat, _, yaw = self.mock.sticks.normalized() if armed else (0.0, 0.0, 0.0, 0.0)
        a = 1.0 if d.lag_s == 0 else 1.0 - math.exp(-dt / d.lag_s)
        self._speed += a * (fwd * d.max_forward_m_per_s - self._speed)
        self._lateral += a * (lat * d.max_lateral_m_per_s - self._lateral)
        self._yaw_rate += a * (yaw * d.max_yaw_deg_per_s - self._yaw_rate)
        self._heading = (self._heading + self._yaw_rate * dt + 180.0) % 360.0 - 180.0
        h = math.radians(self._heading)
        # heading 0 = +y, positive turns right (towards +x); lateral is to the right
        vx = self._speed * math.sin(h) + self._lateral * math.cos(h)
        vy = self._speed * math.cos(h) - self._lateral * math.sin(h)
        if armed:
            vx += self._current[0]
            vy += self._current[1]
        self._x += vx * dt
        self._y += vy * dt

    def _stop_reason(self, armed_s: float | None) -> str | None:
        env = self.scenario.envelope
        path = self.world.path
        end = path.points_m[-1]
        tangent = end - path.points_m[-2]
        past_end = float(np.dot(np.array([self._x, self._y]) - end, tangent)) >= 0
        if self.scenario.mission.stop_at_pipe_end and past_end:
            return "end_of_pipe"
        if self._x < 0 or self._x > env.width_m or self._y < 0:
            return "left_envelope"
        if self._y > env.length_m:
            return "end_of_envelope"
        if armed_s is not None and armed_s > self.time_limit_s:
            return "time_limit"
        return None

    def _run(self) -> None:
        dt = 1.0 / self.physics_hz
        frame_every = max(1, round(self.physics_hz / self.fps))
        start = time.perf_counter()
        armed_at: float | None = None
        k = 0
        reason = "stopped"
        try:
            while not self._stop.is_set():
                armed = self.mock.armed
                self._step(dt, armed)
                now = time.perf_counter()
                if armed_at is None and armed:
                    armed_at = now
                self.result.track.append(
                    TrackPoint(
                        now - start, self._x, self._y, self._heading, self._drift_cm(), armed
                    )
                )
                k += 1
                if k % frame_every == 0:
                    self._publish(k // frame_every)
                stop = self._stop_reason(None if armed_at is None else now - armed_at)
                if stop is not None:
                    reason = stop
                    break
                # real time: the next sample when its time comes (no catch-up bursts)
                wait_s = start + k * dt - time.perf_counter()
                if wait_s > 0:
                    self._stop.wait(wait_s)
                elif wait_s < -0.5:
                    start -= wait_s  # a stalled machine: the simulation slows with it
        finally:
            self.result.stop_reason = reason
            self.result.frames = self.camera.published
            self.result.manual_controls = self.mock.manual_controls
            self.camera.close()  # the stream ends: a follower sees the end of its source
            self._done.set()

    def close(self) -> None:
        """Stop the run, the camera and the autopilot (idempotent)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        self.camera.close()
        self.mock.close()
