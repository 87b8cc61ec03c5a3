"""Batched numpy forward and inverse kinematics of the iiwa up to the palm frame ``hand_root``.

The chain's numbers (joint frames on parent and child, axes, position limits, and the
fixed flange-to-palm transform) are read once from the station's own plant
(:class:`~drake_grasp.station.kinematics.RobotKinematics`) by :meth:`ArmChain.from_kinematics`,
so the two agree by construction; ``tests/synthesis/test_arm_ik.py`` checks the FK and
the IK solutions against Drake's ``CalcPoseInWorld``.

The IK is damped least squares on the 6-D palm pose error (position in m, rotation
vector in rad, both in the world frame), with the joints clipped to their limits after
every step, run for a batch of targets and seeds at once: for B targets it costs about
as much as one Drake ``InverseKinematics`` solve costs for one. It is the arm check of
Alg. 1 in the benchmark (:mod:`drake_grasp.synthesis.arm_reach`); a solution is kept
only when its FK is within ``position_tol`` / ``angle_tol`` of the target, far tighter
than :meth:`RobotKinematics.palm_ik`'s defaults (1 mm, 0.01 rad).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["ArmChain", "rotation_error"]


def rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(…, 3) rotation vector w with exp([w]) R = R_target (world frame), angle in rad."""
    E = R_target @ np.swapaxes(R, -1, -2)
    v = 0.5 * np.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]], -1)
    c = np.clip(0.5 * (np.trace(E, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    s = np.linalg.norm(v, axis=-1)
    angle = np.arctan2(s, c)
    scale = np.where(s > 1e-9, angle / np.maximum(s, 1e-12), 1.0)
    out = v * scale[..., None]
    # Near pi the skew part vanishes: take the axis from the symmetric part instead.
    flip = (c < -0.99) & (s < 0.2)
    if np.any(flip):
        # (E + Eᵀ)/2 − cos θ I = (1 − cos θ) a aᵀ: its largest row gives the axis a.
        Ef = E[flip]
        S = 0.5 * (Ef + np.swapaxes(Ef, -1, -2)) - c[flip][:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(S, axis1=-2, axis2=-1), axis=-1)
        rows = S[np.arange(len(S)), k]
        axis = rows / np.linalg.norm(rows, axis=-1, keepdims=True)
        sign = np.where(np.einsum("bi,bi->b", axis, v[flip]) < 0, -1.0, 1.0)
        out[flip] = axis * (sign * angle[flip])[:, None]
    return out


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation Q with Q e_z = axis (so Rot(axis, q) = Q Rz(q) Qᵀ)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, a)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(a, x), a], axis=1)


def _homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


