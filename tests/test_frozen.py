"""``pipetrack._frozen``: frozen dataclasses made without ``__init__`` equal the made ones."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from pipetrack._frozen import replaced, stored
from pipetrack.vision import Perception, perceive
from pipetrack.vision.axis_filter import AxisStep
from pipetrack.vision.regions import ComponentStats
from pipetrack.vision.threshold import Threshold
from pipetrack.vision.tracker import TrackedPerception


@dataclass(frozen=True)
class _Point:
    x: float
    y: float = 0.0
    tags: tuple[str, ...] = ()


def test_stored_equals_the_constructor_with_defaults() -> None:
    assert stored(_Point, x=1.5) == _Point(1.5)
    assert stored(_Point, x=1.5, y=2.0, tags=("a",)) == _Point(1.5, 2.0, ("a",))
    with pytest.raises(dataclasses.FrozenInstanceError):
        stored(_Point, x=1.0).x = 2.0  # type: ignore[misc]


def test_replaced_equals_dataclasses_replace() -> None:
    p = _Point(1.0, 2.0)
    assert replaced(p, y=3.0) == dataclasses.replace(p, y=3.0)
    assert p == _Point(1.0, 2.0)


def test_missing_and_unknown_fields_are_type_errors() -> None:
    with pytest.raises(TypeError, match="missing field 'x'"):
        stored(_Point, y=1.0)
    with pytest.raises(TypeError, match="unknown field 'z'"):
        stored(_Point, x=1.0, z=2.0)
    with pytest.raises(TypeError, match="unknown field 'z'"):
        replaced(_Point(1.0), z=2.0)


@dataclass(frozen=True)
class _Checked:
    x: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.x):
            raise ValueError("x")


@dataclass(frozen=True)
class _Factory:
    items: list[int] = field(default_factory=list)


@dataclass
class _Mutable:
    x: float


@dataclass(frozen=True, slots=True)
class _Slots:
    x: float


@pytest.mark.parametrize("cls", [_Checked, _Factory, _Mutable, _Slots, int])
def test_classes_whose_init_does_more_are_refused(cls: type) -> None:
    """A ``__post_init__``, a default factory, slots or a mutable class could not be skipped."""
    with pytest.raises(TypeError, match=cls.__qualname__):
        stored(cls, x=1.0)


@pytest.mark.parametrize(
    "cls", [Perception, TrackedPerception, ComponentStats, Threshold, AxisStep]
)
def test_the_per_frame_results_can_be_stored(cls: type) -> None:
    """The classes perception makes once per frame pass the check (their __init__ only stores)."""
    names = [f.name for f in dataclasses.fields(cls)]
    values = {name: object() for name in names}
    made = stored(cls, **values)
    assert [made.__dict__[n] for n in names] == list(values.values())


def test_a_stored_perception_is_the_constructed_one() -> None:
    """A perception's fields, its default ``confidence`` included, as its constructor stores."""
    frame = np.full((60, 80), 60, np.uint8)
    frame[:, 30:50] = 200
    p = perceive(frame, polarity="light")
    values = {f.name: getattr(p, f.name) for f in dataclasses.fields(Perception)}
    del values["confidence"]
    made, reference = stored(Perception, **values), Perception(**values)
    assert made.__dict__.keys() == reference.__dict__.keys()
    assert all(made.__dict__[k] is reference.__dict__[k] for k in values)
    assert math.isnan(made.confidence)
    assert math.isnan(reference.confidence)
