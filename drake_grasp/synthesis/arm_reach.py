"""Where the iiwa can put the palm around one placed object: a screen for Alg. 1 and its arm check.

Alg. 1 ends with the iiwa IK for the palm pose (the object standing on the table at
``X_WO``). Most failed realisations on our objects failed there: the palm orientation
was one the arm cannot take at that place (e.g. approaching from the side with the
palm's z axis pointing back at the arm base). :class:`ArmReach` moves that test forward:

* **Offline, per object placement**: ``num_orientations`` palm orientations R_OH drawn
  uniformly (seeded), each with the palm placed so that a typical grasp's fingertip
  centroid (``palm_offset_H`` in the hand frame, e.g. the median over the reachability
  table) lies on the object's centre c, p_OH = c − R_OH · palm_offset_H, are solved with the batched numpy IK
  (:class:`~drake_grasp.synthesis.arm_ik.ArmChain`) from the nominal arm and
  ``extra_seeds`` random seeds, then (``path_poses``) at the pre-grasp and lift poses of
  :meth:`ArmReach.check` from that solution. The reachable orientations go into a KD-tree (9-D,
  rotation matrices flattened; chordal distance) with their joint solutions.
* **Screen** (:meth:`ArmReach.screen`, batched, inside the hill climbing): the rotation
  angle from R_OH to the nearest reachable map orientation, minus ``tolerance``, is the
  excess (0 within it). The palm position is ignored here; reachability near the object
  changes slowly with it.
* **Arm check** (:meth:`ArmReach.check`, a drop-in ``arm_check`` for
  :meth:`~drake_grasp.synthesis.hfts_planner.HFTSPlanner.plan`): the numpy IK at the
  candidate's exact grasp pose from the nearest map solutions and the nominal arm (one
  batched call), then at the pre-grasp (``approach_distance`` back along x_H) and the
  lift pose (``lift_height`` up), each seeded with the grasp solution: the same three
  poses as :func:`drake_grasp.synthesis.planning.arm_checker`, which solves them with
  Drake's ``InverseKinematics`` from the nominal arm. With ``kin`` given, the grasp
  solution is verified with Drake's own FK (``CalcPoseInWorld``) before it is returned.

Tolerances: the numpy IK converges to 0.1 mm / 1 mrad; the Drake check accepts 1 mm /
0.01 rad like ``palm_ik``.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial import cKDTree

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.arm_ik import ArmChain, rotation_error

__all__ = ["NOMINAL_ARM", "ArmReach", "random_rotations"]

SCREEN_CAP = 0.4  # rad, largest excess the arm screen resolves (module doc)
NOMINAL_ARM = np.array([0.0, 1.3, 0.0, -1.6, 0.0, 1.2, 0.0])  # rad, the arm posture the IK starts from


def random_rotations(count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3, 3) rotations uniform on SO(3) (normalised Gaussian quaternions)."""
    qt = rng.normal(size=(count, 4))
    w, x, y, z = (qt / np.linalg.norm(qt, axis=1, keepdims=True)).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], axis=1)


