"""The mission loop: capture, perceive, decide, step; two capture schedules.

``schedule="paper"`` is the paper's procedure: the vehicle captures an
image, waits while it is processed (``latency_s``), executes the 5 set
points as 5 steps, and repeats. ``schedule="pipelined"`` is the paper's
proposal of Fig. 11: the next image is captured at the end of step
``steps_per_image - overlap_steps`` (step 3 of 5) and processed while the
vehicle completes the last ``overlap_steps`` steps; the vehicle only waits
if the processing takes longer than those steps. Its set points are
relative to its own capture heading, and it looks from 2 steps further
back than the paper's schedule would, which is the price of the overlap.

The mission ends at the first of: the image limit (``max_images``), the
vehicle passing the end of the pipe (``end_of_pipe``), leaving the far end
of the envelope (``end_of_envelope``), leaving it sideways or backwards
(``left_envelope``) or the step limit (``max_steps``). The vehicle stops
at the pipe's end: the step that passes it is cut where it crosses the
line through the end across the pipe (:func:`pipe_end_fraction`), so the
last record measures the vehicle at the end of the pipe, not beyond it, and
a step that passes the pipe's end and crosses the envelope's side ends at
the pipe's end.

Timeline: a step takes ``step length / speed_m_per_s``; processing takes the
modelled ``latency_s`` (not the measured compute time, so results stay
deterministic; the measured times are recorded separately).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from pipetrack import _checks
from pipetrack.errors import ConfigError
from pipetrack.sim.guidance import plan_steps, set_point_targets
from pipetrack.sim.oracle import OracleMode, apply_oracle, check_oracle, true_positions
from pipetrack.sim.pipeline import point_at, project_points, x_at_y
from pipetrack.sim.records import ImageRecord, StepRecord, image_record
from pipetrack.sim.render import render_frame
from pipetrack.sim.result import MissionResult
from pipetrack.sim.scenario import Scenario, as_seed
from pipetrack.sim.vehicle import Pose, execute_step, wrap_deg
from pipetrack.sim.world import World

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.fuzzy import FuzzySystem

__all__ = [
    "ControllerLike",
    "DecisionLike",
    "Mission",
    "make_perceiver",
    "pipe_end_fraction",
    "run_mission",
]

Schedule = Literal["paper", "pipelined"]
ProgressFn = Callable[[int, int], None]
FloatArray = NDArray[np.float64]


class DecisionLike(Protocol):
    """What the loop reads from a controller's decision."""

    @property
    def set_points(self) -> NDArray[np.float64]: ...
    @property
    def mode(self) -> str: ...
    @property
    def lost(self) -> bool: ...
    @property
    def reason(self) -> str: ...


class ControllerLike(Protocol):
    """A steering controller: :class:`pipetrack.steering.SteeringController` or alike."""

    def decide(self, perception: Any) -> DecisionLike: ...
    def reset(self) -> None: ...


class _NeutralPerception:
    """A perception of a pipe straight down the middle (warm-up only)."""

    status = "found"

    def __init__(self, n_segments: int) -> None:
        self.features = np.tile([0.1, 0.1, 0.1, 0.1, 0.5, 0.5], (n_segments, 1))
        self.visible = np.ones(n_segments, dtype=bool)


def make_perceiver(scenario: Scenario) -> Callable[[NDArray[np.uint8]], Any]:
    """The perception function of a scenario (``perceive`` or a fresh ``Tracker``).

    Parameters
    ----------
    scenario
        The scenario: its ``perception`` options (band, polarity, segments,
        memory, the ``options`` table) and its camera and step for the
        ``"steps"`` segmentation.

    Returns
    -------
    callable
        ``image -> Perception``.
    """
    from pipetrack.vision import (
        CameraGeometry,
        SegmentCut,
        Tracker,
        VisionOptions,
        perceive,
        step_segments,
    )

    opts = scenario.perception
    cam = scenario.camera
    geometry = CameraGeometry(
        height_m=cam.height_m, pitch_deg=cam.pitch_deg, vfov_deg=cam.vfov_deg
    )
    if opts.segmentation == "steps":
        cut = step_segments(
            geometry,
            step_m=scenario.vehicle.step_m,
            n_segments=opts.n_segments,
            pipe_diameter_m=scenario.pipeline.diameter_m,
        )
    elif opts.segmentation == "equal-ground":
        cut = SegmentCut("equal-ground", geometry, None)
    else:
        cut = SegmentCut("equal-height", None, None)
    band = None if opts.band is None else (int(opts.band[0]), int(opts.band[1]))
    options = VisionOptions.from_flat(**dict(opts.options)).updated(
        band=band, polarity=opts.polarity, n_segments=opts.n_segments, **cut._asdict()
    )
    if opts.memory:
        return Tracker(options).update

    def run(image: NDArray[np.uint8]) -> Any:
        return perceive(image, options)

    return run


