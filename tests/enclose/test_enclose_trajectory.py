"""The knot path timed to decelerate to the contact, and the baselines of the same duration."""

import numpy as np

from drake_grasp.enclose import (PlanarFinger, allegro_finger, linear_joint_trajectory, min_momentum_trajectory,
                                 minimum_jerk_trajectory, plan_knots)


def test_time_parametrisation_decelerates_to_contact():
    f = PlanarFinger()
    q0 = np.array([1.2, 0.5])
    res = plan_knots(f, q0, f.point(np.array([1.9, 1.2])))
    T = 0.8
    traj = min_momentum_trajectory(res, T)
    assert traj.times[0] == 0 and traj.times[-1] == T and np.all(np.diff(traj.times) > 0)
    np.testing.assert_allclose(traj.positions[-1], res.knots[-1])
    lin = linear_joint_trajectory(q0, res.knots[-1], T)
    mj = minimum_jerk_trajectory(q0, res.knots[-1], T)
    for base in (lin, mj):
        assert base.duration == T
        np.testing.assert_allclose(base.positions[[0, -1]], [q0, res.knots[-1]])
    _, speed = traj.fingertip_speeds(f)
    tail = speed[len(speed) // 2:]
    assert np.all(np.diff(tail) <= 1e-9)  # speed keeps decreasing over the second half
    v_mm = traj.arrival_speed(f)
    assert v_mm < 0.2 * mj.arrival_speed(f) < lin.arrival_speed(f)


def test_resampled_time_law_holds_inside_long_knot_intervals():
    chain = allegro_finger("index")
    q0 = np.array([0.0, 0.4, 0.4, 0.3])
    res = plan_knots(chain, q0, chain.point(np.array([0.1, 0.9, 0.8, 0.6])))
    assert res.iterations < 10  # few, long knot intervals
    T = 0.5
    traj = min_momentum_trajectory(res, T, finger=chain, samples=200)
    assert len(traj.times) == 201 and np.all(np.diff(traj.times) > 0)
    np.testing.assert_allclose(traj.positions[-1], res.knots[-1])
    mj = minimum_jerk_trajectory(q0, res.knots[-1], T)
    assert traj.arrival_speed(chain, 0.05) < 0.5 * mj.arrival_speed(chain, 0.05)
    assert traj.arrival_speed(chain, 0.01) < 0.5 * mj.arrival_speed(chain, 0.01)
    # remaining path fraction follows (1 - t/T)^3
    tips = np.array([chain.point(q) for q in traj.positions])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tips, axis=0), axis=1))])
    np.testing.assert_allclose(1 - s / s[-1], (1 - traj.times / T) ** 3, atol=5e-3)
