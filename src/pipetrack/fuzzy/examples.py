"""Small example systems built in code (for tests, benchmarks and docs).

:func:`paper_shaped` has the shape of the paper's decision maker: six inputs
on [0.1, 1] with three terms each (Gaussian and pi-shaped), one output on
[0, 180] with three terms, 13 rules, min/max/centroid. It is *an* example of
that shape, not the shipped ``paper.fis``.
"""

from __future__ import annotations

from pipetrack.fuzzy.rules import Rule
from pipetrack.fuzzy.system import FuzzySystem
from pipetrack.fuzzy.variable import Term, Variable

__all__ = ["paper_shaped", "tipper"]


def paper_shaped() -> FuzzySystem:
    """A Mamdani system shaped like the paper's (6 x 3 terms, 13 rules, [0, 180]).

    Returns
    -------
    FuzzySystem
        Inputs ``x1..x4`` (area: Small, Medium, Large) and ``x5``, ``x6``
        (position: Left, Center, Right) on [0.1, 1]; output ``y1`` (TurnLeft,
        GoStraight, TurnRight) on [0, 180].
    """
    area = (
        Term("Small", "gaussmf", (0.15, 0.1)),
        Term("Medium", "pimf", (0.15, 0.4, 0.6, 0.85)),
        Term("Large", "gaussmf", (0.15, 1.0)),
    )
    pos = (
        Term("Left", "gaussmf", (0.15, 0.1)),
        Term("Center", "pimf", (0.3, 0.5, 0.6, 0.8)),
        Term("Right", "gaussmf", (0.15, 1.0)),
    )
    inputs = tuple(Variable(f"x{i}", (0.1, 1.0), area) for i in range(1, 5)) + tuple(
        Variable(f"x{i}", (0.1, 1.0), pos) for i in (5, 6)
    )
    output = Variable(
        "y1",
        (0.0, 180.0),
        (
            Term("TurnLeft", "gaussmf", (25.0, 30.0)),
            Term("GoStraight", "pimf", (50.0, 80.0, 100.0, 130.0)),
            Term("TurnRight", "gaussmf", (25.0, 150.0)),
        ),
    )
    L, C, R = 1, 2, 3
    S, M, B = 1, 2, 3
    rules = (
        Rule((0, 0, 0, 0, C, C), (2,)),
        Rule((0, 0, 0, 0, L, L), (1,)),
        Rule((0, 0, 0, 0, R, R), (3,)),
        Rule((0, 0, 0, 0, L, C), (1,), 0.8),
        Rule((0, 0, 0, 0, R, C), (3,), 0.8),
        Rule((0, 0, 0, 0, C, L), (1,), 0.6),
        Rule((0, 0, 0, 0, C, R), (3,), 0.6),
        Rule((B, S, 0, 0, 0, 0), (1,), 0.7),
        Rule((S, B, 0, 0, 0, 0), (3,), 0.7),
        Rule((0, 0, B, S, 0, 0), (1,), 0.9),
        Rule((0, 0, S, B, 0, 0), (3,), 0.9),
        Rule((M, M, M, M, 0, 0), (2,), 0.5),
        Rule((0, 0, 0, 0, L, R), (2,), 0.4),
    )
    return FuzzySystem("paper_shaped", inputs, (output,), rules)


def tipper() -> FuzzySystem:
    """MATLAB's classic two-input tipping problem (``tipper.fis``), Mamdani.

    Returns
    -------
    FuzzySystem
        Inputs ``service`` [0, 10] (poor, good, excellent; Gaussian) and
        ``food`` [0, 10] (rancid, delicious; trapezoids), output ``tip``
        [0, 30] (cheap, average, generous; triangles), three rules, the
        first OR-connected.
    """
    service = Variable(
        "service",
        (0.0, 10.0),
        (
            Term("poor", "gaussmf", (1.5, 0.0)),
            Term("good", "gaussmf", (1.5, 5.0)),
            Term("excellent", "gaussmf", (1.5, 10.0)),
        ),
    )
    food = Variable(
        "food",
        (0.0, 10.0),
        (
            Term("rancid", "trapmf", (-2.0, 0.0, 1.0, 3.0)),
            Term("delicious", "trapmf", (7.0, 9.0, 10.0, 12.0)),
        ),
    )
    tip = Variable(
        "tip",
        (0.0, 30.0),
        (
            Term("cheap", "trimf", (0.0, 5.0, 10.0)),
            Term("average", "trimf", (10.0, 15.0, 20.0)),
            Term("generous", "trimf", (20.0, 25.0, 30.0)),
        ),
    )
    rules = (
        Rule((1, 1), (1,), 1.0, "or"),
        Rule((2, 0), (2,)),
        Rule((3, 2), (3,), 1.0, "or"),
    )
    return FuzzySystem("tipper", (service, food), (tip,), rules)
