"""The geometric expert: a simulated pilot that knows the true pipe.

:class:`GeometricExpert` is a controller for :func:`pipetrack.sim.run_mission`:
at each capture it finds where the pipe crosses the rows its next steps land
on (:func:`pipetrack.sim.oracle.pipe_laterals`), plans the steps within the
vehicle's limits (:func:`pipetrack.sim.guidance.plan_steps`) and answers the
matching set points. It is the "operator" of simulated demonstrations
(:mod:`pipetrack.tuning.dagger` records its decisions) and, flying with the
vehicle limits and only the rows ahead to go by, a practical upper bound for
any steering system on a scenario.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.sim.guidance import plan_steps
from pipetrack.sim.oracle import pipe_laterals

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import MissionResult, Scenario

__all__ = ["GeometricExpert", "expert_labels", "expert_scenario"]

FloatArray = npt.NDArray[np.float64]


class _ExpertDecision:
    """The decision shape :func:`pipetrack.sim.run_mission` reads."""

    def __init__(self, set_points: FloatArray) -> None:
        self.set_points = set_points
        self.mode = "track"
        self.lost = False
        self.reason = "geometric expert"
        self.fired = np.ones(set_points.shape[0], dtype=bool)
        self.decision_ms = 0.0


class GeometricExpert:
    """A controller that knows the true pipe: the "operator" of simulated demonstrations.

    At each capture it finds where the pipe crosses the rows its next steps
    land on (:func:`pipe_laterals`), plans the steps within the vehicle's
    step-angle and turn-rate limits (:func:`plan_steps`) and returns the
    matching set points in the scenario's ``set_point_mode`` (``"lateral"``:
    where across each row to be, as a share of the half-width the camera
    sees there; ``"bearing"``; ``"heading"``). It tracks the
    vehicle's pose by running the simulator's own step model
    (:func:`pipetrack.sim.vehicle.execute_step`) on what it commanded, so it
    needs the ``paper`` schedule, no actuator noise and the ``"greedy"``
    guidance, which executes its planned set points as they are
    (``record_expert`` sets all three), and :meth:`check` verifies the
    tracked poses afterwards.

    Parameters
    ----------
    scenario
        The scenario it flies.
    noise_deg
        Standard deviation of a perturbation added to the executed set
        points (not to the recorded labels), so that the demonstrations also
        show how the expert recovers from being off the pipe; 0 = none.
    seed
        Seeds the planner and the perturbation.
    labels
        What it records as each segment's set point. ``"targets"``: where
        the pipe crosses the segment's step row, in the set-point mode, what
        a vehicle whose autopilot plans its own steps (``guidance =
        "plan"``) needs to be told; ``"plan"``: the set points of its own
        planned steps, what a ``"greedy"`` vehicle executes as they are.
        ``"heading"`` set points name directions, not places, so they are
        always recorded as ``"plan"``.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        noise_deg: float = 0.0,
        seed: int = 0,
        labels: Literal["targets", "plan"] = "plan",
    ) -> None:
        from pipetrack.sim.pipeline import make_path

        _checks.number("noise_deg", noise_deg, low=0)
        _checks.choice("labels", labels, ("targets", "plan"))
        self.labels = labels
        self.scenario = scenario
        self.noise_deg = float(noise_deg)
        self.seed = int(seed)
        spec = scenario.pipeline
        self._points = make_path(
            np.asarray(spec.points_m, dtype=np.float64),
            shape=spec.shape,
            diameter_m=spec.diameter_m,
            gaps_m=spec.gaps_m,
            name="pipeline.points_m",
        ).points_m
        self._half_width_cache: dict[int, FloatArray] = {}
        self.reset()

    def _half_widths(self, n_rows: int) -> FloatArray:
        """Half the seabed width the camera sees on each row ahead (computed once per count)."""
        from pipetrack.sim.camera import CameraModel

        if n_rows not in self._half_width_cache:
            camera = CameraModel.from_spec(self.scenario.camera)
            step = self.scenario.vehicle.step_m
            widths = np.array([camera.ground_half_width_m((k + 1) * step) for k in range(n_rows)])
            widths.flags.writeable = False  # shared by every call
            self._half_width_cache[n_rows] = widths
        return self._half_width_cache[n_rows]

    def reset(self) -> None:
        """Back to the scenario's start pose; forget the recorded rows."""
        from pipetrack.sim.vehicle import Pose

        v = self.scenario.vehicle
        self._pose = Pose(v.start_m[0], v.start_m[1], v.heading_deg)
        self._rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0xE4E]))
        self.rows: list[tuple[int, int, FloatArray, float, bool]] = []
        self.poses: list[tuple[float, float]] = []

    def plan_at(
        self, capture: tuple[float, float, float], n_rows: int, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray]:
        """The expert's answer for an image captured at ``capture``.

        Parameters
        ----------
        capture
            Capture pose ``(x_m, y_m, heading_deg)``.
        n_rows
            Segments (rows ahead) to answer for.
        rng
            Seeds the step planner's search.

        Returns
        -------
        labels, planned
            Shape (n_rows,) each, set points in the scenario's
            ``set_point_mode``: what the expert records for each segment
            (see ``labels``) and the set points of its own planned steps.
        """
        v = self.scenario.vehicle
        x_m, y_m, heading_deg = capture
        targets = pipe_laterals(self._points, (x_m, y_m), heading_deg, v.step_m, n_rows)
        theta = plan_steps(
            targets,
            step_m=v.step_m,
            max_step_angle_deg=v.max_step_angle_deg,
            max_turn_deg_per_step=v.max_turn_deg_per_step,
            rng=rng,
        )
        lat = np.cumsum(v.step_m * np.tan(np.radians(theta)))
        rows_ahead = v.step_m * np.arange(1, n_rows + 1)
        mode = getattr(v, "set_point_mode", "heading")
        half_widths = self._half_widths(n_rows)

        def in_mode(lateral_m: FloatArray) -> FloatArray:
            if mode == "lateral":
                # where across the row to be, as a share of the half-width
                # the camera sees there (pipetrack.sim.vehicle)
                return np.asarray(90.0 + 90.0 * lateral_m / half_widths)
            return np.asarray(90.0 + np.degrees(np.arctan2(lateral_m, rows_ahead)))

        planned = in_mode(lat) if mode in ("lateral", "bearing") else 90.0 + theta
        planned = np.clip(planned, 0.0, 180.0)
        labels = planned
        if self.labels == "targets" and mode in ("lateral", "bearing"):
            t = np.asarray(targets, dtype=np.float64)
            # no crossing (the pipe ends or turns away): the planned step
            labels = np.where(np.isfinite(t), np.clip(in_mode(t), 0.0, 180.0), planned)
        return labels, planned

    def decide(self, perception: Any) -> _ExpertDecision:
        """Plan the next steps from the true pipe; record features and labels."""
        from pipetrack.sim.vehicle import Pose, execute_step

        v = self.scenario.vehicle
        n_steps = self.scenario.mission.steps_per_image
        features = np.asarray(perception.features, dtype=np.float64)
        visible = np.asarray(perception.visible, dtype=bool)
        n_seg = features.shape[0]
        cap = self._pose
        labels, planned = self.plan_at((cap.x_m, cap.y_m, cap.heading_deg), n_seg, self._rng)
        half_widths = self._half_widths(n_seg)
        executed = planned.copy()
        if self.noise_deg > 0:
            executed = np.clip(
                planned + self.noise_deg * self._rng.standard_normal(n_seg), 0.0, 180.0
            )
        image = len(self.poses) // max(n_steps, 1) + 1
        for k in range(n_seg):
            self.rows.append(
                (image, k + 1, features[k].copy(), float(labels[k]), bool(visible[k]))
            )
        # predict where the vehicle will be at the next capture
        pose, prev = cap, cap.heading_deg
        for k in range(n_steps):
            mv = execute_step(
                pose,
                float(executed[k]),
                capture_heading_deg=cap.heading_deg,
                previous_direction_deg=prev,
                spec=v,
                rng=None,
                capture_pose=Pose(cap.x_m, cap.y_m, cap.heading_deg),
                row=k + 1,
                row_half_width_m=float(half_widths[k]),
            )
            pose, prev = mv.pose, mv.pose.heading_deg
            self.poses.append((pose.x_m, pose.y_m))
        self._pose = pose
        return _ExpertDecision(executed)

    def check(self, result: MissionResult) -> None:
        """Verify the tracked poses against the mission's records.

        Raises
        ------
        PipetrackRuntimeError
            The simulator moved the vehicle elsewhere than the expert predicted.
        """
        from pipetrack.errors import PipetrackRuntimeError

        for step, (x, y) in zip(result.steps, self.poses, strict=False):
            if abs(step.x_m - x) > 1e-6 or abs(step.y_m - y) > 1e-6:
                raise PipetrackRuntimeError(
                    f"geometric expert on {result.scenario!r}: step {step.step} ended at "
                    f"({step.x_m:.4f}, {step.y_m:.4f}) m, the expert predicted "
                    f"({x:.4f}, {y:.4f}) m; the vehicle model changed under it"
                )


