"""Parameterisation: every vector decodes to a valid, ordered system; symmetry; structure kept."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import TuningError
from pipetrack.fuzzy import FuzzySystem, Rule, Term, Variable
from pipetrack.fuzzy.symmetry import (
    TERM_SHAPES,
    is_mirror_symmetric,
    mirror_system,
    symmetric_universes,
)
from pipetrack.tuning.parameters import ParameterSpace, widened_outputs

UNIT = st.floats(0.0, 1.0, allow_nan=False, allow_infinity=False)


def _centre(term: Term) -> float:
    return TERM_SHAPES[term.mf].split(term.params)[0]


def _vectors(size: int) -> st.SearchStrategy[np.ndarray]:
    return st.lists(UNIT, min_size=size, max_size=size).map(np.array)


def _assert_valid_and_ordered(system: FuzzySystem, base: FuzzySystem) -> None:
    for var, base_var in zip(
        system.inputs + system.outputs, base.inputs + base.outputs, strict=True
    ):
        lo, hi = var.range
        centres = [_centre(t) for t in var.terms]
        assert np.all(np.diff(centres) >= -1e-12), (var.name, centres)
        assert all(lo - 1e-12 <= c <= hi + 1e-12 for c in centres), (var.name, centres)
        for t, bt in zip(var.terms, base_var.terms, strict=True):
            assert (t.name, t.mf) == (bt.name, bt.mf)
            if t.mf == "gaussmf":
                assert t.params[0] > 0
            if t.mf in ("pimf", "trapmf"):
                a, b, c, d = t.params
                assert a < b <= c < d
    # the rule structure never changes
    for r, br in zip(system.rules, base.rules, strict=True):
        assert (r.antecedent, r.consequent, r.connective) == (
            br.antecedent,
            br.consequent,
            br.connective,
        )
        assert 0.0 <= r.weight <= 1.0


def test_base_decodes_to_itself(paper_system: FuzzySystem) -> None:
    space = ParameterSpace.from_system(paper_system, rule_weights=True)
    decoded = space.decode(space.x0)
    x = np.random.default_rng(3).uniform(0.1, 1.0, (500, 6))
    np.testing.assert_allclose(decoded.evaluate(x), paper_system.evaluate(x), atol=1e-9)


def test_paper_system_is_mirror_symmetric_and_auto_ties(paper_system: FuzzySystem) -> None:
    # paper.fis is written symmetric (docs/steering.md): auto symmetry applies
    assert is_mirror_symmetric(paper_system)
    tied = ParameterSpace.from_system(paper_system, rule_weights=True)
    free = ParameterSpace.from_system(paper_system, rule_weights=True, symmetry="none")
    assert tied.symmetry is not None
    assert free.symmetry is None
    assert tied.size < free.size
    # 13 rules: one self-mirrored and 6 mirrored pairs -> 7 tied weights
    assert sum(n.endswith(".weight") for n in tied.names) == 7
    assert sum(n.endswith(".weight") for n in free.names) == 13


@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_every_vector_is_a_valid_ordered_system(
    paper_system: FuzzySystem, data: st.DataObject
) -> None:
    for symmetry in ("auto", "none"):
        space = ParameterSpace.from_system(paper_system, rule_weights=True, symmetry=symmetry)
        z = data.draw(_vectors(space.size))
        system = space.decode(z)
        _assert_valid_and_ordered(system, paper_system)


@settings(max_examples=12, deadline=None)
@given(data=st.data())
def test_decoded_symmetric_systems_mirror_their_inputs(
    paper_system: FuzzySystem, data: st.DataObject
) -> None:
    space = ParameterSpace.from_system(paper_system, rule_weights=True, symmetry="mirror")
    system = space.decode(data.draw(_vectors(space.size)))
    assert is_mirror_symmetric(system)
    rng = np.random.default_rng(7)
    # every position in [0, 1], the edges included: the tuned system's position
    # universes are [0, 1] (symmetric_universes), so 1 - x is never clipped
    x = rng.uniform(0.0, 1.0, (60, 6))
    x[:2, 4:] = [[0.0, 0.03], [0.97, 1.0]]
    mirrored = x[:, [1, 0, 3, 2, 4, 5]].copy()
    mirrored[:, 4:] = 1.0 - mirrored[:, 4:]
    y = system.evaluate(x)[:, 0]
    y_m = system.evaluate(mirrored)[:, 0]
    np.testing.assert_allclose(y_m, 180.0 - y, atol=1e-6)


@settings(max_examples=12, deadline=None)
@given(data=st.data())
def test_encode_inverts_decode(paper_system: FuzzySystem, data: st.DataObject) -> None:
    space = ParameterSpace.from_system(paper_system, rule_weights=True, symmetry="none")
    z = data.draw(_vectors(space.size))
    once = space.decode(z)
    twice = space.decode(space.encode(once))
    x = np.random.default_rng(1).uniform(0.1, 1.0, (40, 6))
    np.testing.assert_allclose(twice.evaluate(x), once.evaluate(x), atol=1e-9)


def test_centres_that_cross_are_sorted_not_swapped(paper_system: FuzzySystem) -> None:
    space = ParameterSpace.from_system(paper_system, variables=["y1"], symmetry="none")
    names = space.names
    z = space.x0.copy()
    # push TurnLeft's centre to the far right: it must not overtake the others
    z[names.index("y1.TurnLeft.centre")] = 1.0
    system = space.decode(z)
    centres = [_centre(t) for t in system.outputs[0].terms]
    assert np.all(np.diff(centres) >= -1e-12)
    assert [t.name for t in system.outputs[0].terms] == ["TurnLeft", "GoStraight", "TurnRight"]


def test_only_chosen_variables_change(paper_system: FuzzySystem) -> None:
    space = ParameterSpace.from_system(paper_system, variables=["x5"], symmetry="none")
    assert all(n.startswith("x5.") for n in space.names)
    system = space.decode(np.full(space.size, 0.37))
    for a, b in zip(
        system.inputs + system.outputs, paper_system.inputs + paper_system.outputs, strict=True
    ):
        if a.name != "x5":
            assert a == b
    assert system.inputs[4] != paper_system.inputs[4]


def test_symmetric_pairs_are_tuned_together(paper_system: FuzzySystem) -> None:
    space = ParameterSpace.from_system(paper_system, variables=["x2"], symmetry="mirror")
    assert space.variables == ("x1", "x2")
    system = space.decode(np.full(space.size, 0.6))
    assert [t.params for t in system.inputs[0].terms] == [t.params for t in system.inputs[1].terms]


def test_asymmetric_base_is_not_tied_by_auto(paper_system: FuzzySystem) -> None:
    x5 = paper_system.inputs[4]
    left = x5.terms[0]
    shifted = dataclasses.replace(left, params=(left.params[0], left.params[1] + 0.05))
    inputs = list(paper_system.inputs)
    inputs[4] = dataclasses.replace(x5, terms=(shifted, *x5.terms[1:]))
    system = dataclasses.replace(paper_system, inputs=tuple(inputs))
    assert not is_mirror_symmetric(system)
    assert ParameterSpace.from_system(system).symmetry is None
    # forcing the mirror symmetrises the base (the mirror average)
    forced = ParameterSpace.from_system(system, symmetry="mirror")
    assert is_mirror_symmetric(forced.decode(forced.x0))
    assert is_mirror_symmetric(mirror_system(mirror_system(paper_system)))


def test_errors_name_the_problem(paper_system: FuzzySystem) -> None:
    with pytest.raises(TuningError, match=r"^variables: expected names among .*, got 'x9'$"):
        ParameterSpace.from_system(paper_system, variables=["x9"])
    with pytest.raises(TuningError, match="min_width_frac"):
        ParameterSpace.from_system(paper_system, min_width_frac=0.0)
    with pytest.raises(TuningError, match="weight_bounds"):
        ParameterSpace.from_system(paper_system, weight_bounds=(0.5, 0.2))
    space = ParameterSpace.from_system(paper_system)
    with pytest.raises(TuningError, match=r"expected \(28,\)"):
        space.decode(np.zeros(3))
    with pytest.raises(TuningError, match="non-finite"):
        space.decode(np.full(space.size, np.nan))


def test_untunable_membership_function_is_named() -> None:
    x = Variable(
        "x", (0.0, 1.0), (Term("low", "sigmf", (-10.0, 0.3)), Term("high", "gaussmf", (0.2, 0.8)))
    )
    y = Variable(
        "y", (0.0, 1.0), (Term("a", "trimf", (0.0, 0.2, 0.5)), Term("b", "trimf", (0.4, 0.8, 1.0)))
    )
    system = FuzzySystem("s", (x,), (y,), (Rule((1,), (1,)), Rule((2,), (2,))))
    with pytest.raises(TuningError, match=r"term 'low'.*'sigmf' cannot be tuned"):
        ParameterSpace.from_system(system, symmetry="none")
    space = ParameterSpace.from_system(system, variables=["y"], symmetry="none")
    assert space.names == (
        "y.a.centre",
        "y.b.centre",
        "y.a.left_foot",
        "y.a.right_foot",
        "y.b.left_foot",
        "y.b.right_foot",
    )
    tri = space.decode(np.zeros(space.size)).outputs[0].terms[0].params
    assert tri[0] < tri[1] < tri[2]  # feet never collapse (min_width_frac)


def test_mirror_widens_the_position_universes_only(paper_system: FuzzySystem) -> None:
    # paper.fis (paper-notes.md: every universe [0.1, 1]) reflects x5, x6 about 0.5:
    # [0.1, 1] becomes its symmetric hull [0, 1]; areas (swapped, not reflected) and
    # the set point ([0, 180] about 90, already symmetric) keep theirs
    wide = symmetric_universes(paper_system)
    assert [v.range for v in wide.inputs] == [(0.1, 1.0)] * 4 + [(0.0, 1.0)] * 2
    assert wide.outputs[0].range == (0.0, 180.0)
    assert symmetric_universes(wide) is wide
    space = ParameterSpace.from_system(paper_system, rule_weights=True)
    assert [v.range for v in space.base.inputs] == [v.range for v in wide.inputs]
    assert ParameterSpace.from_system(paper_system, symmetry="none").base is paper_system
    # inside the old universe the decisions are the paper system's own
    x = np.random.default_rng(5).uniform(0.1, 1.0, (300, 6))
    np.testing.assert_allclose(space.decode(space.x0).evaluate(x), paper_system.evaluate(x))
    # at the left edge the paper system clips a position to 0.1, so a pipe at 0.02 and
    # its mirror image at 0.98 are not decided as mirror images; the widened one is
    edge = np.array([[0.1, 0.1, 0.1, 0.1, 0.02, 0.02], [0.1, 0.1, 0.1, 0.1, 0.98, 0.98]])
    y_wide, y_paper = wide.evaluate(edge)[:, 0], paper_system.evaluate(edge)[:, 0]
    assert y_wide[0] == pytest.approx(180.0 - y_wide[1], abs=1e-9)
    assert abs(y_paper[0] - (180.0 - y_paper[1])) > 0.01


def test_widened_outputs_move_only_the_output_universe(paper_system: FuzzySystem) -> None:
    wide = widened_outputs(paper_system, 60.0)
    assert wide.outputs[0].range == (-60.0, 240.0)
    assert wide.inputs == paper_system.inputs
    assert wide.outputs[0].terms == paper_system.outputs[0].terms
    assert wide.rules == paper_system.rules
    assert widened_outputs(paper_system, 0.0) is paper_system
    # the tuner may now put the outer output terms' centres beyond [0, 180]
    space = ParameterSpace.from_system(wide, variables=["y1"])
    lows = [slot.lower for slot in space.slots if "TurnLeft.centre" in slot.name]
    assert lows == [pytest.approx(-60.0)]
    for bad in (-1.0, float("nan"), True):
        with pytest.raises(TuningError, match="output margin"):
            widened_outputs(paper_system, bad)  # type: ignore[arg-type]
