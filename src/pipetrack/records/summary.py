"""The base of every run summary: a read-only mapping over its JSON view.

:class:`RunSummary` is what :attr:`pipetrack.sim.MissionResult.summary`
(a :class:`pipetrack.sim.MissionSummary`) and
:attr:`pipetrack.analysis.Analysis.summary` (a
:class:`pipetrack.analysis.Summary`) have in common: typed attributes, a
:meth:`~RunSummary.to_dict` giving the JSON-ready dict that the run's
``summary.json`` holds, :meth:`~RunSummary.to_json`, and read access by key
(``summary["n_steps"]``, ``summary.keys()``, ``dict(summary)``) to that same
dict, so code written against the former plain dict keeps working.
"""

from __future__ import annotations

import json
from abc import abstractmethod
from collections.abc import Iterator, Mapping
from typing import Any

__all__ = ["RunSummary"]


class RunSummary(Mapping[str, Any]):
    """A run's summary: attributes, plus read-only mapping access to :meth:`to_dict`.

    Subclasses are frozen dataclasses that implement :meth:`to_dict`. Each
    key lookup rebuilds the dict: for repeated reads, take ``to_dict()``
    once.
    """

    __slots__ = ()

    @abstractmethod
    def to_dict(self) -> dict[str, object]:
        """The summary as plain JSON-ready values (the ``summary.json`` schema)."""

    def to_json(self, *, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (no NaN: undefined values are ``null``).

        Parameters
        ----------
        indent
            Passed to :func:`json.dumps` (``None``: one line).

        Returns
        -------
        str
        """
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())

    def __contains__(self, key: object) -> bool:
        return key in self.to_dict()
