"""Small trajectory helpers shared by tasks and benchmarks."""

from __future__ import annotations

import numpy as np


def constant_trajectory(value, duration: float = 1e6):
    """A PiecewisePolynomial that holds ``value`` (with zero derivative) for ``duration`` s."""
    from pydrake.trajectories import PiecewisePolynomial

    value = np.asarray(value, float).reshape(-1, 1)
    return PiecewisePolynomial.ZeroOrderHold([0.0, duration], np.hstack([value, value]))
