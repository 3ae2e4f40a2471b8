"""The fit to demonstrations: a weighted mean set-point loss as a tuning objective.

:class:`DemonstrationObjective` minimises the weighted mean loss of the
set-point error over the rows of :class:`~pipetrack.tuning.demonstrations.Demonstrations`,
``sum_i w_i L(f(x_i) - s_i) / sum_i w_i``: the squared error in degrees
squared, or a Huber loss (``huber_deg``) that counts errors beyond its
threshold linearly.
"""

from __future__ import annotations

import functools
import math
import pickle
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from pipetrack import _checks
from pipetrack.fuzzy import FuzzySystem
from pipetrack.steering.fis import set_points_from_features
from pipetrack.tuning.demonstrations import Demonstrations
from pipetrack.tuning.executor import MapExecutor, SerialExecutor, batched_map, default_workers

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.tuning.parameters import ParameterSpace

__all__ = ["DemonstrationObjective"]

FloatArray = npt.NDArray[np.float64]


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
        if self.huber_deg is not None:
            expected = "a number of degrees > 0 or None"
            _checks.number("huber_deg", self.huber_deg, low=0, low_open=True, expected=expected)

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

    def _per_task(self, n: int) -> int:
        """Candidates per task: about one task per worker (compiling is most of a candidate)."""
        return math.ceil(n / (self.workers_hint or default_workers()))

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
        per_task = self._per_task(len(systems))
        return batched_map(
            executor, functools.partial(_costs, rows), list(systems), batch_size=per_task
        )

    def evaluate_points(
        self, space: ParameterSpace, points: Sequence[FloatArray], executor: MapExecutor
    ) -> list[float]:
        """Cost of ``space.decode(z)`` for each point: :meth:`evaluate`'s numbers.

        The tuner's way in (:class:`~pipetrack.tuning.cmaes.PointObjective`):
        each task carries its points and decodes them itself, so that the
        decoding (about a millisecond a candidate) runs in the workers, not
        serially in the tuner's process between generations.

        Parameters
        ----------
        space
            Decodes the points.
        points
            Normalised points of ``space``.
        executor
            Scores them (see the class docstring).

        Returns
        -------
        list of float
        """
        rows = self._rows()
        if isinstance(executor, SerialExecutor) or len(points) < 2:
            return _costs(rows, [space.decode(z) for z in points])
        per_task = self._per_task(len(points))
        # the rows and the space pickled once, not once a task (a worker keeps the last)
        shipped = pickle.dumps((rows, space), protocol=pickle.HIGHEST_PROTOCOL)
        return batched_map(
            executor, functools.partial(_point_costs, shipped), list(points), batch_size=per_task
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


#: The last (rows, space) a worker unpickled, by its pickle (one generation's
#: tasks all carry the same; results never depend on it).
_SHIPPED: dict[bytes, tuple[_Rows, ParameterSpace]] = {}


def _point_costs(shipped: bytes, points: list[FloatArray]) -> list[float]:
    """:func:`_costs` of the points' systems, decoded here (a task: module-level, picklable)."""
    unpacked = _SHIPPED.get(shipped)
    if unpacked is None:
        unpacked = pickle.loads(shipped)  # our own pickle, from the tuner's process
        _SHIPPED.clear()
        _SHIPPED[shipped] = unpacked
    rows, space = unpacked
    return _costs(rows, [space.decode(z) for z in points])
