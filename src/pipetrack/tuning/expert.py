"""Expert tuning: fit a steering system to an operator's demonstrations.

Demonstrations CSV format
-------------------------
A UTF-8 CSV file, one row per decision the operator made (one image
segment), with a header row:

* the six input columns ``x1, x2, x3, x4, x5, x6`` (the steering features of
  that segment, as :attr:`pipetrack.vision.Perception.features` gives them;
  when the system's inputs have other names, those names), in any order;
* ``set_point``: the set point the operator chose for that segment, in
  degrees (90 = straight ahead, < 90 left, > 90 right), within the system's
  output range;
* optionally ``weight`` (>= 0, default 1): how much the row counts;
* any other columns (e.g. ``scenario``, ``image``, ``segment``, ``pose_x_m``)
  are kept as provenance and ignored by the fit.

Lines starting with ``#`` are comments (the files pipetrack writes start
with a few, saying how they were made). Empty lines are skipped.

Example::

    # pipetrack demonstrations v1
    x1,x2,x3,x4,x5,x6,set_point,weight,scenario,image,segment
    0.1,0.34,0.1,0.41,0.83,0.79,118.2,1,straight-000,0,0

The fit (:class:`DemonstrationObjective`) minimises the weighted mean
loss of the set-point error over the rows, ``sum_i w_i L(f(x_i) - s_i) /
sum_i w_i``: the squared error in degrees squared, or a Huber loss
(``huber_deg``) that counts errors beyond its threshold linearly.

The simulated expert
--------------------
:func:`record_expert` produces such a file without an operator: a geometric
controller that knows the true pipe drives the simulated vehicle through a
suite of scenarios, and every image's features are logged with the set
points the expert chose (see its docstring). :func:`record_learner` has the
expert label the images another system's flights produce instead (DAgger).
"""

from __future__ import annotations

import csv
import functools
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.sim.guidance import plan_steps
from pipetrack.sim.oracle import pipe_laterals
from pipetrack.steering.fis import set_points_from_features
from pipetrack.tuning.cost import CostWeights, MissionScore, score_mission
from pipetrack.tuning.executor import MapExecutor, SerialExecutor, batched_map, default_workers

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import MissionResult, Scenario
    from pipetrack.tuning.suites import Suite

__all__ = [
    "DEMONSTRATION_VERSION",
    "DemonstrationError",
    "DemonstrationObjective",
    "Demonstrations",
    "ExpertRecording",
    "GeometricExpert",
    "load_demonstrations",
    "parse_demonstrations",
    "plan_steps",
    "record_expert",
    "record_learner",
    "relabel_flight",
    "write_demonstrations",
]

DEMONSTRATION_VERSION = 1
DEFAULT_INPUTS = ("x1", "x2", "x3", "x4", "x5", "x6")
FloatArray = npt.NDArray[np.float64]


class DemonstrationError(ConfigError):
    """A demonstrations CSV file is malformed (names the file and line)."""


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """Demonstrated decisions: features in, chosen set point out.

    Attributes
    ----------
    features
        Shape (n, n_inputs), columns in ``input_names`` order.
    set_points
        Shape (n,), degrees.
    weights
        Shape (n,), >= 0, not all 0.
    input_names
        The feature column names, in order.
    extra
        Provenance columns: name -> one string per row.
    source
        The file they came from, or None.
    """

    features: FloatArray
    set_points: FloatArray
    weights: FloatArray
    input_names: tuple[str, ...] = DEFAULT_INPUTS
    extra: dict[str, tuple[str, ...]] = field(default_factory=dict)
    source: str | None = None

    @classmethod
    def concat(
        cls, parts: Sequence[Demonstrations], *, source: str | None = None
    ) -> Demonstrations:
        """The rows of several sets, in order.

        Parameters
        ----------
        parts
            Sets with the same ``input_names``. A provenance column that a
            set lacks is empty on its rows.
        source
            The result's ``source``.

        Raises
        ------
        DemonstrationError
            No set, or sets with different input names.
        """
        if not parts:
            raise DemonstrationError("concat: got no demonstrations, expected at least one set")
        names = parts[0].input_names
        for i, d in enumerate(parts):
            if d.input_names != names:
                raise DemonstrationError(
                    f"concat: set {i} has inputs {d.input_names}, expected {names}"
                )
        columns = list(dict.fromkeys(k for d in parts for k in d.extra))
        extra = {
            k: tuple(v for d in parts for v in d.extra.get(k, ("",) * len(d))) for k in columns
        }
        return cls(
            features=np.vstack([d.features for d in parts]),
            set_points=np.concatenate([d.set_points for d in parts]),
            weights=np.concatenate([d.weights for d in parts]),
            input_names=names,
            extra=extra,
            source=source,
        )

    def __len__(self) -> int:
        return int(self.set_points.shape[0])

    def rms_error_deg(self, system: FuzzySystem) -> float:
        """Weighted RMS set-point error of ``system`` on these rows, in degrees.

        The prediction is the set point the controller would use: the
        system's output clipped into [0, 180].
        """
        predicted = set_points_from_features(system, self.features)
        err = predicted - self.set_points
        return math.sqrt(float(np.sum(self.weights * err**2) / np.sum(self.weights)))