def _fis_label(fis: FuzzySystem | str | Path | None, controller: ControllerLike | None) -> str:
    if controller is not None:
        system = getattr(controller, "system", None)
        name = getattr(system, "name", None)
        return str(name) if name else type(controller).__name__
    if fis is None:
        return "paper_tuned.fis"
    if isinstance(fis, (str, Path)):
        return str(fis)
    return str(getattr(fis, "name", "fis"))


def pipe_end_fraction(
    start_xy_m: tuple[float, float],
    stop_xy_m: tuple[float, float],
    *,
    end_xy_m: FloatArray,
    end_tangent: FloatArray,
) -> float:
    """How much of a step it takes to reach the pipe's end.

    The pipe's end is the line through its last point across the pipe
    (normal to its unit tangent there). The step is the straight move from
    ``start_xy_m`` to ``stop_xy_m``.

    Parameters
    ----------
    start_xy_m, stop_xy_m
        Where the step starts and where it would stop, metres.
    end_xy_m, end_tangent
        The pipe's last point and its unit tangent there.

    Returns
    -------
    float
        The fraction in ``(0, 1]`` of the step at which it crosses the end's
        line; 1 when the step does not cross it from before (it stops short
        of it, or starts already beyond it).
    """
    before = float(np.dot(np.subtract(start_xy_m, end_xy_m), end_tangent))
    after = float(np.dot(np.subtract(stop_xy_m, end_xy_m), end_tangent))
    if before >= 0.0 or after <= 0.0:
        return 1.0
    return min(1.0, -before / (after - before))


def _expected_steps(scenario: Scenario, world: World) -> int:
    m = scenario.mission
    limit = m.max_steps
    if m.max_images is not None:
        limit = min(limit, m.max_images * m.steps_per_image)
    reach = max(scenario.envelope.length_m, world.path.length_m) / scenario.vehicle.step_m
    return max(1, min(limit, int(np.ceil(reach))))


