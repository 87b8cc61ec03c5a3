"""ReachFieldController and PalmDiffIK in isolation: fixed inputs, short simulations."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix, RollPitchYaw
from pydrake.systems.analysis import Simulator

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.system import ReachFieldController
from drake_grasp.reach.targets import ReachTargets, targets_from_beliefs

P_HC = np.array([0.03, 0.0, 0.10])
R_PRE = RotationMatrix(RollPitchYaw(np.pi / 2, 0, 0))
X_START = RigidTransform(RotationMatrix(RollPitchYaw(np.pi / 2, 0, -0.5)), [0.4, 0.0, 0.35])
PRE = np.array([0.5, -0.03, 0.08])
OBSTACLE = np.array([[0.47, 0.05, 0.2], [0.47, 0.05, 0.25]])


def targets(obstacle=OBSTACLE, entropy=0.5):
    return ReachTargets(PRE, R_PRE.matrix(), (obstacle,), (entropy,), 0.3, ("BOX",), "CYL")


def run_controller(x_start=X_START, t_end=0.5, change=None, **kw):
    ctrl = ReachFieldController(p_HC=P_HC, **kw)
    context = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("palm_pose_measured").FixValue(context, x_start)
    ctrl.GetInputPort("reach_targets").FixValue(context, targets())
    sim = Simulator(ctrl, context)
    sim.Initialize()
    path, angles = [ctrl.state(context).p_WC], []
    for k in range(1, int(round(t_end / 0.01)) + 1):
        if change is not None and k == change[0]:
            ctrl.GetInputPort("reach_targets").FixValue(context, change[1])
        sim.AdvanceTo(0.01 * k)
        s = ctrl.state(context)
        path.append(s.p_WC)
        angles.append(s.R_WH.InvertAndCompose(R_PRE).ToAngleAxis().angle())
        # The palm does not move in this test: keep it "tracking" the desired pose.
        X = ctrl.GetOutputPort("palm_pose_desired").Eval(context)
        ctrl.GetInputPort("palm_pose_measured").FixValue(context, X)
    return ctrl, context, np.array(path), np.array(angles)


def test_desired_palm_point_moves_to_the_pregrasp_point_within_the_speed_limit():
    ctrl, context, path, angles = run_controller(t_end=1.5, max_palm_speed=0.25)
    assert np.all(np.isfinite(path))
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert steps.max() <= 0.25 * 0.01 + 1e-12
    d = np.linalg.norm(path - PRE, axis=1)
    assert d[-1] < 1e-3 < d[0]
    assert np.linalg.norm(path - OBSTACLE[:, None], axis=2).min() > 0.05
    assert angles[-1] < 1e-6 and np.all(np.diff(angles) <= 1e-9)  # slerp reaches the pre-grasp rotation
    V = ctrl.GetOutputPort("palm_velocity_desired").Eval(context)
    assert np.all(np.isfinite(V)) and np.linalg.norm(V[3:]) < 0.26
    dist = ctrl.GetOutputPort("distance_to_pregrasp").Eval(context)[0]
    assert dist == pytest.approx(d[-1])


def test_desired_palm_point_ramps_up_and_brakes_to_rest():
    # Without braking the commanded palm speed fell from the limit to 0 in one tick at
    # the attractor, beyond the arm's acceleration limits (the old diff IK's failure).
    a = 2.0
    _, _, path, _ = run_controller(t_end=1.5, max_palm_speed=0.25, max_palm_acceleration=a)
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1) / 0.01
    assert speed[0] <= a * 0.01 + 1e-9
    assert np.all(np.diff(speed) <= a * 0.01 + 1e-9)  # never speeds up faster than a
    d = np.linalg.norm(path[:-1] - PRE, axis=1)
    assert np.all(speed <= np.sqrt(2 * a * d) + 1e-9)  # can always stop at a before the attractor
    assert np.max(speed) == pytest.approx(0.25)


def test_new_targets_rebuild_the_field_on_line():
    moved = targets(obstacle=OBSTACLE + [0.0, -0.05, -0.03], entropy=0.1)
    ctrl, context, changed, _ = run_controller(t_end=0.6, change=(20, moved))
    _, _, same, _ = run_controller(t_end=0.6)
    assert ctrl.state(context).rebuilds == 2
    assert np.allclose(changed[:20], same[:20])
    assert np.linalg.norm(changed[-1] - same[-1]) > 1e-3


def test_nan_palm_pose_is_a_clear_error():
    bad = RigidTransform(RotationMatrix(), [np.nan, 0.0, 0.3])
    with pytest.raises(InvalidInputError, match="palm_pose_measured.*NaN"):
        run_controller(x_start=bad, t_end=0.02)


def test_reach_targets_refuse_nan_and_mismatched_entropies():
    with pytest.raises(InvalidInputError, match="pregrasp_position"):
        ReachTargets([np.nan, 0, 0], np.eye(3))
    with pytest.raises(InvalidInputError, match="one finite entropy"):
        ReachTargets(PRE, np.eye(3), (OBSTACLE,), ())
    with pytest.raises(InvalidInputError, match="rotation"):
        ReachTargets(PRE, 2 * np.eye(3))


def test_target_inside_an_obstacle_is_refused_by_the_field():
    inside = ReachTargets(PRE, R_PRE.matrix(), (PRE[None, :] + 0.01,), (0.5,))
    ctrl = ReachFieldController(p_HC=P_HC)
    context = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("palm_pose_measured").FixValue(context, X_START)
    ctrl.GetInputPort("reach_targets").FixValue(context, inside)
    with pytest.raises(InvalidInputError, match="inside an obstacle"):
        Simulator(ctrl, context).Initialize()


def test_obstacles_are_grouped_by_recognised_class():
    from drake_grasp.reach import BeliefFunction

    frame = ("PYRD", "LSHP", "HNDL", "CYL", "BOX")
    box = BeliefFunction.with_ignorance(frame, {"BOX": 0.8})
    cyl = BeliefFunction.with_ignorance(frame, {"CYL": 0.6})
    pts = [np.zeros((3, 3)), np.ones((3, 3)), 2 * np.ones((3, 3))]
    t = targets_from_beliefs(PRE, np.eye(3), cyl, pts, [box, cyl, box])
    assert t.obstacle_labels == ("CYL", "BOX")
    assert [len(s) for s in t.obstacle_sets] == [3, 6]
    assert t.target_label == "CYL" and t.target_entropy > 0


def test_diff_ik_moves_the_palm_to_a_nearby_pose_and_holds_limits():
    from drake_grasp.reach.diff_ik import PalmDiffIK
    from drake_grasp.station.kinematics import RobotKinematics

    kin = RobotKinematics()
    q0 = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0])
    X0 = kin.palm_pose(q0)
    X_goal = RigidTransform(X0.rotation(), X0.translation() + [0.03, -0.02, -0.04])
    ik = PalmDiffIK(kin, np.zeros(16), q0)
    context = ik.CreateDefaultContext()
    ik.GetInputPort("palm_pose_desired").FixValue(context, X_goal)
    ik.GetInputPort("palm_velocity_desired").FixValue(context, np.zeros(6))
    ik.GetInputPort("iiwa_state_measured").FixValue(context, np.r_[q0, np.zeros(7)])
    sim = Simulator(ik, context)
    sim.AdvanceTo(1.0)
    x = ik.GetOutputPort("iiwa_state_desired").Eval(context)
    X = kin.palm_pose(x[:7])
    assert np.linalg.norm(X.translation() - X_goal.translation()) < 1e-3
    assert X.rotation().InvertAndCompose(X_goal.rotation()).ToAngleAxis().angle() < 1e-2
    assert np.all(np.abs(x[:7]) <= kin.upper[:7])
    assert ik.GetOutputPort("status").Eval(context)[0] == 0.0
