"""Keypoints → glove angles: the inverse of the human hand model's forward kinematics.

Per frame and finger, a damped Gauss–Newton (Levenberg–Marquardt) fit of the finger's four
angles to its three distal keypoints expressed in the hand frame H
(:func:`~drake_grasp.mapping.hand_model.hand_frame`), within the joint ranges, batched over
frames. The finger bases (MCP, thumb CMC) are fixed by the palm layout of the model, so the fit
recovers the angles exactly from model-generated keypoints and in a least-squares sense from
tracked ones.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.mapping.hand_model import (DEFAULT_HAND_LENGTH, FINGER_KEYPOINTS, chain_points, hand_chains,
                                            hand_frame)

__all__ = ["glove_from_keypoints"]


def _fit_chain(chain, targets: np.ndarray, iterations: int, damping: float) -> np.ndarray:
    """(N, 4) angles of one chain fitting targets (N, 3, 3) (its two joints and tip, in H)."""
    n = len(targets)
    q = np.tile(0.5 * (chain.lower + chain.upper), (n, 1))
    eps = 1e-6
    for _ in range(iterations):
        r = (chain_points(chain, q)[:, 1:] - targets).reshape(n, 9)
        J = np.empty((n, 9, 4))
        for k in range(4):
            dq = q.copy()
            dq[:, k] += eps
            J[:, :, k] = ((chain_points(chain, dq)[:, 1:] - targets).reshape(n, 9) - r) / eps
        JtJ = np.swapaxes(J, 1, 2) @ J + damping * np.eye(4)
        step = np.linalg.solve(JtJ, (np.swapaxes(J, 1, 2) @ r[..., None]))[..., 0]
        q = np.clip(q - step, chain.lower, chain.upper)
        if np.max(np.abs(step)) < 1e-9:
            break
    return q


def glove_from_keypoints(keypoints, *, length: float = DEFAULT_HAND_LENGTH, hand: str = "right",
                         iterations: int = 40, damping: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Glove angles and wrist poses of keypoints.

    Args:
        keypoints: (T, 21, 3) m, world frame, MediaPipe order, finite.
        length: the hand length (m) of the model fitted.
        hand: ``right`` or ``left``.

    Returns:
        glove (T, 20) rad, X_WH (T, 4, 4) and the per-frame RMS keypoint residual (T,) m.
    """
    kp = np.asarray(keypoints, float)
    if kp.ndim != 3 or kp.shape[1:] != (21, 3):
        raise InvalidInputError(f"keypoints must have shape (T, 21, 3); got {kp.shape}")
    if not np.all(np.isfinite(kp)):
        raise InvalidInputError("keypoints must be finite (fill or drop NaN frames first: mapping.demo_io)")
    X_WH = hand_frame(kp, hand=hand)
    kp_H = np.einsum("tji,tkj->tki", X_WH[:, :3, :3], kp - X_WH[:, None, :3, 3])
    if hand == "left":
        kp_H[..., 1] *= -1.0
    glove = np.empty((len(kp), 20))
    sq = np.zeros(len(kp))
    for i, (chain, name) in enumerate(zip(hand_chains(length), FINGER_KEYPOINTS)):
        idx = list(FINGER_KEYPOINTS[name][1:])
        q = _fit_chain(chain, kp_H[:, idx], iterations, damping)
        glove[:, 4 * i:4 * i + 4] = q
        sq += np.sum((chain_points(chain, q)[:, 1:] - kp_H[:, idx]) ** 2, axis=(1, 2))
    return glove, X_WH, np.sqrt(sq / 15.0)
