"""Closed-form inverse and solve for the 2x2 and 3x3 matrices of the enclose planner.

The planner works on 3 x 4 finger Jacobians; ``np.linalg`` spends microseconds of call
overhead (type dispatch, LAPACK workspace) on each of these tiny systems, more than the
arithmetic. Both functions return the same result as ``np.linalg.inv``/``solve`` up to
round-off (tested in ``tests/enclose/test_enclose_kinematics.py``).
"""

from __future__ import annotations

import numpy as np


def inverse_small(A: np.ndarray) -> tuple[np.ndarray, float]:
    """``(A^-1, det A)`` of a 2x2 or 3x3 matrix by the adjugate (``np.linalg.inv`` costs
    more in call overhead than the flops here); ``A^-1`` is undefined when ``det A = 0``."""
    if A.shape == (2, 2):
        (a, b), (c, d) = A.tolist()
        det = a * d - b * c
        return np.array([[d, -b], [-c, a]]) / det if det != 0 else np.full((2, 2), np.nan), det
    (a, b, c), (d, e, f), (g, h, i) = A.tolist()
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b * c1 + c * c2
    if det == 0:
        return np.full((3, 3), np.nan), 0.0
    adj = np.array([[c0, c * h - b * i, b * f - c * e],
                    [c1, a * i - c * g, c * d - a * f],
                    [c2, b * g - a * h, a * e - b * d]])
    return adj / det, det


def solve_small(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^-1 b`` for a 2x2 or 3x3 ``A`` by Cramer's rule (numpy's LAPACK call costs more
    than the arithmetic); ``np.linalg.solve`` for anything else."""
    if A.shape == (3, 3):
        (a, b_, c), (d, e, f), (g, h, i) = A.tolist()
        x, y, z = b.tolist()
        c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * c0 + b_ * c1 + c * c2
        if det != 0.0:
            return np.array([(c0 * x + (c * h - b_ * i) * y + (b_ * f - c * e) * z) / det,
                             (c1 * x + (a * i - c * g) * y + (c * d - a * f) * z) / det,
                             (c2 * x + (b_ * g - a * h) * y + (a * e - b_ * d) * z) / det])
    elif A.shape == (2, 2):
        (a, b_), (c, d) = A.tolist()
        det = a * d - b_ * c
        if det != 0.0:
            x, y = b.tolist()
            return np.array([(d * x - b_ * y) / det, (a * y - c * x) / det])
    return np.linalg.solve(A, b)
