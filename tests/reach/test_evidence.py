import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.reach import (
    BeliefFunction,
    TotalConflictError,
    class_entropy,
    conflict,
    dempster_combine,
    disambiguate,
    discount,
)

FRAME = ("PYRD", "LSHP", "HNDL")
PAPER_SHARES = {frozenset({"PYRD", "LSHP"}): {"PYRD": 0.4, "LSHP": 0.6}}


def paper_belief():
    return BeliefFunction.with_ignorance(FRAME, {"PYRD": 0.09, "LSHP": 0.17, "HNDL": 0.40, ("PYRD", "LSHP"): 0.18})


def test_paper_example_entropies_and_label():
    b = paper_belief()
    assert b.mass(FRAME) == pytest.approx(0.16)
    h = class_entropy(b, PAPER_SHARES)
    assert {w: round(v, 2) for w, v in h.items()} == {"PYRD": 0.39, "LSHP": 0.40, "HNDL": 0.16}
    assert disambiguate(b, PAPER_SHARES).label == "HNDL"


def test_default_shares_follow_singleton_masses():
    h = class_entropy(paper_belief())
    share = 0.09 / 0.26
    expected = -0.09 * math.log10(0.09) - 0.18 * math.log10(0.18) - share * math.log10(share)
    assert h["PYRD"] == pytest.approx(expected)


def test_belief_le_plausibility():
    b = paper_belief()
    assert b.belief({"PYRD", "LSHP"}) == pytest.approx(0.44)
    assert b.plausibility("PYRD") == pytest.approx(0.43)
    for w in FRAME:
        assert b.belief(w) <= b.plausibility(w)


@pytest.mark.parametrize(
    "masses, match",
    [
        ({}, "empty"),
        ({"PYRD": 0.5, "LSHP": 0.3}, "sum to"),
        ({"PYRD": 1.2, "LSHP": -0.2}, ">= 0"),
        ({"PYRD": float("nan"), "LSHP": 1.0}, "finite"),
        ({(): 1.0}, "empty set"),
    ],
)
def test_bad_masses_raise(masses, match):
    with pytest.raises(InvalidInputError, match=match):
        BeliefFunction(FRAME, masses)


def test_unknown_class_lists_valid_names():
    with pytest.raises(UnknownNameError, match="valid: HNDL, LSHP, PYRD"):
        BeliefFunction(FRAME, {"MUG": 1.0})


def test_total_conflict_raises():
    with pytest.raises(TotalConflictError, match="total conflict"):
        dempster_combine(BeliefFunction(FRAME, {"PYRD": 1.0}), BeliefFunction(FRAME, {"LSHP": 1.0}))


def test_discounting_moves_mass_to_frame():
    b = discount(BeliefFunction(FRAME, {"PYRD": 1.0}), 0.7)
    assert b.mass("PYRD") == pytest.approx(0.7)
    assert b.mass(FRAME) == pytest.approx(0.3)
    combined = dempster_combine(b, BeliefFunction(FRAME, {"LSHP": 1.0}))
    assert combined.mass("LSHP") == pytest.approx(1.0)


def test_dempster_known_value():
    b1 = BeliefFunction(FRAME, {"PYRD": 0.6, FRAME: 0.4})
    b2 = BeliefFunction(FRAME, {"LSHP": 0.5, FRAME: 0.5})
    assert conflict(b1, b2) == pytest.approx(0.3)
    b = dempster_combine(b1, b2)
    assert b.mass("PYRD") == pytest.approx(0.3 / 0.7)
    assert b.mass("LSHP") == pytest.approx(0.2 / 0.7)


SUBSETS = [frozenset(s) for s in (["PYRD"], ["LSHP"], ["HNDL"], ["PYRD", "LSHP"], ["LSHP", "HNDL"], FRAME)]


@st.composite
def beliefs(draw):
    weights = draw(st.lists(st.floats(0.0, 1.0), min_size=len(SUBSETS), max_size=len(SUBSETS)))
    weights[-1] += 0.05  # some ignorance, so combinations never conflict totally
    total = sum(weights)
    return BeliefFunction(FRAME, {q: w / total for q, w in zip(SUBSETS, weights)})


def _close(b1, b2):
    keys = set(b1.masses) | set(b2.masses)
    return all(abs(b1.masses.get(q, 0.0) - b2.masses.get(q, 0.0)) < 1e-9 for q in keys)


@settings(max_examples=60, deadline=None)
@given(beliefs(), beliefs(), beliefs())
def test_dempster_commutative_associative_normalised(b1, b2, b3):
    assert _close(dempster_combine(b1, b2), dempster_combine(b2, b1))
    assert _close(dempster_combine(dempster_combine(b1, b2), b3), dempster_combine(b1, dempster_combine(b2, b3)))
    b = dempster_combine(b1, b2)
    assert math.fsum(b.masses.values()) == pytest.approx(1.0, abs=1e-12)
    assert all(v >= 0 for v in class_entropy(b).values())
    assert disambiguate(b).label in FRAME
