"""The outcome of a mission (:class:`MissionResult`) and of several (:class:`MissionResults`)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, overload

from pipetrack.sim.output import steps_csv, write_mission
from pipetrack.sim.records import ImageRecord, StepRecord
from pipetrack.sim.scenario import Scenario
from pipetrack.sim.summary import MissionSummary, summarize

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["STOP_REASONS", "MissionResult", "MissionResults"]

#: Why a mission ended (:attr:`MissionResult.stop_reason`), in words for captions.
STOP_REASONS: dict[str, str] = {
    "max_images": "image limit reached",
    "end_of_pipe": "stopped at the pipe's end",
    "end_of_envelope": "reached the envelope's far end",
    "left_envelope": "left the envelope",
    "max_steps": "step limit reached",
}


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
        Per-image records (frame records with the capture pose).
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
    def summary(self) -> MissionSummary:
        """The mission summary (:class:`pipetrack.sim.MissionSummary`).

        Its :meth:`~MissionSummary.to_dict` is the JSON-ready ``summary.json``
        content; keys can also be read directly (``result.summary["n_steps"]``).
        Undefined values are ``None``.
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

    def to_dict(self) -> dict[str, object]:
        """The summary as plain JSON-ready values (what ``summary.json`` holds)."""
        return self.summary.to_dict()

    def to_json(self, *, indent: int | None = 2) -> str:
        """The summary as JSON text (no NaN: undefined values are ``null``)."""
        return self.summary.to_json(indent=indent)

    def table_rows(self) -> list[tuple[int, float, float, float, float]]:
        """Rows of the paper's Tables 1-2 format.

        Returns
        -------
        list of tuple
            ``(step, pipeline x cm, vehicle x cm, drift cm, drift %)`` per
            step, rounded to 0.1 (NaN where the pipe does not cross the row).
        """
        return [
            (
                s.step,
                round(100 * s.pipeline_x_m, 1),
                round(100 * s.x_m, 1),
                round(s.drift_cm, 1),
                round(s.drift_pct, 1),
            )
            for s in self.steps
        ]

    def to_csv(self) -> str:
        """Per-step records as CSV text (columns :data:`pipetrack.sim.CSV_COLUMNS`)."""
        return steps_csv(self.steps)

    def write(self, out_dir: str | Path, *, plot: bool = True) -> dict[str, Path]:
        """Write ``steps.csv``, ``summary.json`` and (optionally) ``path.png``.

        See :func:`pipetrack.sim.output.write_mission`.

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
        return write_mission(self, out_dir, plot=plot)

    def plot(self, *, ax: Any = None) -> Figure:
        """The path plot (see :func:`pipetrack.plots.mission.plot_mission`).

        Parameters
        ----------
        ax
            Axes to draw on; ``None`` makes a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from pipetrack.plots.mission import plot_mission

        fig: Figure = plot_mission(self, ax=ax)
        return fig


class MissionResults(Sequence[MissionResult]):
    """Several missions (e.g. untuned and tuned, or a suite): a sequence with its own plot.

    Parameters
    ----------
    results
        The missions, in order.
    """

    __slots__ = ("_items",)

    def __init__(self, results: Iterable[MissionResult]) -> None:
        self._items = tuple(results)

    @overload
    def __getitem__(self, index: int) -> MissionResult: ...
    @overload
    def __getitem__(self, index: slice) -> MissionResults: ...
    def __getitem__(self, index: int | slice) -> MissionResult | MissionResults:
        if isinstance(index, slice):
            return MissionResults(self._items[index])
        return self._items[index]

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"MissionResults({len(self._items)} missions)"

    def to_dict(self) -> list[dict[str, object]]:
        """Each mission's :meth:`MissionResult.to_dict`, in order."""
        return [r.to_dict() for r in self._items]

    def plot(self, *, titles: Sequence[str] | None = None, ncols: int | None = None) -> Figure:
        """The path plots side by side (see :func:`pipetrack.plots.mission.plot_missions`).

        Parameters
        ----------
        titles
            One title per mission; ``None`` = the default titles.
        ncols
            Columns; ``None`` = all in one row.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from pipetrack.plots.mission import plot_missions

        fig: Figure = plot_missions(self._items, titles=titles, ncols=ncols)
        return fig