def _where(path: str | None, line: int | None) -> str:
    where = path if path is not None else "<text>"
    return f"{where}:{line}" if line is not None else where


def load_demonstrations(
    path: str | Path,
    *,
    input_names: Sequence[str] = DEFAULT_INPUTS,
    set_point_range: tuple[float, float] = (0.0, 180.0),
) -> Demonstrations:
    """Read a demonstrations CSV file (format in the module docstring).

    Parameters
    ----------
    path
        The CSV file.
    input_names
        The feature columns expected (the steering system's input names).
    set_point_range
        Allowed range of ``set_point`` (the system's output range).

    Returns
    -------
    Demonstrations

    Raises
    ------
    DemonstrationError
        Missing columns, a non-numeric or out-of-range value, a negative
        weight, no rows: the message names the file, line and column. Also
        a file that cannot be read, or is binary or not UTF-8 (a UTF-8
        byte-order mark, as Excel's "CSV UTF-8" writes, is fine).
    """
    from pipetrack.fuzzy._text import read_text

    p = Path(path)
    text = read_text(p, what="demonstrations file", error=DemonstrationError)
    return parse_demonstrations(
        text, input_names=input_names, set_point_range=set_point_range, source=str(p)
    )


def parse_demonstrations(
    text: str,
    *,
    input_names: Sequence[str] = DEFAULT_INPUTS,
    set_point_range: tuple[float, float] = (0.0, 180.0),
    source: str | None = None,
) -> Demonstrations:
    """Parse demonstrations CSV text; see :func:`load_demonstrations`."""
    names = tuple(input_names)
    rows: list[tuple[int, list[str]]] = []
    header: list[str] | None = None
    header_line = 0
    for lineno, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = [c.strip() for c in next(csv.reader([raw]))]
        if header is None:
            header, header_line = cells, lineno
            continue
        rows.append((lineno, cells))
    if header is None:
        raise DemonstrationError(
            f"{_where(source, None)}: no header row; expected columns "
            f"{', '.join(names)}, set_point"
        )
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        raise DemonstrationError(
            f"{_where(source, header_line)}: duplicate column(s) {', '.join(dupes)}"
        )
    missing = [c for c in (*names, "set_point") if c not in header]
    if missing:
        raise DemonstrationError(
            f"{_where(source, header_line)}: missing column(s) {', '.join(missing)}; expected "
            f"{', '.join(names)}, set_point (and optionally weight)"
        )
    if not rows:
        raise DemonstrationError(f"{_where(source, None)}: no data rows after the header")
    col = {h: i for i, h in enumerate(header)}
    n = len(rows)
    features = np.empty((n, len(names)))
    set_points = np.empty(n)
    weights = np.ones(n)
    extra_names = [h for h in header if h not in (*names, "set_point", "weight")]
    extra: dict[str, list[str]] = {h: [] for h in extra_names}
    lo, hi = set_point_range

    def number(cells: list[str], name: str, lineno: int) -> float:
        try:
            value = float(cells[col[name]])
        except (IndexError, ValueError):
            got = cells[col[name]] if col[name] < len(cells) else "<missing>"
            raise DemonstrationError(
                f"{_where(source, lineno)}: column {name!r}: got {got!r}, expected a number"
            ) from None
        if not math.isfinite(value):
            raise DemonstrationError(
                f"{_where(source, lineno)}: column {name!r}: got {value}, expected a finite number"
            )
        return value

    for r, (lineno, cells) in enumerate(rows):
        if len(cells) != len(header):
            raise DemonstrationError(
                f"{_where(source, lineno)}: {len(cells)} cells, expected {len(header)} "
                "(one per header column)"
            )
        for j, name in enumerate(names):
            features[r, j] = number(cells, name, lineno)
        s = number(cells, "set_point", lineno)
        if not lo <= s <= hi:
            raise DemonstrationError(
                f"{_where(source, lineno)}: column 'set_point': got {s}, expected a value in "
                f"[{lo:g}, {hi:g}]"
            )
        set_points[r] = s
        if "weight" in col:
            w = number(cells, "weight", lineno)
            if w < 0:
                raise DemonstrationError(
                    f"{_where(source, lineno)}: column 'weight': got {w}, expected a value >= 0"
                )
            weights[r] = w
        for h in extra_names:
            extra[h].append(cells[col[h]])
    if not np.any(weights > 0):
        raise DemonstrationError(f"{_where(source, None)}: every weight is 0")
    return Demonstrations(
        features=features,
        set_points=set_points,
        weights=weights,
        input_names=names,
        extra={k: tuple(v) for k, v in extra.items()},
        source=source,
    )


