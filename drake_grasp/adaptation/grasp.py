"""A scripted three-fingertip (thumb, index, middle) precision grasp to adapt.

The hand approaches the standing object horizontally, as in the demo (hand frame H:
x out of the palm, y up, z along the straight fingers), but stops with the object's
axis at ``(AXIS_X, ·, AXIS_Z)`` in H, clear of the palm, so that closing the index and
middle fingers (from +z) and the thumb (from -z) meets the object with the fingertip
spheres only. The ring finger stays open. Closing itself is the supervisor's
"position control to contact"; this module plans the arm (approach, dwell, lift, hold)
and gives the hand's preshape and closing targets.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["GraspTiming", "HAND_CLOSED", "HAND_PRESHAPE", "fingertip_grasp_frame", "plan_fingertip_grasp"]

AXIS_X = 0.100  # m, object axis in H along the palm normal
AXIS_Z = 0.105  # m, object axis in H along the fingers
APPROACH_DISTANCE = 0.08  # m
# Allegro joints (rad): index j0-3, middle j4-7, ring j8-11, thumb j12-15.
HAND_PRESHAPE = np.array([0, 0.2, 0.2, 0.2] * 2 + [0, 0.05, 0.1, 0.1] + [1.396, 0.35, 0.0, 0.0])
HAND_CLOSED = np.array([0, 1.3, 1.3, 1.0] * 2 + [0, 0.05, 0.1, 0.1] + [1.396, 0.35, 1.4, 1.4])


@dataclasses.dataclass
class GraspTiming:
    """Segment durations (s). ``approach`` 0 starts at the grasp pose (training)."""

    approach: float = 1.0
    close: float = 0.8
    settle: float = 0.4
    lift: float = 1.0
    hold: float = 3.0

    @property
    def close_start(self) -> float:
        return self.approach

    @property
    def lift_start(self) -> float:
        return self.approach + self.close + self.settle

    @property
    def hold_start(self) -> float:
        return self.lift_start + self.lift

    @property
    def total(self) -> float:
        return self.hold_start + self.hold


def fingertip_grasp_frame(scenario, grasp_object):
    """X_WH with the object's vertical axis at (AXIS_X, ·, AXIS_Z) in H at the grasp height."""
    from pydrake.math import RigidTransform, RotationMatrix

    p_obj = np.asarray(scenario.object.position, float)
    approach = np.array([p_obj[0], p_obj[1], 0.0])
    if np.linalg.norm(approach) < 0.2:
        raise InvalidInputError(f"object.position {p_obj.tolist()} is within 0.2 m of the arm base")
    x_h = approach / np.linalg.norm(approach)
    y_h = np.array([0.0, 0.0, 1.0])
    R_WH = RotationMatrix(np.column_stack([x_h, y_h, np.cross(x_h, y_h)]))
    height = float(grasp_object.extents[2])
    z_grasp = float(np.clip(0.4 * height, 0.06, 0.12))
    com = np.asarray(grasp_object.com, float)  # the object's axis passes (nearly) through its COM
    c, s = np.cos(scenario.object.yaw), np.sin(scenario.object.yaw)
    p_axis = p_obj + np.array([c * com[0] - s * com[1], s * com[0] + c * com[1], z_grasp])
    p_WH = p_axis - R_WH.multiply(np.array([AXIS_X, 0.0, AXIS_Z]))
    return RigidTransform(R_WH, p_WH)


def _min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def plan_fingertip_grasp(scenario, grasp_object, kin, timing: GraspTiming, lift_height: float = 0.10):
    """The arm trajectory (PiecewisePolynomial, 7 joints, rad) of approach, dwell, lift, hold."""
    from pydrake.math import RigidTransform
    from pydrake.trajectories import PiecewisePolynomial

    X = fingertip_grasp_frame(scenario, grasp_object)
    R = X.rotation()
    p_grasp = X.translation()
    p_pre = p_grasp - APPROACH_DISTANCE * R.col(0)
    p_lift = p_grasp + np.array([0, 0, lift_height])
    nominal = np.array([0.0, 1.3, 0.0, -1.6, 0.0, 1.2, 0.0])
    start = p_pre if timing.approach > 0 else p_grasp
    q = kin.palm_ik(RigidTransform(R, start), nominal, HAND_PRESHAPE, restarts=16)
    knots, times = [q], [0.0]
    segments = [(p_grasp, p_lift, timing.lift, timing.lift_start)]
    if timing.approach > 0:
        segments.insert(0, (p_pre, p_grasp, timing.approach, 0.0))
    for p0, p1, duration, t0 in segments:
        if t0 > times[-1]:
            knots.append(knots[-1])
            times.append(t0)
        n = 6
        for k, s in enumerate(_min_jerk(np.linspace(0, 1, n))[1:], start=1):
            knots.append(kin.palm_ik(RigidTransform(R, p0 + (p1 - p0) * s), knots[-1], HAND_PRESHAPE))
            times.append(t0 + duration * k / (n - 1))
    knots.append(knots[-1])
    times.append(max(timing.total, times[-1] + 0.1))
    return PiecewisePolynomial.CubicShapePreserving(np.array(times), np.array(knots).T,
                                                    zero_end_point_derivatives=True)
