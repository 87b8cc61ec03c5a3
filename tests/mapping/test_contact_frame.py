"""The §IV.F contact frame, hand-computed."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.mapping.contact_frame import contact_frame


def test_tripod_contact_frame():
    thumb = [-0.02, 0.0, 0.1]
    fingers = [[0.02, 0.01, 0.1], [0.02, -0.01, 0.1]]
    X = contact_frame([thumb] + fingers)
    assert np.allclose(X[:3, 3], [0.0, 0.0, 0.1])  # ½ (p1 + mean of the others)
    assert np.allclose(X[:3, 0], [1, 0, 0])  # l̂: thumb toward the fingers
    # n̂ = ±z, signed so that (n̂ × l̂)·(p_N − p_1) > 0: p_N − p_1 = (0.04, −0.01, 0), so n̂ × l̂ = −y, n̂ = −z
    assert np.allclose(X[:3, 2], [0, 0, -1])
    assert np.allclose(X[:3, :3].T @ X[:3, :3], np.eye(3)) and np.linalg.det(X[:3, :3]) == pytest.approx(1.0)


def test_bad_contacts():
    with pytest.raises(InvalidInputError, match="shape"):
        contact_frame([[0, 0, 0]])
    with pytest.raises(InvalidInputError, match="coincide"):
        contact_frame([[0, 0, 0], [0, 0, 0]])
