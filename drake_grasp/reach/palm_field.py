"""The 3D palm field: the reach field of :mod:`.field` run in the world frame towards a
pre-grasp stand-off point in front of the target, the other objects on the table
repelling (m, world frame)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.field import FieldResult, ReachField, as_points


@dataclass(frozen=True)
class Reach3DResult:
    """Result of :func:`reach_path_3d`: the field result and the pre-grasp point."""

    field: FieldResult
    pregrasp: np.ndarray
    approach: np.ndarray


def pregrasp_point(start, target_position, standoff: float, approach=None) -> tuple[np.ndarray, np.ndarray]:
    """The stand-off point ``p_T + standoff * u`` and the unit approach direction ``u``.

    Default ``u``: horizontal, from the target towards the start (a side approach); +z
    when the start is (nearly) straight above the target.
    """
    start = as_points("start", start, 3)[0]
    p = as_points("target_position", target_position, 3)[0]
    if not (np.isfinite(standoff) and standoff >= 0):
        raise InvalidInputError(f"standoff must be finite and >= 0 (m), got {standoff}")
    if approach is None:
        u = start - p
        u[2] = 0.0
        u = u if np.linalg.norm(u) > 1e-9 else np.array([0.0, 0.0, 1.0])
    else:
        u = as_points("approach", approach, 3)[0]
        if np.linalg.norm(u) < 1e-12:
            raise InvalidInputError("approach direction must be non-zero")
    u = u / np.linalg.norm(u)
    return p + standoff * u, u


def reach_path_3d(
    start,
    target_position,
    obstacle_positions: Sequence,
    entropies: tuple[float, Sequence[float]],
    standoff: float,
    *,
    approach=None,
    influence_radius: float = 0.15,
    obstacle_radius: float = 0.04,
    max_step: float = 0.01,
    tol: float = 1e-4,
    **kwargs,
) -> Reach3DResult:
    """Palm path (m) among objects on the table to a pre-grasp stand-off point.

    The attractor is the stand-off point at ``standoff`` (m) from ``target_position``
    along ``approach`` (:func:`pregrasp_point`); each obstacle set (one per recognised
    class, positions in m in the world frame) repels with the strength of its class
    entropy. The vector Newton step of the module docstring runs in 3D; the target
    object itself is not a repeller.

    Args:
        obstacle_positions: one (n_j, 3) array per obstacle set.
        entropies: ``(v_target_class, [v_set_1, ...])``.
    """
    pre, u = pregrasp_point(start, target_position, standoff, approach)
    rf = ReachField(
        pre[None, :],
        obstacle_positions,
        entropies,
        influence_radius=influence_radius,
        obstacle_radius=obstacle_radius,
        max_step=max_step,
        tol=tol,
        **kwargs,
    )
    return Reach3DResult(field=rf.run(start), pregrasp=pre, approach=u)