def write_demonstrations(
    path: str | Path,
    demos: Demonstrations,
    *,
    comments: Sequence[str] = (),
) -> Path:
    """Write demonstrations in the CSV format :func:`load_demonstrations` reads.

    Parameters
    ----------
    path
        Destination (parent directories are created).
    demos
        The rows.
    comments
        Lines written as ``# ...`` comments after the format line.

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    buf.write(f"# pipetrack demonstrations v{DEMONSTRATION_VERSION}\n")
    for c in comments:
        buf.write(f"# {c}\n")
    writer = csv.writer(buf, lineterminator="\n")
    extra_names = list(demos.extra)
    writer.writerow([*demos.input_names, "set_point", "weight", *extra_names])
    for i in range(len(demos)):
        writer.writerow(
            [
                *(f"{v:.6g}" for v in demos.features[i]),
                f"{demos.set_points[i]:.4f}",
                f"{demos.weights[i]:g}",
                *(demos.extra[h][i] for h in extra_names),
            ]
        )
    p.write_text(buf.getvalue(), encoding="utf-8")
    return p


@dataclass(frozen=True, eq=False)
class DemonstrationObjective:
    """Weighted mean set-point error on demonstrations, squared or Huber, in degrees squared.

    With ``huber_deg = None`` the cost is the weighted mean of ``e^2``
    (``e = f(x) - s``, degrees). With ``huber_deg = d`` it is the weighted
    mean of the Huber loss, ``e^2`` for ``|e| <= d`` and ``2 d |e| - d^2``
    beyond: rows the system cannot follow (a misperceived segment, a
    position clipped at the universe's edge) then pull on the fit in
    proportion to their error, not its square, so that they do not bend
    the system away from the many rows it can follow.

    A candidate's cost is mostly compiling it (tens of milliseconds; the
    rows themselves are cheap), so a generation's candidates are scored
    through ``executor`` in about one task per worker, each task carrying
    the rows it needs; :class:`~pipetrack.tuning.executor.SerialExecutor`
    scores them in the calling process. Costs never depend on the executor.

    Parameters
    ----------
    demos
        The demonstrations.
    huber_deg
        The Huber loss's threshold in degrees (> 0), or ``None`` for the
        squared error.
    workers_hint
        Workers to size the tasks for (``None`` = this machine's CPUs).
    """

    demos: Demonstrations
    huber_deg: float | None = None
    workers_hint: int | None = None

    def __post_init__(self) -> None:
        if self.huber_deg is not None and not (
            math.isfinite(self.huber_deg) and self.huber_deg > 0
        ):
            raise ConfigError(
                f"huber_deg: got {self.huber_deg}, expected a positive number of degrees or None"
            )

    def losses(self, system: FuzzySystem) -> FloatArray:
        """Per-row loss of ``system`` (deg^2): ``e^2``, or Huber's loss with ``huber_deg``.

        ``e`` is the error of the set point the controller would use (the
        output clipped into [0, 180]).
        """
        return _losses(system, self._rows())

    def _rows(self) -> _Rows:
        return _Rows(
            self.demos.features, self.demos.set_points, self.demos.weights, self.huber_deg
        )

    def evaluate(self, systems: Sequence[FuzzySystem], executor: MapExecutor) -> list[float]:
        """Cost of each system: the weighted mean of :meth:`losses`.

        Parameters
        ----------
        systems
            Candidate systems.
        executor
            Scores them (see the class docstring).

        Returns
        -------
        list of float
        """
        rows = self._rows()
        if isinstance(executor, SerialExecutor) or len(systems) < 2:
            return _costs(rows, list(systems))
        per_task = math.ceil(len(systems) / (self.workers_hint or default_workers()))
        return batched_map(
            executor, functools.partial(_costs, rows), list(systems), batch_size=per_task
        )

    def settings(self) -> dict[str, Any]:
        """Rows, source and a checksum of the data (for resume checks and reports)."""
        import hashlib

        h = hashlib.sha256()
        for arr in (self.demos.features, self.demos.set_points, self.demos.weights):
            h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
        cost = (
            "weighted mean squared set-point error (deg^2)"
            if self.huber_deg is None
            else f"weighted mean Huber loss of the set-point error, threshold {self.huber_deg:g} "
            "deg (deg^2)"
        )
        return {
            "kind": "demonstrations",
            "rows": len(self.demos),
            "source": self.demos.source,
            "sha256": h.hexdigest(),
            "cost": cost,
            "huber_deg": self.huber_deg,
        }


@dataclass(frozen=True)
class _Rows:
    """What scoring a system on demonstrations needs (shipped to workers)."""

    features: FloatArray
    set_points: FloatArray
    weights: FloatArray
    huber_deg: float | None


def _losses(system: FuzzySystem, rows: _Rows) -> FloatArray:
    err = np.abs(set_points_from_features(system, rows.features) - rows.set_points)
    d = rows.huber_deg
    if d is None:
        return np.asarray(err**2)
    return np.asarray(np.where(err <= d, err**2, 2.0 * d * err - d * d))


def _costs(rows: _Rows, systems: list[FuzzySystem]) -> list[float]:
    """Weighted mean loss of each system (a task: module-level, picklable)."""
    w = rows.weights
    total = float(np.sum(w))
    return [float(np.sum(w * _losses(system, rows))) / total for system in systems]


# ---------------------------------------------------------------------------
# The simulated geometric expert
# ---------------------------------------------------------------------------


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

        if noise_deg < 0:
            raise ConfigError(f"noise_deg: got {noise_deg}, expected a value >= 0")
        if labels not in ("targets", "plan"):
            raise ConfigError(f"labels: got {labels!r}, expected 'targets' or 'plan'")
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


@dataclass(frozen=True, eq=False)
class ExpertRecording:
    """What :func:`record_expert` and :func:`record_learner` return.

    Attributes
    ----------
    demos
        The demonstrations (visible segments of every image).
    scores
        The tracking of whoever flew, per scenario. For :func:`record_expert`
        the expert's own: with the vehicle limits and only the rows ahead of
        each capture to go by, it is a practical upper bound for any steering
        system on these scenarios. For :func:`record_learner` the learner's.
    """

    demos: Demonstrations
    scores: tuple[MissionScore, ...]


@dataclass(frozen=True, slots=True)
class _ExpertJob:
    scenario: Scenario
    noise_deg: float
    seed: int
    weights: CostWeights


def _expert_scenario(scenario: Scenario) -> Scenario:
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


def _labels_for(scenario: Scenario) -> Literal["targets", "plan"]:
    """What the expert records: the pipe for a planning vehicle, the steps for a greedy one."""
    return "targets" if scenario.vehicle.guidance == "plan" else "plan"


def _run_expert_jobs(
    jobs: list[_ExpertJob],
) -> list[tuple[list[tuple[int, int, FloatArray, float, bool]], MissionScore]]:
    from pipetrack.sim import run_mission

    out = []
    for job in jobs:
        sc = _expert_scenario(job.scenario)
        labels = _labels_for(job.scenario)
        expert = GeometricExpert(sc, noise_deg=job.noise_deg, seed=job.seed, labels=labels)
        result = run_mission(sc, controller=expert)
        expert.check(result)
        out.append((list(expert.rows), score_mission(result, job.weights)))
    return out


def record_expert(
    suite: Suite,
    *,
    noise_deg: float = 6.0,
    seed: int = 0,
    executor: MapExecutor | None = None,
    weights: CostWeights | None = None,
) -> ExpertRecording:
    """Fly the geometric expert through a suite and log its decisions.

    Parameters
    ----------
    suite
        The scenarios (run with the ``paper`` schedule, without actuator
        noise and with ``"greedy"`` guidance, which the expert's pose
        tracking needs). A scenario whose vehicle plans its own steps
        (``guidance = "plan"``, the default) is labelled with where the pipe
        crosses each step's row (``labels="targets"``), a ``"greedy"`` one
        with the expert's planned steps (:class:`GeometricExpert`).
    noise_deg
        Perturbation of the executed set points (see :class:`GeometricExpert`).
    seed
        Seeds the expert (scenario ``i`` uses ``seed + i``).
    executor
        Runs the missions (``None`` = in this process).
    weights
        Cost weights for the expert's own scores.

    Returns
    -------
    ExpertRecording
        Rows for every visible segment of every image, with provenance
        columns ``scenario``, ``image``, ``segment``.
    """
    from pipetrack.tuning.executor import SerialExecutor

    ex: MapExecutor = SerialExecutor() if executor is None else executor
    w = CostWeights() if weights is None else weights
    jobs = [_ExpertJob(sc, noise_deg, seed + i, w) for i, sc in enumerate(suite.scenarios)]
    results = batched_map(ex, _run_expert_jobs, jobs, max_batch=4)
    return _recording(
        suite, results, source=f"geometric expert on suite {suite.name!r}", who="the expert"
    )


def _recording(
    suite: Suite,
    results: Sequence[tuple[Sequence[tuple[int, int, FloatArray, float, bool]], MissionScore]],
    *,
    source: str,
    who: str,
) -> ExpertRecording:
    """The visible segments' rows of every scenario, with provenance columns, and the scores."""
    feats: list[FloatArray] = []
    labels: list[float] = []
    weights_out: list[float] = []
    extra: dict[str, list[str]] = {"scenario": [], "image": [], "segment": []}
    for (rows, _), sc, sw in zip(results, suite.scenarios, suite.weights, strict=True):
        for image, segment, f, label, visible in rows:
            if not visible:
                continue
            feats.append(f)
            labels.append(label)
            weights_out.append(sw)
            extra["scenario"].append(sc.name)
            extra["image"].append(str(image))
            extra["segment"].append(str(segment))
    if not feats:
        raise ConfigError(
            f"suite {suite.name!r}: {who} recorded no visible segment; expected scenarios "
            "where the pipeline is in view"
        )
    demos = Demonstrations(
        features=np.vstack(feats),
        set_points=np.asarray(labels, dtype=np.float64),
        weights=np.asarray(weights_out, dtype=np.float64),
        input_names=DEFAULT_INPUTS,
        extra={k: tuple(v) for k, v in extra.items()},
        source=source,
    )
    return ExpertRecording(demos=demos, scores=tuple(score for _, score in results))


# ---------------------------------------------------------------------------
# The expert labels the learner's own flights (DAgger)
# ---------------------------------------------------------------------------


def relabel_flight(
    scenario: Scenario,
    result: MissionResult,
    *,
    seed: int = 0,
    labels: Literal["targets", "plan"] | None = None,
) -> list[tuple[int, int, FloatArray, float, bool]]:
    """The geometric expert's labels for every image of a flown mission.

    Whoever flew the mission (a fuzzy system, a pilot), each image's
    segments are labelled with what :class:`GeometricExpert` would have
    answered from that image's capture pose: the states are the flier's,
    the answers the expert's. This is the aggregation step of DAgger (Ross,
    Gordon & Bagnell 2011, "A reduction of imitation learning and structured
    prediction to no-regret online learning"): a system fitted only to the
    expert's own flights never sees the states its own mistakes lead to.

    Parameters
    ----------
    scenario
        The scenario the mission flew (its pipe, vehicle and camera).
    result
        The mission (:func:`pipetrack.sim.run_mission`), with its image records.
    seed
        Seeds the expert's step planner (used where the pipe does not cross
        a segment's row, and for ``"greedy"`` vehicles).
    labels
        What the expert answers (:class:`GeometricExpert`); ``None`` =
        ``"targets"`` for a vehicle that plans its own steps (``guidance =
        "plan"``), ``"plan"`` for a ``"greedy"`` one, as :func:`record_expert`.

    Returns
    -------
    list of (image, segment, features, label, visible)
        One row per segment of every image, 1-based image and segment.

    Raises
    ------
    ConfigError
        A scenario rendered mirrored (``mirror_render``), whose images do
        not show the world the expert measures.
    """
    if scenario.mirror_render:
        raise ConfigError(
            f"scenario {scenario.name!r}: mirror_render is set; the expert labels the "
            "unmirrored world, expected mirror_render = false"
        )
    expert = GeometricExpert(scenario, seed=seed, labels=labels or _labels_for(scenario))
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xDA6]))
    rows: list[tuple[int, int, FloatArray, float, bool]] = []
    for rec in result.images:
        features = np.asarray(rec.features, dtype=np.float64)
        visible = np.asarray(rec.visible, dtype=bool)
        answer, _ = expert.plan_at((rec.x_m, rec.y_m, rec.heading_deg), features.shape[0], rng)
        for k in range(features.shape[0]):
            rows.append((rec.index, k + 1, features[k].copy(), float(answer[k]), bool(visible[k])))
    return rows