class ArmReach:
    """Arm reachability of palm poses around an object placed at (R_WO, p_WO); see the module doc.

    Args:
        chain: the iiwa chain (:meth:`ArmChain.from_kinematics`).
        R_WO, p_WO: the object's pose on the table (object frame: bottom-face centre).
        centre_O: (3,) m, the point the palm faces in the map (e.g. the object's centroid).
        kin: optional :class:`~drake_grasp.station.kinematics.RobotKinematics`; when given,
            :meth:`check` verifies its solution with Drake's FK.
        palm_offset_H: (3,) m, the fingertip centroid of a typical grasp in the hand frame.
        num_orientations, extra_seeds, tolerance (rad), seed: the map.
        approach_distance, lift_height: m, the pre-grasp and lift poses of :meth:`check`.
        path_poses: keep a map orientation only when the arm also reaches its pre-grasp and
            lift poses (as :meth:`check` requires); False: the grasp pose alone.
    """

    def __init__(self, chain: ArmChain, R_WO: np.ndarray, p_WO: np.ndarray, centre_O: np.ndarray,
                 palm_offset_H: np.ndarray, *, kin=None, num_orientations: int = 20000, extra_seeds: int = 2,
                 tolerance: float = 0.12, seed: int = 0, approach_distance: float = 0.08,
                 lift_height: float = 0.10, path_poses: bool = True):
        self.chain, self.kin = chain, kin
        self.R_WO, self.p_WO = np.asarray(R_WO, float), np.asarray(p_WO, float)
        self.centre_O = np.asarray(centre_O, float)
        self.palm_offset_H = np.asarray(palm_offset_H, float)
        shapes = {"R_WO": (self.R_WO, (3, 3)), "p_WO": (self.p_WO, (3,)), "centre_O": (self.centre_O, (3,)),
                  "palm_offset_H": (self.palm_offset_H, (3,))}
        for name, (value, shape) in shapes.items():
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise InvalidInputError(f"ArmReach: {name} must be a finite array of shape {shape}; got {value.shape}")
        if int(num_orientations) != num_orientations or num_orientations < 1:
            raise InvalidInputError(f"ArmReach: num_orientations must be an integer >= 1; got {num_orientations}")
        self.tolerance = float(tolerance)
        self.approach_distance, self.lift_height = float(approach_distance), float(lift_height)
        self.path_poses = bool(path_poses)
        start = time.perf_counter()
        self._build(num_orientations, extra_seeds, np.random.default_rng(seed))
        self.build_seconds = time.perf_counter() - start
        self.calls = self.failures = 0

    @classmethod
    def for_scenario(cls, scenario, kin, centre_O, palm_offset_H, **kwargs) -> ArmReach:
        """The map for the object placement of a station scenario (``object.position``, ``object.yaw``)."""
        c, s = np.cos(scenario.object.yaw), np.sin(scenario.object.yaw)
        R_WO = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        return cls(ArmChain.from_kinematics(kin), R_WO, np.asarray(scenario.object.position, float), centre_O,
                   palm_offset_H, kin=kin, **kwargs)

    def _build(self, count: int, extra_seeds: int, rng: np.random.Generator) -> None:
        R_OH = random_rotations(count, rng)
        p_OH = self.centre_O - R_OH @ self.palm_offset_H
        R_WH, p_WH = self.to_world(R_OH, p_OH)
        seeds = [np.tile(NOMINAL_ARM, (count, 1))] + [
            rng.uniform(0.8 * self.chain.lower, 0.8 * self.chain.upper, (count, 7)) for _ in range(extra_seeds)]
        best_q = np.zeros((count, 7))
        found = np.zeros(count, bool)
        for sd in seeds:  # the nominal first: its solutions are the preferred seeds later
            todo = ~found
            if not np.any(todo):
                break
            q, ok, _, _ = self.chain.ik(R_WH[todo], p_WH[todo], sd[todo], iterations=60)
            idx = np.flatnonzero(todo)[ok]
            if self.path_poses and idx.size:
                # Only orientations whose pre-grasp and lift poses the arm also reaches (seeded with
                # the grasp solution, as in check()): most failed arm checks failed there.
                n = idx.size
                R2 = np.concatenate([R_WH[idx], R_WH[idx]])
                p2 = np.concatenate([p_WH[idx] - self.approach_distance * R_WH[idx, :, 0],
                                     p_WH[idx] + [0.0, 0.0, self.lift_height]])
                _, ok2, _, _ = self.chain.ik(R2, p2, np.concatenate([q[ok], q[ok]]))
                keep = ok2[:n] & ok2[n:]
                idx, q_ok = idx[keep], q[ok][keep]
            else:
                q_ok = q[ok]
            best_q[idx], found[idx] = q_ok, True
        self.map_rotations = R_OH[found]
        self.map_q = best_q[found]
        self.reachable_fraction = float(found.mean())
        self._tree = cKDTree(self.map_rotations.reshape(-1, 9)) if np.any(found) else None

    def to_world(self, R_OH: np.ndarray, p_OH: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.R_WO @ R_OH, p_OH @ self.R_WO.T + self.p_WO

    def screen(self, R_OH: np.ndarray, p_OH: np.ndarray) -> np.ndarray:
        """(B,) excess (rad) of the angle to the nearest reachable map orientation over ``tolerance``."""
        if self._tree is None:
            return np.full(len(R_OH), np.pi)
        # ||R1 - R2||_F = 2 sqrt(2) sin(angle / 2). The search is bounded at SCREEN_CAP rad past
        # the tolerance (3x faster: far orientations are the expensive queries); beyond it the
        # excess is SCREEN_CAP.
        top = min(self.tolerance + SCREEN_CAP, np.pi)
        chord, _ = self._tree.query(np.asarray(R_OH).reshape(-1, 9), k=1,
                                    distance_upper_bound=2.0 * np.sqrt(2.0) * np.sin(top / 2) + 1e-12)
        angle = 2.0 * np.arcsin(np.clip(chord / (2.0 * np.sqrt(2.0)), 0.0, 1.0))  # inf -> pi/2 clipped below
        angle = np.where(np.isfinite(chord), angle, top)
        return np.clip(angle - self.tolerance, 0.0, None)

    def solve(self, R_OH: np.ndarray, p_OH: np.ndarray, *, seeds: int = 3) -> np.ndarray | None:
        """Arm angles (7,) rad putting the palm at (R_OH, p_OH) in O, nearest the nominal arm, or None."""
        R_WH, p_WH = self.to_world(R_OH[None], p_OH[None])
        starts = [NOMINAL_ARM]
        if self._tree is not None:
            _, near = self._tree.query(R_OH.reshape(1, 9), k=min(seeds, len(self.map_q)))
            starts += [self.map_q[i] for i in np.atleast_1d(near[0])]
        n = len(starts)
        q, ok, _, _ = self.chain.ik(np.repeat(R_WH, n, 0), np.repeat(p_WH, n, 0), np.array(starts))
        if not np.any(ok):
            return None
        q = q[ok]
        return q[int(np.argmin(np.linalg.norm(q - NOMINAL_ARM, axis=1)))]

    def check(self, cand) -> np.ndarray | None:
        """An ``arm_check`` for :meth:`HFTSPlanner.plan`: arm angles at the grasp, or None (module doc)."""
        self.calls += 1
        q = self.solve(cand.R_OH, cand.p_OH)
        if q is not None:
            R_WH, p_WH = self.to_world(cand.R_OH[None], cand.p_OH[None])
            path_p = np.stack([p_WH[0] - self.approach_distance * R_WH[0, :, 0], p_WH[0] + [0, 0, self.lift_height]])
            _, ok, _, _ = self.chain.ik(np.repeat(R_WH, 2, 0), path_p, np.tile(q, (2, 1)))
            if not np.all(ok):
                q = None
            elif self.kin is not None and not self._drake_agrees(q, cand, R_WH[0], p_WH[0]):
                q = None
        self.failures += q is None
        return q

    def _drake_agrees(self, q, cand, R_WH, p_WH) -> bool:
        X = self.kin.palm_pose(q, cand.hand_q_open)
        angle = np.linalg.norm(rotation_error(R_WH, X.rotation().matrix()))
        inside = np.all(q >= self.kin.lower[:7] - 1e-9) and np.all(q <= self.kin.upper[:7] + 1e-9)
        return bool(inside and np.linalg.norm(X.translation() - p_WH) <= 1e-3 and angle <= 1e-2)