@dataclasses.dataclass(frozen=True)
class ArmChain:
    """A serial revolute chain from the world to the palm (7 joints for the iiwa).

    Stored as n + 1 constant 4 x 4 transforms ``links``: the palm is
    links[0] Rz(q_0) links[1] Rz(q_1) … Rz(q_{n-1}) links[n], each joint turned to rotate
    about z (Rot(a, q) = Q Rz(q) Qᵀ with Q e_z = a folded into its neighbours), so one FK
    step is a constant matrix product and a two-column update. Limits in rad.
    """

    links: np.ndarray  # (n + 1, 4, 4)
    lower: np.ndarray  # (n,) rad
    upper: np.ndarray  # (n,) rad

    @classmethod
    def from_kinematics(cls, kin) -> ArmChain:
        """The iiwa chain of a :class:`~drake_grasp.station.kinematics.RobotKinematics` (world = arm base)."""
        plant = kin.plant
        joints = [plant.GetJointByName(f"iiwa_joint_{i}", kin.robot.iiwa) for i in range(1, 8)]
        links, after = [], np.eye(4)  # `after`: X_M(k-1) B(k-1) of the previous joint, with its Qᵀ
        for j in joints:
            X_PF = j.frame_on_parent().GetFixedPoseInBodyFrame()
            X_MB = j.frame_on_child().GetFixedPoseInBodyFrame().inverse()
            Q = _z_to(j.revolute_axis())
            links.append(after @ X_PF.GetAsMatrix4() @ _homogeneous(Q, np.zeros(3)))
            after = _homogeneous(Q.T, np.zeros(3)) @ X_MB.GetAsMatrix4()
        last = joints[-1].frame_on_child().body()
        X_LH = kin.hand_frame.CalcPose(plant.CreateDefaultContext(), last.body_frame())  # fixed: welded hand
        links.append(after @ X_LH.GetAsMatrix4())
        lower = np.array([j.position_lower_limits()[0] for j in joints])
        upper = np.array([j.position_upper_limits()[0] for j in joints])
        return cls(np.array(links), lower, upper)

    @property
    def num_joints(self) -> int:
        return len(self.lower)

    def fk(self, q: np.ndarray, *, jacobian: bool = False):
        """Palm pose for joint angles q (N, n) rad: R_WH (N, 3, 3), p_WH (N, 3) m [, J (N, 6, n)].

        J stacks the translational (m/rad) over the rotational (1) geometric Jacobian in W.
        """
        q = np.atleast_2d(np.asarray(q, float))
        c, s = np.cos(q), np.sin(q)
        rz = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (N, n, 2, 2): [x y] <- [x y] rz
        T = np.repeat(self.links[0][None], len(q), axis=0)
        axes = np.empty((len(q), 3, self.num_joints))
        origins = np.empty((len(q), 3, self.num_joints))
        for k in range(self.num_joints):
            if k:
                T = T @ self.links[k]
            T[:, :, :2] = T[:, :, :2] @ rz[:, k]
            axes[:, :, k] = T[:, :3, 2]
            origins[:, :, k] = T[:, :3, 3]
        T = T @ self.links[-1]
        R_WH, p_WH = T[:, :3, :3], T[:, :3, 3]
        if not jacobian:
            return R_WH, p_WH
        a = axes
        r = p_WH[:, :, None] - origins
        Jv = np.stack([a[:, 1] * r[:, 2] - a[:, 2] * r[:, 1], a[:, 2] * r[:, 0] - a[:, 0] * r[:, 2],
                       a[:, 0] * r[:, 1] - a[:, 1] * r[:, 0]], axis=1)
        return R_WH, p_WH, np.concatenate([Jv, a], axis=1)

    def ik(self, R_target: np.ndarray, p_target: np.ndarray, seeds: np.ndarray, *, iterations: int = 40,
           damping: float = 0.02, orientation_weight: float = 0.3, position_tol: float = 1e-4,
           angle_tol: float = 1e-3):
        """Damped least squares IK for B targets from B seeds (one seed per target; repeat targets for more).

        Args:
            R_target: (B, 3, 3) palm orientations in W; p_target: (B, 3) m.
            seeds: (B, n) rad, clipped into the limits.
            orientation_weight: m per rad in the error norm (the palm is ~0.3 m from the wrist).

        Returns:
            q (B, n) rad within the limits, ok (B,) bool (converged within the tolerances),
            position error (B,) m and angle error (B,) rad.
        """
        R_target = np.asarray(R_target, float)
        p_target = np.asarray(p_target, float)
        q = np.clip(np.array(seeds, float), self.lower, self.upper)
        if not (np.all(np.isfinite(R_target)) and np.all(np.isfinite(p_target)) and np.all(np.isfinite(q))):
            raise InvalidInputError("arm IK: targets and seeds must be finite")
        W = np.array([1.0, 1, 1, orientation_weight, orientation_weight, orientation_weight])
        active = np.ones(len(q), bool)
        last = np.full(len(q), np.inf)
        stalled = np.zeros(len(q), int)
        for _ in range(iterations):
            R, p, J = self.fk(q[active], jacobian=True)
            e = np.concatenate([p_target[active] - p, rotation_error(R_target[active], R)], axis=1)
            pos, ang = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
            idx = np.flatnonzero(active)
            # Give up on a target whose error stopped shrinking (a joint limit or out of reach).
            norm = np.linalg.norm(e * W, axis=1)
            stalled[idx] = np.where(norm > 0.97 * last[idx], stalled[idx] + 1, 0)
            last[idx] = np.minimum(norm, last[idx])
            done = ((pos < position_tol) & (ang < angle_tol)) | (stalled[idx] >= 4)
            active[idx[done]] = False
            if not np.any(active):
                break
            e, J = e[~done] * W, J[~done] * W[None, :, None]
            A = J @ np.swapaxes(J, 1, 2) + damping ** 2 * np.eye(6)
            dq = np.einsum("bji,bj->bi", J, np.linalg.solve(A, e[..., None])[..., 0])
            step = np.abs(dq).max(axis=1, keepdims=True)
            dq *= np.minimum(1.0, 0.5 / np.maximum(step, 1e-12))  # at most 0.5 rad per joint per step
            q[idx[~done]] = np.clip(q[idx[~done]] + dq, self.lower, self.upper)
        R, p = self.fk(q)
        pos = np.linalg.norm(p_target - p, axis=1)
        ang = np.linalg.norm(rotation_error(R_target, R), axis=1)
        return q, (pos < position_tol) & (ang < angle_tol), pos, ang