def expert_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` as the expert flies it: the ``paper`` schedule, no actuator noise, greedy.

    Parameters
    ----------
    scenario
        Any scenario.

    Returns
    -------
    Scenario
        ``scenario`` itself when it already has all three.
    """
    changes: dict[str, Any] = {}
    if scenario.mission.schedule != "paper":
        changes["mission.schedule"] = "paper"
    if scenario.vehicle.noise_angle_deg or scenario.vehicle.noise_step_frac:
        changes["vehicle.noise_angle_deg"] = 0.0
        changes["vehicle.noise_step_frac"] = 0.0
    if scenario.vehicle.guidance != "greedy":
        # the expert plans its steps itself (pipetrack.sim.guidance.plan_steps
        # on the true pipe): its set points are executed as it planned them
        changes["vehicle.guidance"] = "greedy"
    return scenario.updated(changes) if changes else scenario


def expert_labels(scenario: Scenario) -> Literal["targets", "plan"]:
    """What the expert records: the pipe for a planning vehicle, the steps for a greedy one.

    Parameters
    ----------
    scenario
        The scenario (its ``vehicle.guidance``).

    Returns
    -------
    str
        ``"targets"`` for ``guidance = "plan"``, else ``"plan"``
        (:class:`GeometricExpert`'s ``labels``).
    """
    return "targets" if scenario.vehicle.guidance == "plan" else "plan"
