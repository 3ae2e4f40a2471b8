"""Frozen dataclasses made without their generated ``__init__``, for results made once per frame.

A frozen dataclass's ``__init__`` stores each field with one
``object.__setattr__`` call; for a perception of 20 fields that is about
8 us of the 1 ms a 720p frame's perception costs (issue 24). When that
``__init__`` does nothing else (no ``__post_init__``, no ``InitVar``, no
default factory, no slots), filling a new instance's ``__dict__`` makes
an equal object: :func:`stored` does that, and :func:`replaced` is
:func:`dataclasses.replace` the same way. Both check the class once (its
fields and defaults are cached) and raise ``TypeError`` for one they
cannot make faithfully, so a later ``__post_init__`` cannot be skipped
silently.

This module imports the standard library only.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

__all__ = ["replaced", "stored"]

T = TypeVar("T")


#: What :func:`_layout` found for each class: its field names, plain defaults, names as a set.
_LAYOUTS: dict[type, tuple[tuple[str, ...], dict[str, Any], frozenset[str]]] = {}


def _layout(cls: type) -> tuple[tuple[str, ...], dict[str, Any], frozenset[str]]:
    """The field names of ``cls``, its plain defaults and the names as a set, once checked."""
    known = _LAYOUTS.get(cls)
    if known is not None:
        return known
    name = cls.__qualname__
    params = getattr(cls, "__dataclass_params__", None)
    if not isinstance(cls, type) or params is None or not params.frozen:
        raise TypeError(f"{name}: expected a frozen dataclass")
    if not params.init:
        raise TypeError(f"{name}: its __init__ is not the generated one")
    if hasattr(cls, "__post_init__") or "__slots__" in cls.__dict__:
        raise TypeError(f"{name}: its __init__ does more than store the fields")
    defaults: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.default_factory is not dataclasses.MISSING:
            raise TypeError(f"{name}.{f.name}: a default factory is not stored")
        if f.default is not dataclasses.MISSING:
            defaults[f.name] = f.default
    names = tuple(f.name for f in dataclasses.fields(cls))
    if any(not f.init for f in dataclasses.fields(cls)):
        raise TypeError(f"{name}: a field outside __init__ is not stored")
    _LAYOUTS[cls] = layout = (names, defaults, frozenset(names))
    return layout


def stored(cls: type[T], /, **values: Any) -> T:
    """``cls(**values)`` for a frozen dataclass, without calling its ``__init__``.

    Parameters
    ----------
    cls
        A frozen dataclass whose ``__init__`` only stores its fields.
    **values
        Every field without a default, and any with one.

    Returns
    -------
    object
        An instance equal to ``cls(**values)``. The values are not checked,
        as the generated ``__init__`` does not check them either.

    Raises
    ------
    TypeError
        If ``cls`` is not such a dataclass, or a field is missing or unknown.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Point:
    ...     x: float
    ...     y: float = 0.0
    >>> stored(Point, x=1.0) == Point(1.0)
    True
    """
    names, defaults, name_set = _layout(cls)
    out = object.__new__(cls)
    state = out.__dict__
    state.update(defaults)
    state.update(values)
    if state.keys() != name_set:
        _check_names(cls, names, defaults, values)
    return out


def replaced(obj: T, /, **changes: Any) -> T:
    """:func:`dataclasses.replace` for a frozen dataclass :func:`stored` can make.

    The fields come from the instance's ``__dict__`` (a frozen dataclass
    without slots keeps them there), so values cached on the instance by a
    :func:`functools.cached_property` are not carried over.
    """
    cls = type(obj)
    names = _layout(cls)[0]
    state = obj.__dict__
    values = {name: state[name] for name in names}
    values.update(changes)
    return stored(cls, **values)


def _check_names(
    cls: type, names: tuple[str, ...], defaults: dict[str, Any], values: dict[str, Any]
) -> None:
    """Raise the ``TypeError`` of a missing or unknown field."""
    name = cls.__qualname__
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise TypeError(f"{name}: unknown field {unknown[0]!r}")
    missing = [n for n in names if n not in values and n not in defaults]
    if missing:
        raise TypeError(f"{name}: missing field {missing[0]!r}")
