"""Docstrings of the public API document every parameter (numpydoc).

In the manner of python-control's ``control/tests/docstrings_test.py``: for
every function and class in a public package's ``__all__``, the docstring
exists, and its ``Parameters`` section (``Attributes`` for dataclasses and
named tuples, whose fields are their parameters) names every parameter of
the signature, so a new keyword cannot land undocumented. Entries may group
names (``x_m, y_m``); a class's inherited fields count as documented where a
base class documents them. Protocols are interfaces, not constructors, and
are skipped.
"""

from __future__ import annotations

import importlib
import inspect
import re
from typing import Any

import pytest

PACKAGES = [
    "pipetrack.errors",
    "pipetrack.fuzzy",
    "pipetrack.vision",
    "pipetrack.steering",
    "pipetrack.io",
    "pipetrack.analysis",
    "pipetrack.sim",
    "pipetrack.tuning",
    "pipetrack.synth",
    "pipetrack.learn",
    "pipetrack.plots",
    "pipetrack.foxglove",
    "pipetrack.cluster",
    "pipetrack.vehicle",
]

_HEADING = re.compile(r"^(\w[\w ]*)\n-{3,}$", re.M)


def sections(doc: str) -> dict[str, str]:
    """numpydoc sections of a docstring by heading."""
    out: dict[str, str] = {}
    marks = list(_HEADING.finditer(doc))
    for i, m in enumerate(marks):
        end = marks[i + 1].start() if i + 1 < len(marks) else len(doc)
        out[m.group(1).strip()] = doc[m.end() : end]
    return out


def documented_names(doc: str, headings: tuple[str, ...]) -> set[str]:
    """The names the entries of the given sections document."""
    names: set[str] = set()
    for heading, body in sections(doc).items():
        if heading not in headings:
            continue
        for line in body.splitlines():
            if line.strip() and not line.startswith((" ", "\t")):
                entry = line.split(" : ")[0]
                names.update(n.strip().lstrip("*") for n in entry.split(","))
    return names


def _public(package: str) -> list[tuple[str, Any]]:
    module = importlib.import_module(package)
    out = []
    for name in getattr(module, "__all__", []):
        obj = getattr(module, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            out.append((f"{package}.{name}", obj))
    return out


CASES = [case for package in PACKAGES for case in _public(package)]


def _parameters(obj: Any) -> list[str]:
    target = obj
    if inspect.isclass(obj):
        if getattr(obj, "_is_protocol", False) or issubclass(obj, BaseException):
            return []
        target = obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    return [
        n
        for n, p in sig.parameters.items()
        if n not in ("self", "cls")
        and not n.startswith("_")
        and p.kind is not inspect.Parameter.VAR_POSITIONAL
    ]


@pytest.mark.parametrize(("name", "obj"), CASES, ids=[c[0] for c in CASES])
def test_public_api_documents_every_parameter(name: str, obj: Any) -> None:
    doc = inspect.getdoc(obj)
    assert doc, f"{name}: no docstring"
    params = _parameters(obj)
    if not params:
        return
    documented: set[str] = set()
    owners = obj.__mro__ if inspect.isclass(obj) else (obj,)
    for owner in owners:
        documented |= documented_names(inspect.getdoc(owner) or "", ("Parameters", "Attributes"))
        init = owner.__dict__.get("__init__") if inspect.isclass(owner) else None
        if init is not None:
            documented |= documented_names(inspect.getdoc(init) or "", ("Parameters",))
    missing = [p for p in params if p not in documented]
    assert not missing, f"{name}: parameters not in its docstring: {missing}"


def test_the_check_catches_an_undocumented_keyword() -> None:
    def f(a: int, *, b: int = 0) -> int:
        """Add.

        Parameters
        ----------
        a
            A number.
        """
        return a + b

    doc = inspect.getdoc(f) or ""
    assert documented_names(doc, ("Parameters",)) == {"a"}
    assert [p for p in _parameters(f) if p not in documented_names(doc, ("Parameters",))] == ["b"]