class Mission:
    """One simulated mission in progress: the pose, the clock, the records and the random streams.

    :func:`run_mission` is ``Mission(scenario, ...).run()``. The stages are
    methods: :meth:`capture` (render, perceive, decide: one
    :class:`ImageRecord`), :meth:`plan` (the "plan" guidance's step
    directions for an image), :meth:`step` (one step: one
    :class:`StepRecord`, cut at the pipe's end) and :meth:`cycle` (the steps
    one image drives, and in the pipelined schedule the next capture);
    :meth:`run` repeats cycles until a stop reason and returns the
    :class:`MissionResult`.

    Parameters
    ----------
    scenario, fis, seed, schedule, controller, record_images, progress, world, oracle
        As for :func:`run_mission`.

    Attributes
    ----------
    pose
        The vehicle's pose now.
    clock_s
        Mission time now, seconds (steps at the vehicle's speed, waits for
        processing at ``latency_s``).
    steps, images
        The records so far.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        fis: FuzzySystem | str | Path | None = None,
        seed: int | None = None,
        schedule: Schedule | None = None,
        controller: ControllerLike | None = None,
        record_images: bool = False,
        progress: ProgressFn | None = None,
        world: World | None = None,
        oracle: OracleMode = "off",
    ) -> None:
        self.seed = scenario.seed if seed is None else as_seed(seed)
        self.oracle: OracleMode = check_oracle(oracle)
        sched: Schedule = scenario.mission.schedule if schedule is None else schedule
        self.schedule: Schedule = _checks.choice("schedule", sched, ("paper", "pipelined"))
        if world is None:
            world = World.from_scenario(scenario, seed=self.seed)
        elif world.seed != self.seed or (
            world.scenario is not scenario and world.scenario != scenario
        ):
            raise ConfigError("world: built from another scenario or seed than the mission's")
        self.scenario, self.world = scenario, world
        self.fis_label = _fis_label(fis, controller)
        self.controller, self.setup_ms = _ready_controller(scenario, fis, controller)
        self.record_images = record_images
        self.progress = progress
        self.perceiver = make_perceiver(scenario)
        veh = scenario.vehicle
        self.motion_rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0xA11CE]))
        self.plan_rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x91A]))
        self.noise_sign = -1.0 if scenario.mirror_render else 1.0
        path = world.path
        self.end_xy, self.end_tangent = point_at(path, path.length_m)
        self.expected_steps = _expected_steps(scenario, world)
        # half the seabed width the camera sees on each step row
        self.segment_half_widths = np.array(
            [
                world.camera.ground_half_width_m(k * veh.step_m)
                for k in range(1, scenario.perception.n_segments + 1)
            ]
        )
        self.pose = Pose(veh.start_m[0], veh.start_m[1], veh.heading_deg)
        self.clock_s = 0.0
        self.steps: list[StepRecord] = []
        self.images: list[ImageRecord] = []

    def capture(self, at: Pose, t_s: float) -> tuple[ImageRecord, DecisionLike]:
        """Render the frame seen from ``at``, perceive it, decide; record the image."""
        m, veh, path = self.scenario.mission, self.scenario.vehicle, self.world.path
        t0 = time.perf_counter()
        frame = render_frame(self.world, at, frame_index=len(self.images))
        t1 = time.perf_counter()
        perception = self.perceiver(frame)
        t2 = time.perf_counter()
        if self.oracle != "off":
            truth = true_positions(
                path.points_m,
                (at.x_m, at.y_m),
                at.heading_deg,
                step_m=veh.step_m,
                half_widths_m=self.segment_half_widths,
            )
            perception = apply_oracle(perception, truth, mode=self.oracle)
        decision = self.controller.decide(perception)
        t3 = time.perf_counter()
        sp = np.asarray(decision.set_points, dtype=np.float64)
        if sp.shape[0] < m.steps_per_image:
            raise ConfigError(
                f"controller returned {sp.shape[0]} set points, "
                f"mission.steps_per_image needs {m.steps_per_image}"
            )
        rec = image_record(
            perception,
            decision,
            index=len(self.images) + 1,
            timestamp_s=t_s,
            pose=at,
            steps_before=len(self.steps),
            timings_ms={
                "decode": (t1 - t0) * 1e3,
                "perception": (t2 - t1) * 1e3,
                "decision": (t3 - t2) * 1e3,
                "total": (t3 - t0) * 1e3,
            },
            image=frame if self.record_images else None,
            record_perception=self.record_images,
        )
        self.images.append(rec)
        return rec, decision

    def plan(self, rec: ImageRecord) -> FloatArray | None:
        """The "plan" guidance: the step directions for ``rec``'s set points (None = greedy)."""
        m, veh = self.scenario.mission, self.scenario.vehicle
        if veh.guidance != "plan":
            return None
        targets = set_point_targets(
            np.asarray(rec.set_points[: m.steps_per_image], dtype=np.float64),
            set_point_mode=veh.set_point_mode,
            step_m=veh.step_m,
            row_half_widths_m=self.segment_half_widths[: m.steps_per_image],
        )
        if targets is None:
            return None
        psi = math.radians(rec.heading_deg)
        right = (math.cos(psi), -math.sin(psi))
        pose = self.pose
        lateral = (pose.x_m - rec.x_m) * right[0] + (pose.y_m - rec.y_m) * right[1]
        direction = wrap_deg(pose.heading_deg - rec.heading_deg)
        return plan_steps(
            targets,
            step_m=veh.step_m,
            max_step_angle_deg=veh.max_step_angle_deg,
            max_turn_deg_per_step=veh.max_turn_deg_per_step,
            rng=self.plan_rng,
            start_lateral_m=lateral,
            start_direction_deg=direction,
        )

    def _move(self, rec: ImageRecord, k: int, prev_dir: float, planned: FloatArray | None) -> Any:
        """The vehicle model's move for set point ``k`` of ``rec`` (not yet applied)."""
        veh = self.scenario.vehicle
        return execute_step(
            self.pose,
            rec.set_points[k],
            capture_heading_deg=rec.heading_deg,
            previous_direction_deg=prev_dir,
            spec=veh,
            rng=self.motion_rng,
            noise_sign=self.noise_sign,
            capture_pose=Pose(rec.x_m, rec.y_m, rec.heading_deg),
            row=k + 1,
            row_half_width_m=float(self.segment_half_widths[k]),
            planned_direction_deg=None if planned is None else float(planned[k]),
        )

    def _past_pipe_end(self, xy: FloatArray, s_near: float) -> bool:
        """Past the pipe's end: its nearest pipe point is the end, and it is ahead of it."""
        past = float(np.dot(xy - self.end_xy, self.end_tangent))
        at_end = s_near >= self.world.path.length_m - 1e-6
        return self.scenario.mission.stop_at_pipe_end and at_end and past >= 0

    def step(
        self, rec: ImageRecord, k: int, prev_dir: float, planned: FloatArray | None = None
    ) -> str | None:
        """Drive set point ``k`` of ``rec``: one step, recorded; the stop reason, if any."""
        veh, tol, path = (
            self.scenario.vehicle,
            self.scenario.envelope.tolerance_cm,
            self.world.path,
        )
        start = self.pose
        mv = self._move(rec, k, prev_dir, planned)
        pose, length_m = mv.pose, mv.length_m
        xy = np.array([pose.x_m, pose.y_m])
        s_near, cross = project_points(path, xy)
        at_end = self._past_pipe_end(xy, float(s_near))
        if at_end:  # the vehicle stops at the pipe's end: the step is cut there
            f = pipe_end_fraction(
                (start.x_m, start.y_m),
                (pose.x_m, pose.y_m),
                end_xy_m=self.end_xy,
                end_tangent=self.end_tangent,
            )
            pose = Pose(
                start.x_m + f * (pose.x_m - start.x_m),
                start.y_m + f * (pose.y_m - start.y_m),
                pose.heading_deg,
            )
            length_m *= f
            xy = np.array([pose.x_m, pose.y_m])
            s_near, cross = project_points(path, xy)
        self.pose = pose
        self.clock_s += length_m / veh.speed_m_per_s
        px = x_at_y(path, pose.y_m, near_x_m=pose.x_m)
        drift_cm = 100.0 * (pose.x_m - px)
        cross_cm = 100.0 * float(cross)
        within = abs(cross_cm) <= tol and (not np.isfinite(drift_cm) or abs(drift_cm) <= tol)
        feats = rec.features[k] if rec.features and k < len(rec.features) else (math.nan,) * 6
        self.steps.append(
            StepRecord(
                step=len(self.steps) + 1,
                image=rec.index,
                segment=k + 1,
                x_m=pose.x_m,
                y_m=pose.y_m,
                heading_deg=pose.heading_deg,
                set_point=float(rec.set_points[k]),
                theta_deg=mv.theta_deg,
                limited=mv.limited,
                mode=rec.mode,
                perception=rec.status,
                visible=bool(rec.visible[k]) if rec.visible and k < len(rec.visible) else False,
                features=tuple(float(v) for v in feats),
                pipeline_x_m=float(px),
                drift_cm=float(drift_cm),
                drift_pct=float(abs(drift_cm) / tol * 100.0),
                cross_track_cm=cross_cm,
                arc_m=float(s_near),
                within_tolerance=bool(within),
                t_s=self.clock_s,
                compute_ms=rec.compute_ms,
            )
        )
        if self.progress is not None:
            self.progress(len(self.steps), max(self.expected_steps, len(self.steps)))
        return self._stop_reason(at_end)

    def _stop_reason(self, at_pipe_end: bool) -> str | None:
        # The pipe's end first: a pipe that ends at the envelope's side is
        # followed to its end, not left.
        p, env = self.pose, self.scenario.envelope
        if at_pipe_end:
            return "end_of_pipe"
        if p.x_m < 0 or p.x_m > env.width_m or p.y_m < 0:
            return "left_envelope"
        if p.y_m > env.length_m:
            return "end_of_envelope"
        if len(self.steps) >= self.scenario.mission.max_steps:
            return "max_steps"
        return None

    def _more_images(self) -> bool:
        m = self.scenario.mission
        return m.max_images is None or len(self.images) < m.max_images

    def cycle(self, rec: ImageRecord) -> tuple[str | None, tuple[ImageRecord, float] | None]:
        """The steps driven by one image; in the pipelined schedule also the next capture.

        Returns the stop reason (or ``None``) and, pipelined, the next image
        with the time its decision is ready.
        """
        m = self.scenario.mission
        upcoming: tuple[ImageRecord, float] | None = None
        planned = self.plan(rec)
        for k in range(m.steps_per_image):
            stop = self.step(rec, k, self.pose.heading_deg, planned)
            if stop is not None:
                return stop, upcoming
            if (
                self.schedule == "pipelined"
                and k == m.steps_per_image - m.overlap_steps - 1
                and self._more_images()
            ):
                nxt, _ = self.capture(self.pose, self.clock_s)
                upcoming = (nxt, self.clock_s + m.latency_s)
        return None, upcoming

    def run(self) -> MissionResult:
        """Fly until a stop reason (the module's docstring lists them); the result."""
        m = self.scenario.mission
        reason: str | None = None
        rec, _ = self.capture(self.pose, self.clock_s)
        ready = self.clock_s + m.latency_s
        while reason is None:
            self.clock_s = max(self.clock_s, ready)
            reason, upcoming = self.cycle(rec)
            if reason is not None:
                break
            if self.schedule == "paper":
                if not self._more_images():
                    reason = "max_images"
                    break
                rec, _ = self.capture(self.pose, self.clock_s)
                ready = self.clock_s + m.latency_s
            else:
                if upcoming is None:
                    reason = "max_images"
                    break
                rec, ready = upcoming
        return MissionResult(
            scenario=self.scenario.name,
            fis=self.fis_label,
            steps=tuple(self.steps),
            images=tuple(self.images),
            schedule=self.schedule,
            seed=self.seed,
            stop_reason=reason,
            spec=self.scenario,
            setup_ms=self.setup_ms,
            oracle=self.oracle,
        )


