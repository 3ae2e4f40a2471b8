"""A mission's summary: the paper's drift figures, tolerance, lost events and timings.

:class:`MissionSummary` is what :attr:`pipetrack.sim.MissionResult.summary`
gives: typed attributes and, like every run summary
(:class:`pipetrack.records.RunSummary`), :meth:`~MissionSummary.to_dict`
(the ``summary.json`` schema: JSON-ready, NaN -> ``None``) and read access
by key. Timing fields (names with ``_ms`` and ``speedup_vs_paper``) are
wall-clock measurements and the only fields that differ between two runs
with the same seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from pipetrack.records.summary import RunSummary
from pipetrack.sim.records import ImageRecord, StepRecord

__all__ = ["PAPER_MS_PER_IMAGE", "MissionSummary", "summarize"]

#: The paper's compute time: about 60 s to reach the output for 5 steps.
PAPER_MS_PER_IMAGE = 60_000.0


@dataclass(frozen=True, slots=True, eq=False)
class MissionSummary(RunSummary):
    """The summary of one mission (values rounded; undefined ones are ``None``).

    Attributes
    ----------
    scenario, fis, schedule, seed, oracle, stop_reason
        What ran (see :class:`pipetrack.sim.MissionResult`).
    completed
        The mission ended at the pipe's end, the envelope's end or the image limit.
    n_images, n_steps, tolerance_cm
        Images captured, steps driven, the drift tolerance.
    steps
        Per step ``{step, y_cm, pipeline_x_cm, vehicle_x_cm, drift_cm,
        drift_pct, cross_track_cm, status, perception, image, set_point,
        heading_deg, within_tolerance, t_s}`` (``status`` is the controller's
        mode, ``perception`` perception's status).
    max_abs_drift_cm, mean_abs_drift_cm, max_drift_pct
        The paper's drift figures over the steps where the drift is defined.
    rms_cross_track_cm, max_abs_cross_track_cm
        Cross-track error over all steps.
    within_tolerance, steps_within_tolerance_pct
        Every step within tolerance; the share of steps that were.
    lost_events, lost_images, search_steps
        Runs of lost images, lost images, steps driven in search mode.
    distance_m, mission_time_s, mean_speed_m_per_s
        Path length, mission time, their ratio.
    decision_ms_median, perceive_ms_median, fuzzy_ms_median, render_ms_median
        Median wall times per image: perceive + decide, perceive, decide, render.
    controller_setup_ms
        Controller setup time before the mission.
    paper_ms_per_image, speedup_vs_paper
        The paper's 60 000 ms per image and ``paper / decision_ms_median``.
    """

    scenario: str
    fis: str
    schedule: str
    seed: int
    oracle: str
    stop_reason: str
    completed: bool
    n_images: int
    n_steps: int
    tolerance_cm: float
    steps: tuple[Mapping[str, Any], ...]
    max_abs_drift_cm: float | None
    mean_abs_drift_cm: float | None
    max_drift_pct: float | None
    rms_cross_track_cm: float | None
    max_abs_cross_track_cm: float | None
    within_tolerance: bool
    steps_within_tolerance_pct: float | None
    lost_events: int
    lost_images: int
    search_steps: int
    distance_m: float | None
    mission_time_s: float | None
    mean_speed_m_per_s: float | None
    decision_ms_median: float | None
    perceive_ms_median: float | None
    fuzzy_ms_median: float | None
    render_ms_median: float | None
    controller_setup_ms: float | None
    paper_ms_per_image: float
    speedup_vs_paper: float | None

    def to_dict(self) -> dict[str, object]:
        """The summary as the JSON-ready dict of ``summary.json`` (keys in attribute order)."""
        out: dict[str, object] = {f.name: getattr(self, f.name) for f in fields(self)}
        out["steps"] = [dict(s) for s in self.steps]
        return out


def _num(v: float, nd: int = 4) -> float | None:
    return None if not math.isfinite(v) else round(float(v), nd)


def _median(values: Sequence[float]) -> float:
    return float(np.median(values)) if len(values) else float("nan")


def _step_row(s: StepRecord) -> dict[str, Any]:
    return {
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


def _distance_m(steps: Sequence[StepRecord], images: Sequence[ImageRecord]) -> float:
    dist = 0.0
    prev = (images[0].x_m, images[0].y_m) if images else None
    for s in steps:
        if prev is not None:
            dist += math.hypot(s.x_m - prev[0], s.y_m - prev[1])
        prev = (s.x_m, s.y_m)
    return dist


def summarize(  # over 80 lines: a flat list of summary fields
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
) -> MissionSummary:
    """The summary of a mission (see :class:`MissionSummary`).

    Parameters
    ----------
    steps, images
        The mission's records.
    scenario, fis, schedule, seed, stop_reason, oracle
        Copied in (see :class:`pipetrack.sim.MissionResult`).
    tolerance_cm
        The drift tolerance.
    setup_ms
        Controller setup time.

    Returns
    -------
    MissionSummary
    """
    drift = np.array([s.drift_cm for s in steps], dtype=np.float64)
    cross = np.array([s.cross_track_cm for s in steps], dtype=np.float64)
    fin = drift[np.isfinite(drift)]
    lost_flags = [im.lost for im in images]
    lost_events = sum(
        1 for i, v in enumerate(lost_flags) if v and (i == 0 or not lost_flags[i - 1])
    )
    dist = _distance_m(steps, images)
    mission_time = steps[-1].t_s if steps else 0.0
    decision = [im.compute_ms for im in images]

    def median_of(stage: str) -> float | None:
        return _num(_median([im.timings_ms.get(stage, math.nan) for im in images]))

    return MissionSummary(
        scenario=scenario,
        fis=fis,
        schedule=schedule,
        seed=seed,
        oracle=oracle,
        stop_reason=stop_reason,
        completed=stop_reason in ("end_of_pipe", "end_of_envelope", "max_images"),
        n_images=len(images),
        n_steps=len(steps),
        tolerance_cm=tolerance_cm,
        steps=tuple(_step_row(s) for s in steps),
        max_abs_drift_cm=_num(float(np.max(np.abs(fin))) if fin.size else math.nan),
        mean_abs_drift_cm=_num(float(np.mean(np.abs(fin))) if fin.size else math.nan),
        max_drift_pct=_num(
            float(np.max(np.abs(fin))) / tolerance_cm * 100 if fin.size else math.nan, 2
        ),
        rms_cross_track_cm=_num(float(np.sqrt(np.mean(cross**2))) if cross.size else math.nan),
        max_abs_cross_track_cm=_num(float(np.max(np.abs(cross))) if cross.size else math.nan),
        within_tolerance=bool(steps) and all(s.within_tolerance for s in steps),
        steps_within_tolerance_pct=_num(
            100.0 * sum(s.within_tolerance for s in steps) / len(steps) if steps else math.nan, 2
        ),
        lost_events=lost_events,
        lost_images=int(sum(lost_flags)),
        search_steps=sum(1 for s in steps if s.mode == "search"),
        distance_m=_num(dist),
        mission_time_s=_num(mission_time, 3),
        mean_speed_m_per_s=_num(dist / mission_time if mission_time > 0 else math.nan),
        decision_ms_median=_num(_median(decision)),
        perceive_ms_median=median_of("perception"),
        fuzzy_ms_median=median_of("decision"),
        render_ms_median=median_of("decode"),
        controller_setup_ms=_num(setup_ms),
        paper_ms_per_image=PAPER_MS_PER_IMAGE,
        speedup_vs_paper=_num(PAPER_MS_PER_IMAGE / _median(decision) if decision else math.nan, 1),
    )
