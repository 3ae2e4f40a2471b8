"""The simulator's records: one per step (:class:`StepRecord`) and per image (ImageRecord).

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

Per image it records a :class:`pipetrack.records.FrameRecord`, the record
footage analysis writes for every frame, with the capture pose added
(:class:`ImageRecord` is a subclass).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pipetrack.records.frame import FrameRecord

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim.vehicle import Pose

__all__ = ["CSV_COLUMNS", "ImageRecord", "StepRecord", "image_record", "step_caption"]

#: The columns of ``steps.csv``: one :class:`StepRecord` per row (features as x1..x6).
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

    def to_dict(self) -> dict[str, Any]:
        """The record as plain values: every field, ``features`` as a list (NaN kept).

        Returns
        -------
        dict
            Keyed by the field names, in order (``steps.csv`` flattens the
            features into ``x1..x6`` instead: :meth:`row`).
        """
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["features"] = list(self.features)
        return out


@dataclass(frozen=True, slots=True, eq=False, kw_only=True)
class ImageRecord(FrameRecord):
    """One captured image and the decision made from it: a frame record with the capture pose.

    The fields of :class:`pipetrack.records.FrameRecord` hold what footage
    analysis records for a frame: ``index`` (here the 1-based image number),
    ``timestamp_s`` (mission time of the capture), ``status`` (perception's),
    ``reason`` (perception's explanation), ``features`` (5 rows of x1..x6,
    bottom segment first), ``visible``, ``set_points``, ``set_point``,
    ``mode``, ``band``, ``polarity``, ``end_points``, ``direction_deg`` and
    ``timings_ms`` (``"decode"``: the render, the simulator's frame source;
    ``"perception"``, ``"decision"`` and ``"total"``), not rounded. The
    simulator adds the attributes below.

    Attributes
    ----------
    steps_before
        Steps completed when the image was captured.
    x_m, y_m, heading_deg
        Capture pose.
    lost
        The controller's lost-pipe flag (the pipeline was not in view).
    decision_reason
        The controller's reason string.
    image
        The rendered frame when recorded (``record_images=True``), else ``None``.
    perception_result
        The full perception result when recorded, else ``None``.
    """

    # always present for a simulated image (never an error record):
    features: tuple[tuple[float, ...], ...] = ()
    visible: tuple[bool, ...] = ()
    set_points: tuple[float, ...] = ()
    mode: str = ""
    steps_before: int
    x_m: float
    y_m: float
    heading_deg: float
    lost: bool
    decision_reason: str = ""
    image: NDArray[np.uint8] | None = None
    perception_result: Any = None

    # Compared and hashed by identity, as before the shared record: two
    # captures are never "equal" images (and the frame record's hash would
    # fail on its timings dict).
    __eq__ = object.__eq__
    __hash__ = object.__hash__

    @property
    def compute_ms(self) -> float:
        """Perceive + decide: the time from image to set points."""
        return self.timings_ms.get("perception", 0.0) + self.timings_ms.get("decision", 0.0)

    def to_dict(self) -> dict[str, object]:
        """The frame record's JSON dict (:data:`pipetrack.records.RECORD_KEYS`) and the pose.

        Returns
        -------
        dict
            :meth:`pipetrack.records.FrameRecord.to_dict`, then
            ``steps_before``, ``x_m``, ``y_m``, ``heading_deg``, ``lost``,
            ``decision_reason`` (the image and perception result are left out).
        """
        out = FrameRecord.to_dict(self)
        out.update(
            steps_before=self.steps_before,
            x_m=self.x_m,
            y_m=self.y_m,
            heading_deg=self.heading_deg,
            lost=self.lost,
            decision_reason=self.decision_reason,
        )
        return out

    # -- deprecated names (before the one frame record, issue 20) --------------
    def _old(self, old: str, new: str) -> None:
        warnings.warn(
            f"ImageRecord.{old} is deprecated; use {new}", DeprecationWarning, stacklevel=3
        )

    @property
    def perception(self) -> str:
        """Deprecated: :attr:`status`."""
        self._old("perception", "status")
        return self.status

    @property
    def t_s(self) -> float:
        """Deprecated: :attr:`timestamp_s`."""
        self._old("t_s", "timestamp_s")
        return self.timestamp_s

    @property
    def render_ms(self) -> float:
        """Deprecated: ``timings_ms["decode"]``."""
        self._old("render_ms", 'timings_ms["decode"]')
        return self.timings_ms.get("decode", 0.0)

    @property
    def perceive_ms(self) -> float:
        """Deprecated: ``timings_ms["perception"]``."""
        self._old("perceive_ms", 'timings_ms["perception"]')
        return self.timings_ms.get("perception", 0.0)

    @property
    def decide_ms(self) -> float:
        """Deprecated: ``timings_ms["decision"]``."""
        self._old("decide_ms", 'timings_ms["decision"]')
        return self.timings_ms.get("decision", 0.0)


def _end_points(value: object) -> tuple[tuple[float, float], tuple[float, float]] | None:
    if value is None:
        return None
    near, far = np.asarray(value, dtype=np.float64).reshape(2, 2).tolist()
    return (near[0], near[1]), (far[0], far[1])


def image_record(
    perception: Any,
    decision: Any,
    *,
    index: int,
    timestamp_s: float,
    pose: Pose,
    steps_before: int,
    timings_ms: Mapping[str, float],
    image: NDArray[np.uint8] | None = None,
    record_perception: bool = False,
) -> ImageRecord:
    """The :class:`ImageRecord` of one captured image (values not rounded).

    Parameters
    ----------
    perception
        Perception's result (a :class:`pipetrack.vision.Perception` or alike:
        ``status`` and ``features`` are read, ``visible``, ``reason``,
        ``band``, ``polarity``, ``end_points`` and ``direction_deg`` when
        present).
    decision
        The controller's decision (``set_points``, ``mode``, ``lost``, ``reason``).
    index
        1-based image number.
    timestamp_s
        Mission time of the capture.
    pose
        The capture pose.
    steps_before
        Steps completed before the capture.
    timings_ms
        Stage times (keys :data:`pipetrack.records.TIMING_KEYS`; ``"decode"``
        is the render).
    image
        The rendered frame, to keep with the record.
    record_perception
        Keep ``perception`` itself with the record.

    Returns
    -------
    ImageRecord
    """
    features = np.asarray(perception.features, dtype=np.float64)
    visible = getattr(perception, "visible", None)
    band = getattr(perception, "band", None)
    polarity = getattr(perception, "polarity", None)
    direction = getattr(perception, "direction_deg", None)
    reason = getattr(perception, "reason", None)
    set_points = tuple(float(v) for v in np.asarray(decision.set_points, dtype=np.float64))
    return ImageRecord(
        index=index,
        timestamp_s=timestamp_s,
        status=str(perception.status),  # type: ignore[arg-type] # checked by the record
        reason=None if reason is None else str(reason) or None,
        band=None if band is None else (int(band[0]), int(band[1])),
        polarity=None if polarity is None else str(polarity),
        features=tuple(tuple(row) for row in features.tolist()),
        visible=(
            tuple(np.asarray(visible, dtype=bool).tolist())
            if visible is not None
            else (True,) * len(features)
        ),
        set_points=set_points,
        set_point=set_points[0] if set_points else None,
        mode=str(decision.mode),
        end_points=_end_points(getattr(perception, "end_points", None)),
        direction_deg=None if direction is None else float(direction),
        timings_ms=dict(timings_ms),
        steps_before=steps_before,
        x_m=pose.x_m,
        y_m=pose.y_m,
        heading_deg=pose.heading_deg,
        lost=bool(decision.lost),
        decision_reason=str(decision.reason),
        image=image,
        perception_result=perception if record_perception else None,
    )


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
