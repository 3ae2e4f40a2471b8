"""Mission records and metrics: per-step records, drift, the paper's tables.

Per step the mission records the pose, the set point and how it was
executed, the image features behind it, the controller's mode, and three
error measures against the true pipeline:

* **drift** (the paper's Tables 1-2): ``vehicle x - pipeline x`` at the
  step's ``y``, in cm; NaN where the pipe does not cross that row;
* **percentage of drift**: ``|drift| / tolerance x 100`` (8 cm -> 100 %);
* **cross-track error**: signed distance to the nearest point of the
  centreline, positive to the right of the pipe's direction.

A step is within tolerance when ``|drift|`` (where defined) and
``|cross-track|`` are both at most the tolerance; since the distance to a
curve is never more than the horizontal distance to one of its points,
this is the paper's criterion wherever the drift is defined.

The summary is a plain dict (JSON-ready, NaN -> ``None``) with the keys
listed in :meth:`MissionResult.summary`. Timing fields (keys with ``_ms``
and ``speedup_vs_paper``) are wall-clock measurements and the only fields
that differ between two runs with the same seed.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pipetrack.sim.scenario import Scenario

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "PAPER_MS_PER_IMAGE",
    "STOP_REASONS",
    "ImageRecord",
    "MissionResult",
    "StepRecord",
    "step_caption",
    "summarize",
]

#: The paper's compute time: about 60 s to reach the output for 5 steps.
PAPER_MS_PER_IMAGE = 60_000.0

#: Why a mission ended (:attr:`MissionResult.stop_reason`), in words for captions.
STOP_REASONS: dict[str, str] = {
    "max_images": "image limit reached",
    "end_of_pipe": "stopped at the pipe's end",
    "end_of_envelope": "reached the envelope's far end",
    "left_envelope": "left the envelope",
    "max_steps": "step limit reached",
}

CSV_COLUMNS: tuple[str, ...] = (
    "step",
    "image",
    "segment",
    "x_m",
    "y_m",
    "heading_deg",
    "set_point",
    "theta_deg",
    "limited",
    "mode",
    "perception",
    "visible",
    "x1",
    "x2",
    "x3",
    "x4",
    "x5",
    "x6",
    "pipeline_x_m",
    "drift_cm",
    "drift_pct",
    "cross_track_cm",
    "arc_m",
    "within_tolerance",
    "t_s",
    "compute_ms",
)


@dataclass(frozen=True)
class StepRecord:
    """One step of a mission.

    Attributes
    ----------
    step
        1-based step number.
    image
        1-based number of the image whose decision drove this step.
    segment
        1-based image segment (bottom = 1) whose set point was used.
    x_m, y_m, heading_deg
        Pose after the step (heading = travel direction).
    set_point
        Commanded set point (90 = straight).
    theta_deg
        Executed direction relative to the capture heading, after the limits.
    limited
        A step-angle or turn-rate limit cut the command.
    mode
        The controller's mode: ``"track"``, ``"hold"`` or ``"search"``.
    perception
        The perception status of the image: ``"found"``, ``"lost"``,
        ``"low_confidence"``.
    visible
        Whether the segment saw the pipeline.
    features
        The segment's FIS inputs ``(x1, ..., x6)``.
    pipeline_x_m
        The pipeline's x at the step's y (NaN if it does not cross that row).
    drift_cm
        ``vehicle x - pipeline x``, cm (NaN where undefined).
    drift_pct
        ``|drift| / tolerance x 100``.
    cross_track_cm
        Signed distance to the centreline, cm.
    arc_m
        Arc length of the nearest centreline point.
    within_tolerance
        Both errors within the tolerance.
    t_s
        Mission time at the end of the step.
    compute_ms
        Perceive + decide wall time of the image behind the step.
    """

    step: int
    image: int
    segment: int
    x_m: float
    y_m: float
    heading_deg: float
    set_point: float
    theta_deg: float
    limited: bool
    mode: str
    perception: str
    visible: bool
    features: tuple[float, ...]
    pipeline_x_m: float
    drift_cm: float
    drift_pct: float
    cross_track_cm: float
    arc_m: float
    within_tolerance: bool
    t_s: float
    compute_ms: float

    def row(self) -> dict[str, Any]:
        """The record as a flat dict keyed by :data:`CSV_COLUMNS`."""
        out: dict[str, Any] = {
            k: getattr(self, k) for k in CSV_COLUMNS if not k.startswith("x") or k == "x_m"
        }
        for i, v in enumerate(self.features, start=1):
            out[f"x{i}"] = v
        return {k: out[k] for k in CSV_COLUMNS}


@dataclass(frozen=True, eq=False)
class ImageRecord:
    """One captured image and the decision made from it.

    Attributes
    ----------
    index
        1-based image number.
    steps_before
        Steps completed when the image was captured.
    x_m, y_m, heading_deg
        Capture pose.
    t_s
        Capture time.
    perception
        Perception status; ``reason`` says why.
    reason
        The controller's reason string.
    mode
        The controller's mode.
    lost
        The pipeline was not in view.
    set_points
        The decision's set points (bottom segment first).
    features
        ``(n_segments, 6)`` features.
    visible
        ``(n_segments,)`` per-segment visibility.
    render_ms, perceive_ms, decide_ms
        Wall times of the three stages.
    image
        The rendered frame when recorded (``record_images=True``), else ``None``.
    perception_result
        The full perception result when recorded, else ``None``.
    """

    index: int
    steps_before: int
    x_m: float
    y_m: float
    heading_deg: float
    t_s: float
    perception: str
    reason: str
    mode: str
    lost: bool
    set_points: tuple[float, ...]
    features: NDArray[np.float64]
    visible: NDArray[np.bool_]
    render_ms: float
    perceive_ms: float
    decide_ms: float
    image: NDArray[np.uint8] | None = None
    perception_result: Any = None

    @property
    def compute_ms(self) -> float:
        """Perceive + decide: the time from image to set points."""
        return self.perceive_ms + self.decide_ms


def step_caption(step: StepRecord) -> str:
    """One step's error in words: the drift, or the cross-track error where the drift is undefined.

    Parameters
    ----------
    step
        The step.

    Returns
    -------
    str
        ``"drift +1.2 cm"`` or, where the pipe does not cross the step's row
        (e.g. at the pipe's end), ``"cross-track -0.4 cm"``.
    """
    if math.isfinite(step.drift_cm):
        return f"drift {step.drift_cm:+.1f} cm"
    return f"cross-track {step.cross_track_cm:+.1f} cm"


def _num(v: float, nd: int = 4) -> float | None:
    return None if not math.isfinite(v) else round(float(v), nd)


def _median(values: Sequence[float]) -> float:
    return float(np.median(values)) if len(values) else float("nan")


def summarize(
    steps: Sequence[StepRecord],
    images: Sequence[ImageRecord],
    *,
    scenario: str,
    fis: str,
    schedule: str,
    seed: int,
    stop_reason: str,
    tolerance_cm: float,
    setup_ms: float = 0.0,
    oracle: str = "off",
) -> dict[str, Any]:
    """The JSON-ready summary of a mission (see :meth:`MissionResult.summary`)."""
    drift = np.array([s.drift_cm for s in steps], dtype=np.float64)
    cross = np.array([s.cross_track_cm for s in steps], dtype=np.float64)
    fin = drift[np.isfinite(drift)]
    lost_flags = [im.lost for im in images]
    lost_events = sum(
        1 for i, v in enumerate(lost_flags) if v and (i == 0 or not lost_flags[i - 1])
    )
    dist = 0.0
    prev: tuple[float, float] | None = None
    for im in images[:1]:
        prev = (im.x_m, im.y_m)
    for s in steps:
        if prev is not None:
            dist += math.hypot(s.x_m - prev[0], s.y_m - prev[1])
        prev = (s.x_m, s.y_m)
    mission_time = steps[-1].t_s if steps else 0.0
    decision = [im.compute_ms for im in images]
    within = bool(steps) and all(s.within_tolerance for s in steps)
    out: dict[str, Any] = {
        "scenario": scenario,
        "fis": fis,
        "schedule": schedule,
        "seed": seed,
        "oracle": oracle,
        "stop_reason": stop_reason,
        "completed": stop_reason in ("end_of_pipe", "end_of_envelope", "max_images"),
        "n_images": len(images),
        "n_steps": len(steps),
        "tolerance_cm": tolerance_cm,
        "steps": [
            {
                "step": s.step,
                "y_cm": _num(100 * s.y_m, 2),
                "pipeline_x_cm": _num(100 * s.pipeline_x_m, 2),
                "vehicle_x_cm": _num(100 * s.x_m, 2),
                "drift_cm": _num(s.drift_cm, 2),
                "drift_pct": _num(s.drift_pct, 1),
                "cross_track_cm": _num(s.cross_track_cm, 2),
                "status": s.mode,
                "perception": s.perception,
                "image": s.image,
                "set_point": _num(s.set_point, 3),
                "heading_deg": _num(s.heading_deg, 3),
                "within_tolerance": s.within_tolerance,
                "t_s": _num(s.t_s, 3),
            }
            for s in steps
        ],
        "max_abs_drift_cm": _num(float(np.max(np.abs(fin))) if fin.size else math.nan),
        "mean_abs_drift_cm": _num(float(np.mean(np.abs(fin))) if fin.size else math.nan),
        "max_drift_pct": _num(
            float(np.max(np.abs(fin))) / tolerance_cm * 100 if fin.size else math.nan, 2
        ),
        "rms_cross_track_cm": _num(float(np.sqrt(np.mean(cross**2))) if cross.size else math.nan),
        "max_abs_cross_track_cm": _num(float(np.max(np.abs(cross))) if cross.size else math.nan),
        "within_tolerance": within,
        "steps_within_tolerance_pct": _num(
            100.0 * sum(s.within_tolerance for s in steps) / len(steps) if steps else math.nan, 2
        ),
        "lost_events": lost_events,
        "lost_images": int(sum(lost_flags)),
        "search_steps": sum(1 for s in steps if s.mode == "search"),
        "distance_m": _num(dist),
        "mission_time_s": _num(mission_time, 3),
        "mean_speed_m_per_s": _num(dist / mission_time if mission_time > 0 else math.nan),
        "decision_ms_median": _num(_median(decision)),
        "perceive_ms_median": _num(_median([im.perceive_ms for im in images])),
        "fuzzy_ms_median": _num(_median([im.decide_ms for im in images])),
        "render_ms_median": _num(_median([im.render_ms for im in images])),
        "controller_setup_ms": _num(setup_ms),
        "paper_ms_per_image": PAPER_MS_PER_IMAGE,
        "speedup_vs_paper": _num(
            PAPER_MS_PER_IMAGE / _median(decision) if decision else math.nan, 1
        ),
    }
    return out


@dataclass(frozen=True, eq=False)
class MissionResult:
    """The outcome of :func:`pipetrack.sim.run_mission`.

    Attributes
    ----------
    scenario
        The scenario's name.
    fis
        The fuzzy system used (a path, or the system's name).
    steps
        Per-step records.
    images
        Per-image records.
    schedule
        ``"paper"`` or ``"pipelined"``.
    seed
        The seed the mission ran with.
    stop_reason
        ``"max_images"``, ``"end_of_pipe"``, ``"end_of_envelope"``,
        ``"left_envelope"`` or ``"max_steps"`` (:data:`STOP_REASONS`). At
        ``"end_of_pipe"`` the last step ends where the vehicle reached the
        line across the pipe's end: the step that passed it was cut there.
    spec
        The full scenario.
    setup_ms
        Wall time to set the controller up (load the system, build the
        fuzzy engine's tables with one neutral decision), before the mission.
    oracle
        ``"off"``, or the oracle that replaced perception's measurements
        (:mod:`pipetrack.sim.oracle`).
    """

    scenario: str
    fis: str
    steps: tuple[StepRecord, ...]
    images: tuple[ImageRecord, ...]
    schedule: str
    seed: int
    stop_reason: str
    spec: Scenario = field(repr=False)
    setup_ms: float = 0.0
    oracle: str = "off"

    @cached_property
    def summary(self) -> dict[str, Any]:
        """The mission summary, JSON-ready.

        Keys: ``scenario``, ``fis``, ``schedule``, ``seed``, ``oracle``, ``stop_reason``,
        ``completed``, ``n_images``, ``n_steps``, ``tolerance_cm``, ``steps``
        (a list of ``{step, y_cm, pipeline_x_cm, vehicle_x_cm, drift_cm,
        drift_pct, cross_track_cm, status, perception, image, set_point,
        heading_deg, within_tolerance, t_s}``), ``max_abs_drift_cm``,
        ``mean_abs_drift_cm``, ``max_drift_pct``, ``rms_cross_track_cm``,
        ``max_abs_cross_track_cm``, ``within_tolerance``,
        ``steps_within_tolerance_pct``, ``lost_events``, ``lost_images``,
        ``search_steps``, ``distance_m``, ``mission_time_s``,
        ``mean_speed_m_per_s``, ``decision_ms_median`` (perceive + decide per
        image), ``perceive_ms_median``, ``fuzzy_ms_median``,
        ``render_ms_median``, ``controller_setup_ms``, ``paper_ms_per_image`` (60 000) and
        ``speedup_vs_paper``. Undefined values are ``None``.
        """
        return summarize(
            self.steps,
            self.images,
            scenario=self.scenario,
            fis=self.fis,
            schedule=self.schedule,
            seed=self.seed,
            stop_reason=self.stop_reason,
            tolerance_cm=self.spec.envelope.tolerance_cm,
            setup_ms=self.setup_ms,
            oracle=self.oracle,
        )

    def to_json(self, *, indent: int | None = 2) -> str:
        """The summary as JSON text (no NaN: undefined values are ``null``)."""
        return json.dumps(self.summary, indent=indent, allow_nan=False)

    def table_rows(self) -> list[tuple[int, float, float, float, float]]:
        """Rows of the paper's Tables 1-2 format.

        Returns
        -------
        list of tuple
            ``(step, pipeline x cm, vehicle x cm, drift cm, drift %)`` per
            step, rounded to 0.1 (NaN where the pipe does not cross the row).
        """
        rows = []
        for s in self.steps:
            rows.append(
                (
                    s.step,
                    round(100 * s.pipeline_x_m, 1),
                    round(100 * s.x_m, 1),
                    round(s.drift_cm, 1),
                    round(s.drift_pct, 1),
                )
            )
        return rows

    def to_csv(self) -> str:
        """Per-step records as CSV text (columns :data:`CSV_COLUMNS`)."""
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
        writer.writeheader()
        for s in self.steps:
            row = s.row()
            writer.writerow(
                {
                    k: (f"{v:.6g}" if isinstance(v, float) and not isinstance(v, bool) else v)
                    for k, v in row.items()
                }
            )
        return buf.getvalue()

    def write(self, out_dir: str | Path, *, plot: bool = True) -> dict[str, Path]:
        """Write ``steps.csv``, ``summary.json`` and (optionally) ``path.png``.

        Parameters
        ----------
        out_dir
            Folder (created).
        plot
            Also write the path plot (imports matplotlib).

        Returns
        -------
        dict
            ``{"csv": ..., "json": ..., "plot": ...}`` paths written.
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        paths = {"csv": folder / "steps.csv", "json": folder / "summary.json"}
        paths["csv"].write_text(self.to_csv(), encoding="utf-8")
        paths["json"].write_text(self.to_json() + "\n", encoding="utf-8")
        if plot:
            fig = self.plot()
            paths["plot"] = folder / "path.png"
            fig.savefig(paths["plot"], dpi=120)
            import matplotlib.pyplot as plt

            plt.close(fig)
        return paths

    def plot(self, *, ax: Any = None) -> Figure:
        """The path plot (see :func:`pipetrack.plots.mission.plot_mission`)."""
        from pipetrack.plots.mission import plot_mission

        fig: Figure = plot_mission(self, ax=ax)
        return fig