@dataclass(frozen=True, slots=True)
class _LearnerJob:
    scenario: Scenario
    system: FuzzySystem
    seed: int
    weights: CostWeights


def _run_learner_jobs(
    jobs: list[_LearnerJob],
) -> list[tuple[list[tuple[int, int, FloatArray, float, bool]], MissionScore]]:
    from pipetrack.sim import run_mission

    out = []
    for job in jobs:
        result = run_mission(job.scenario, fis=job.system)
        rows = relabel_flight(job.scenario, result, seed=job.seed)
        out.append((rows, score_mission(result, job.weights)))
    return out


def record_learner(
    suite: Suite,
    system: FuzzySystem,
    *,
    seed: int = 0,
    executor: MapExecutor | None = None,
    weights: CostWeights | None = None,
) -> ExpertRecording:
    """Fly ``system`` through a suite and have the geometric expert label its images.

    The missions are flown as the scenarios define them (schedule, guidance,
    actuator noise), steered by ``system``; every visible segment is then
    labelled by :func:`relabel_flight`. Added to the expert's own
    demonstrations (:func:`record_expert`) and fitted again, these rows
    teach a system what to do in the states its own errors lead to (DAgger).

    Parameters
    ----------
    suite
        The scenarios.
    system
        The steering system that flies them (the learner).
    seed
        Seeds the expert's planner (scenario ``i`` uses ``seed + i``).
    executor
        Runs the missions (``None`` = in this process).
    weights
        Cost weights for the learner's scores.

    Returns
    -------
    ExpertRecording
        The rows (provenance columns ``scenario``, ``image``, ``segment``)
        and the learner's own score on each scenario.
    """
    from pipetrack.tuning.executor import SerialExecutor

    ex: MapExecutor = SerialExecutor() if executor is None else executor
    w = CostWeights() if weights is None else weights
    jobs = [_LearnerJob(sc, system, seed + i, w) for i, sc in enumerate(suite.scenarios)]
    results = batched_map(ex, _run_learner_jobs, jobs, max_batch=4)
    return _recording(
        suite,
        results,
        source=f"geometric expert labelling {system.name!r} on suite {suite.name!r}",
        who=f"system {system.name!r}",
    )
