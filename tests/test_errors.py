"""Typed errors survive a process boundary (worker processes raise them)."""

import pickle

from drake_grasp.errors import InvalidInputError, UnknownNameError


def test_unknown_name_error_pickles_with_its_parts():
    e = UnknownNameError("condition", "bogus", ["none", "gait", "force"])
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is UnknownNameError and isinstance(back, InvalidInputError)
    assert str(back) == str(e) == "unknown condition 'bogus'; valid: force, gait, none"
    assert (back.kind, back.name, back.valid) == ("condition", "bogus", ["force", "gait", "none"])
