"""The steering controller: one image's perception in, five set points out.

The pure core is :func:`pipetrack.steering.fis.set_points_from_features`;
:class:`SteeringController` adds the state a real vehicle needs: where the
pipeline was last seen and how long it has been out of view, for the
lost-pipeline policy (:mod:`pipetrack.steering.policy`).

Segments in which the pipeline is not visible, in an image where it is
visible elsewhere, get their set point from the segments that see it
(:func:`fill_invisible`): by default a buried stretch is interpolated and a
pipe that leaves the side or the top of the picture continues its course,
so the vehicle is never steered towards an empty segment's meaningless
features.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError
from pipetrack.fuzzy import FuzzySystem
from pipetrack.steering.fis import SET_POINT_RANGE, clip_features, load_steering_fis
from pipetrack.steering.policy import LostPolicy, search_side

__all__ = [
    "EXTRAPOLATE_SEGMENTS",
    "Decision",
    "PerceptionLike",
    "SteeringController",
    "fill_invisible",
]

Mode = Literal["track", "hold", "search"]
FillMethod = Literal["extrapolate", "nearest"]
STRAIGHT = 90.0


class PerceptionLike(Protocol):
    """What the controller reads from a perception result."""

    @property
    def features(self) -> npt.NDArray[np.float64]: ...
    @property
    def visible(self) -> npt.NDArray[np.bool_]: ...
    @property
    def status(self) -> str: ...


@dataclass(frozen=True, slots=True)
class Decision:
    """The controller's answer for one image.

    Attributes
    ----------
    set_points
        Shape (5,): set points in [0, 180] for the next steps, bottom segment
        (nearest) first; 90 = straight, < 90 left, > 90 right.
    mode
        ``"track"`` (from the fuzzy system), ``"hold"`` or ``"search"`` (the
        lost-pipeline policy).
    lost
        Whether the pipeline was out of view in this image.
    reason
        Why this mode: e.g. ``"tracking"``, ``"pipeline lost for 2 images:
        searching right"``.
    fired
        Shape (5,): whether any rule fired for the segment (False for the
        segments the policy or a neighbour decided).
    decision_ms
        Wall time of the decision, in milliseconds.
    images_lost
        Images in a row without the pipeline, this one included (0 while
        tracking).
    last_side
        The side the pipeline was last seen on: 1 right, -1 left, 0 not yet
        known (the search turns that way).
    """

    set_points: npt.NDArray[np.float64]
    mode: Mode
    lost: bool
    reason: str
    fired: npt.NDArray[np.bool_]
    decision_ms: float
    images_lost: int = 0
    last_side: int = 0

    @property
    def set_point(self) -> float:
        """The set point to apply now (the nearest segment's)."""
        return float(self.set_points[0])

    def to_dict(self) -> dict[str, object]:
        """The decision as JSON-ready plain Python values."""
        return {
            "set_points": [round(float(s), 4) for s in self.set_points],
            "set_point": round(self.set_point, 4),
            "mode": self.mode,
            "lost": self.lost,
            "reason": self.reason,
            "fired": [bool(f) for f in self.fired],
            "decision_ms": round(self.decision_ms, 4),
        }


#: Extrapolation past the first or last segment that sees the pipe continues
#: from the nearest one with the least-squares slope of this many of the
#: nearest that do (fewer when fewer do): less noisy than the slope of two.
#: Measured with the last release's tuned system on ``holdout`` and
#: ``train-select``: 2 (the two nearest) 94.0 % / 92.5 % within tolerance,
#: 3: 94.5 % / 93.3 %, 4 or 5: 93.0 % / 92.5 % (docs/steering.md).
EXTRAPOLATE_SEGMENTS = 3


def _slope(x: npt.NDArray[np.intp], y: npt.NDArray[np.float64]) -> float:
    """Least-squares slope of ``y`` against ``x`` (at least two distinct ``x``)."""
    dx = x - x.mean()
    return float(np.dot(dx, y - y.mean()) / np.dot(dx, dx))


def _slope_of(x: list[int], y: list[float]) -> float:
    """:func:`_slope` from lists (the means in NumPy's order, the dot products NumPy's)."""
    x_mean = sum(x) / len(x)  # integers: exact, then one division, as NumPy's mean
    y_mean = y[0]
    for v in y[1:]:
        y_mean += v  # NumPy's order (sum() may compensate)
    y_mean /= len(y)
    dx = np.array([v - x_mean for v in x])
    return float(np.dot(dx, np.array([v - y_mean for v in y])) / np.dot(dx, dx))


def _extrapolated(points: list[float], idx: list[int]) -> list[float]:
    """:func:`fill_invisible`'s ``"extrapolate"`` on lists of finite floats, the same floats.

    ``np.interp`` between the visible segments (``slope * (x - x_j) + y_j``),
    the slope of :data:`EXTRAPOLATE_SEGMENTS` beyond them, ``np.clip``.
    """
    n = len(points)
    known = [points[i] for i in idx]
    out = list(known[:1] * idx[0])  # (replaced below)
    for j in range(len(idx) - 1):
        x0, x1, y0, y1 = idx[j], idx[j + 1], known[j], known[j + 1]
        out.append(y0)
        slope = (y1 - y0) / (x1 - x0)
        out += [slope * (x - x0) + y0 for x in range(x0 + 1, x1)]
    out.append(known[-1])
    out += known[-1:] * (n - 1 - idx[-1])
    if idx[0] > 0:
        slope = _slope_of(idx[:EXTRAPOLATE_SEGMENTS], known[:EXTRAPOLATE_SEGMENTS])
        for x in range(idx[0]):
            out[x] = known[0] + slope * (x - idx[0])
    if idx[-1] < n - 1:
        slope = _slope_of(idx[-EXTRAPOLATE_SEGMENTS:], known[-EXTRAPOLATE_SEGMENTS:])
        for x in range(idx[-1] + 1, n):
            out[x] = known[-1] + slope * (x - idx[-1])
    out = [0.0 if v < 0.0 else (180.0 if v > 180.0 else v) for v in out]
    for i, v in zip(idx, known, strict=True):
        out[i] = v
    return out


def fill_invisible(
    set_points: npt.NDArray[np.float64],
    visible: npt.NDArray[np.bool_],
    *,
    method: FillMethod = "extrapolate",
) -> npt.NDArray[np.float64]:
    """Give the segments that do not see the pipe a set point from those that do.

    Parameters
    ----------
    set_points
        Shape (k,), one per segment, bottom first.
    visible
        Shape (k,).
    method
        ``"extrapolate"`` (default): a segment between two that see the pipe
        takes the straight-line interpolation of their set points (a buried
        stretch); a segment beyond the last (or before the first) one that
        sees it continues from the nearest that does, with the least-squares
        slope of the :data:`EXTRAPOLATE_SEGMENTS` (3) nearest that do, or of
        both when two do (a pipe that leaves the side or the top of the
        picture keeps its course), clipped into [0, 180]; with a single
        visible segment, its value.
        ``"nearest"``: the set point of the nearest visible segment (ties go
        to the lower one).

    Returns
    -------
    numpy.ndarray
        A copy with the invisible segments filled (unchanged when none or all
        are visible).
    """
    idx = np.flatnonzero(visible)
    if idx.size == 0 or idx.size == visible.size:
        return set_points.copy()
    pos = np.arange(visible.size)
    if method == "nearest" or idx.size == 1:
        nearest = idx[np.argmin(np.abs(pos[:, None] - idx[None, :]), axis=1)]
        filled: npt.NDArray[np.float64] = set_points[nearest]
        return filled
    if set_points.dtype == np.float64 and np.isfinite(set_points).all():
        return np.array(_extrapolated(set_points.tolist(), idx.tolist()))
    known = set_points[idx]
    out = np.interp(pos, idx, known)
    low, high = pos < idx[0], pos > idx[-1]
    if low.any():
        slope = _slope(idx[:EXTRAPOLATE_SEGMENTS], known[:EXTRAPOLATE_SEGMENTS])
        out[low] = known[0] + slope * (pos[low] - idx[0])
    if high.any():
        slope = _slope(idx[-EXTRAPOLATE_SEGMENTS:], known[-EXTRAPOLATE_SEGMENTS:])
        out[high] = known[-1] + slope * (pos[high] - idx[-1])
    result: npt.NDArray[np.float64] = np.clip(out, 0.0, 180.0)
    result[idx] = known
    return result


@dataclass
class SteeringController:
    """Turn perception results into set points, with a lost-pipeline policy.

    Parameters
    ----------
    fis
        The steering system: a :class:`~pipetrack.fuzzy.FuzzySystem`, a path
        to a ``.fis``/``.fcl``/``.fll`` file, ``"paper"`` (the paper's untuned
        system), ``"paper_tuned"``, or ``None`` for the shipped tuned
        ``paper_tuned.fis`` (:data:`~pipetrack.steering.fis.DEFAULT_FIS`).
    lost_policy
        What to do when the pipeline is out of view.
    fill
        How segments that do not see the pipe, in an image where others do,
        get a set point: ``"extrapolate"`` (default) or ``"nearest"``
        (:func:`fill_invisible`).

    Examples
    --------
    >>> from pipetrack.steering import SteeringController
    >>> ctrl = SteeringController()                       # doctest: +SKIP
    >>> decision = ctrl.decide(pipetrack.vision.perceive(frame))  # doctest: +SKIP
    >>> decision.set_points                               # doctest: +SKIP
    """

    fis: FuzzySystem | str | Path | None = None
    lost_policy: LostPolicy = field(default_factory=LostPolicy)
    fill: FillMethod = "extrapolate"
    system: FuzzySystem = field(init=False, repr=False)
    _images_lost: int = field(default=0, init=False, repr=False)
    _last_side: int = field(default=0, init=False, repr=False)
    # (system, lo, hi): the input bounds of clip_features, for the system they are of
    _bounds: tuple[FuzzySystem, npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = field(
        default=None, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        if self.fill not in ("extrapolate", "nearest"):
            raise ConfigError(f"fill: expected 'extrapolate' or 'nearest', got {self.fill!r}")
        self.system = load_steering_fis(self.fis)

    def _clipped(self, features: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """:func:`~pipetrack.steering.fis.clip_features`, with the system's bounds kept."""
        bounds = self._bounds
        if bounds is None or bounds[0] is not self.system:
            lo = np.array([v.range[0] for v in self.system.inputs])
            hi = np.array([v.range[1] for v in self.system.inputs])
            bounds = self._bounds = (self.system, lo, hi)
        _, lo, hi = bounds
        if features.shape[-1:] != lo.shape:
            return clip_features(self.system, features)  # the engine names the shape error
        clipped: npt.NDArray[np.float64] = np.minimum(np.maximum(features, lo), hi)
        return clipped

    def reset(self) -> None:
        """Forget where the pipeline was last seen (a new mission)."""
        self._images_lost = 0
        self._last_side = 0

    def decide(self, perception: PerceptionLike) -> Decision:
        """Decide the set points for one image.

        Parameters
        ----------
        perception
            A :class:`pipetrack.vision.Perception` (or anything with
            ``features`` (k, 6), ``visible`` (k,) and ``status``).

        Returns
        -------
        Decision
        """
        start = time.perf_counter()
        features = np.asarray(perception.features, dtype=np.float64)
        visible = np.asarray(perception.visible, dtype=bool)
        n = features.shape[0]
        sees: list[bool] = visible.tolist()  # plain bools: cheaper than NumPy on 5 values
        n_visible = sees.count(True)
        too_few = 0 < n_visible < min(self.lost_policy.min_segments, n)
        if perception.status == "lost" or n_visible == 0 or too_few:
            self._images_lost += 1
            mode, side = search_side(
                self.lost_policy, images_lost=self._images_lost, last_side=self._last_side
            )
            angle = 0.0 if mode == "hold" else side * self.lost_policy.search_angle_deg
            where = {-1: "left", 1: "right", 0: "ahead"}[side]
            seen = (
                f" (seen in {n_visible} of {n} segments, fewer than min_segments "
                f"{self.lost_policy.min_segments})"
                if too_few and perception.status != "lost"
                else ""
            )
            reason = f"pipeline lost for {self._images_lost} image(s){seen}: " + (
                "holding course" if mode == "hold" else f"searching {where}"
            )
            return Decision(
                set_points=np.full(n, STRAIGHT + angle),
                mode="hold" if mode == "hold" else "search",
                lost=True,
                reason=reason,
                fired=np.zeros(n, dtype=bool),
                decision_ms=(time.perf_counter() - start) * 1e3,
                images_lost=self._images_lost,
                last_side=self._last_side,
            )
        # a system that clips its inputs does what _clipped does (clip_features), bit for bit
        clips = self.system.range_policy == "clip"
        outputs, fired_any = self.system.evaluate_fired(
            features if clips else self._clipped(features)
        )
        raw = outputs[:, 0].clip(*SET_POINT_RANGE)  # a new array
        fired = fired_any[:, 0] & visible
        points = raw if n_visible == n else fill_invisible(raw, visible, method=self.fill)
        self._images_lost = 0
        far = n - 1 - sees[::-1].index(True)  # the farthest segment that sees the pipe
        x5, x6 = features[far, 4:6].tolist()
        offset = (x5 + x6) / 2 - 0.5  # their mean, as np.mean adds and divides
        if abs(offset) > 1e-9:
            self._last_side = 1 if offset > 0 else -1
        reason = "tracking" if perception.status == "found" else f"tracking ({perception.status})"
        return Decision(
            set_points=points,
            mode="track",
            lost=False,
            reason=reason,
            fired=fired,
            decision_ms=(time.perf_counter() - start) * 1e3,
            images_lost=0,
            last_side=self._last_side,
        )
