import numpy as np


def central_fd(f, q, h=1e-6):
    """Central finite-difference Jacobian of ``f`` at ``q`` (last axis = joint)."""
    q = np.asarray(q, dtype=float)
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)
