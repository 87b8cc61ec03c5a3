"""The contact frame F_c of a fingertip precision grasp (Kang & Ikeuchi §IV.F.1).

For contact points p_c1 … p_cN (p_c1 the thumb's), the frame's origin is
``c = ½ (p_c1 + (1/(N−1)) Σ_{i≥2} p_ci)``, its first axis ``l̂ ∝ Σ_{i≥2} (p_ci − p_c1)`` (from
the thumb toward the opposing fingers), its third axis the normal v̂ of the best-fit plane of
the points, signed so that ``(v̂ × l̂) · (p_cN − p_c1) > 0``, and the second ``m̂ = n̂ × l̂``.
The paper's l̂ need not lie in the plane; we remove its normal component so that (l̂, m̂, n̂)
is orthonormal (the paper's frame is when the points are coplanar).
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["contact_frame"]


def contact_frame(points) -> np.ndarray:
    """X (4, 4) of F_c in the points' frame; columns l̂, m̂, n̂ and c.

    Raises:
        InvalidInputError: fewer than two points, or all points coincide.
    """
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise InvalidInputError(f"contact points must have shape (N >= 2, 3); got {p.shape}")
    c = 0.5 * (p[0] + p[1:].mean(axis=0))
    l = (p[1:] - p[0]).sum(axis=0)
    if np.linalg.norm(l) < 1e-9:
        raise InvalidInputError("contact points coincide: no contact frame")
    if len(p) >= 3:
        v = np.linalg.svd(p - p.mean(axis=0))[2][2]
    else:  # two contacts: any normal of l; take the one closest to the world's z
        v = np.cross(np.cross(l, [0.0, 0.0, 1.0]), l)
        v = v if np.linalg.norm(v) > 1e-9 else np.cross(l, [1.0, 0.0, 0.0])
    v = v / np.linalg.norm(v)
    l = l - np.dot(l, v) * v
    l = l / np.linalg.norm(l)
    n = v if np.dot(np.cross(v, l), p[-1] - p[0]) > 0 else -v
    X = np.eye(4)
    X[:3, 0], X[:3, 1], X[:3, 2], X[:3, 3] = l, np.cross(n, l), n, c
    return X