def _ready_controller(
    scenario: Scenario, fis: FuzzySystem | str | Path | None, controller: ControllerLike | None
) -> tuple[ControllerLike, float]:
    """The mission's controller, reset, and the milliseconds it took to set up."""
    setup_start = time.perf_counter()
    if controller is None:
        from pipetrack.steering import SteeringController

        ctrl: ControllerLike = SteeringController(fis)
        # one neutral decision builds the fuzzy engine's tables, so that the
        # recorded decision times are the steady state; reset() forgets it
        ctrl.decide(_NeutralPerception(scenario.perception.n_segments))
    else:
        ctrl = controller
    ctrl.reset()
    return ctrl, (time.perf_counter() - setup_start) * 1e3


def run_mission(
    scenario: Scenario,
    *,
    fis: FuzzySystem | str | Path | None = None,
    seed: int | None = None,
    schedule: Schedule | None = None,
    controller: ControllerLike | None = None,
    record_images: bool = False,
    progress: ProgressFn | None = None,
    world: World | None = None,
    oracle: OracleMode = "off",
) -> MissionResult:
    """Fly one simulated mission (``Mission(scenario, ...).run()``).

    Parameters
    ----------
    scenario
        The scenario.
    fis
        The steering system for :class:`pipetrack.steering.SteeringController`:
        a path (``.fis``, ``.fcl``, ``.fll``), a :class:`~pipetrack.fuzzy.FuzzySystem`,
        or ``None`` for the shipped tuned ``paper_tuned.fis`` (``"paper"``: the
        paper's untuned system, its Table 1). Ignored with ``controller``.
    seed
        Overrides ``scenario.seed`` (seabed, noise, marine snow, actuator
        noise): an integer >= 0.
    schedule
        ``"paper"`` or ``"pipelined"``; ``None`` = the scenario's.
    controller
        Any object with ``decide(perception)`` and ``reset()`` (e.g. a
        configured ``SteeringController``); ``None`` builds one from ``fis``.
    record_images
        Keep every rendered frame and perception result (for videos).
    progress
        Called as ``progress(steps_done, steps_expected)`` after every step.
    world
        A prebuilt :class:`World` of this scenario and seed (saves the
        texture generation when running several controllers on one world).
    oracle
        ``"off"`` (default), ``"positions"`` or ``"full"``: replace what
        perception measured by the true pipe before the controller sees it,
        to tell perception's errors from steering's (:mod:`pipetrack.sim.oracle`).
        The recorded features are what the controller saw.

    Returns
    -------
    MissionResult

    Raises
    ------
    ConfigError
        Inconsistent options (an unknown schedule, a world of another
        scenario or seed, a controller that returns fewer set points than
        steps per image), or a seed that is not an integer >= 0. (A scenario
        is checked when it is made: :class:`~pipetrack.sim.Scenario`.)
    """
    return Mission(
        scenario,
        fis=fis,
        seed=seed,
        schedule=schedule,
        controller=controller,
        record_images=record_images,
        progress=progress,
        world=world,
        oracle=oracle,
    ).run()
