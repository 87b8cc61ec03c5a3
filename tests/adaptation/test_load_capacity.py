"""Gravity-load capacity (an LP) and the pendulum margin of a two-fingertip pinch."""

import numpy as np
import pytest

from drake_grasp.adaptation.load_capacity import gravity_capacity, pendulum_margin
from drake_grasp.errors import InvalidInputError

UP = np.array([0.0, 0.0, 1.0])
PINCH = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])  # two contacts on a sphere's equator
OUTWARD = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])


@pytest.mark.parametrize("mu", [0.3, 1.0])
def test_an_antipodal_pinch_under_the_com_carries_two_mu(mu):
    # Each contact: normal force <= 1, vertical friction up to mu (the 8-edge cone lies
    # between mu cos(pi/8) and mu in any tangent direction); torques cancel by symmetry.
    cap = gravity_capacity(PINCH, OUTWARD, UP, np.zeros(3), mu=mu)
    assert 2 * mu * np.cos(np.pi / 8) - 1e-9 <= cap <= 2 * mu + 1e-9


def test_a_com_off_the_pinch_line_turns_it_unless_the_contacts_resist_torsion():
    com = np.array([0.0, 0.02, 0.0])  # 2 cm beside the line through the contacts
    assert gravity_capacity(PINCH, OUTWARD, UP, com, mu=1.0) == pytest.approx(0.0, abs=1e-9)
    soft = gravity_capacity(PINCH, OUTWARD, UP, com, mu=1.0, torsion=0.005)
    # the torsion balances m g 0.02 with 2 x 0.005 N·m per N of normal force: load <= 0.5
    assert 0.4 < soft <= 0.5 + 1e-9


def test_capacity_grows_with_friction_and_a_wider_grip_batches():
    three = np.array([[0.03, 0.0, 0.0], [-0.015, 0.026, 0.0], [-0.015, -0.026, 0.0]])
    normals = three / np.linalg.norm(three, axis=1, keepdims=True)
    caps = [gravity_capacity(three, normals, UP, np.zeros(3), mu=mu) for mu in (0.2, 0.5, 1.0)]
    assert caps[0] < caps[1] < caps[2]
    batch = gravity_capacity(np.stack([three, three]), np.stack([normals, normals]), UP, np.zeros(3), mu=0.5)
    np.testing.assert_allclose(batch, [caps[1], caps[1]])


def test_bad_input_is_refused():
    with pytest.raises(InvalidInputError, match="up"):
        gravity_capacity(PINCH, OUTWARD, np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidInputError, match="torsion"):
        gravity_capacity(PINCH, OUTWARD, UP, np.zeros(3), torsion=-1.0)
    with pytest.raises(InvalidInputError, match="center"):
        gravity_capacity(PINCH, OUTWARD, UP, [0.0, np.nan, 0.0])
    with pytest.raises(InvalidInputError, match="distinct"):
        pendulum_margin(PINCH[0], PINCH[0], np.zeros(3), UP)
    with pytest.raises(InvalidInputError, match="torsion"):
        gravity_capacity(PINCH, OUTWARD, UP, np.zeros(3), torsion=None)
    with pytest.raises(InvalidInputError, match="up"):
        gravity_capacity(PINCH, OUTWARD, "up", np.zeros(3))
    with pytest.raises(InvalidInputError, match="pa"):
        pendulum_margin([0.0, 0.0], PINCH[1], np.zeros(3), UP)
    with pytest.raises(InvalidInputError, match="center"):
        pendulum_margin(PINCH[0], PINCH[1], [np.nan, 0, 0], UP)


def test_the_pendulum_margin_is_positive_when_the_com_hangs_below_the_pinch():
    assert pendulum_margin(PINCH[0], PINCH[1], [0, 0, -0.02], UP) == pytest.approx(0.02)
    assert pendulum_margin(PINCH[0], PINCH[1], [0, 0, 0.02], UP) == pytest.approx(-0.02)
    # beside the axis it swings, but does not hang below it: margin 0
    assert pendulum_margin(PINCH[0], PINCH[1], [0, 0.02, 0], UP) == pytest.approx(0.0)
    # a 45° axis: the COM 0.01·√2 m off it, straight along the swing direction, whose
    # restoring torque is shortened by sin 45°
    tilted = pendulum_margin([0, 0, 0], [0.03, 0, 0.03], [0.01, 0, -0.01], UP)
    assert tilted == pytest.approx(0.01 * np.sqrt(2) * np.sin(np.pi / 4), rel=1e-9)
    # a vertical axis gives no restoring torque
    assert pendulum_margin([0, 0, 0], [0, 0, 0.05], [0.02, 0, 0.01], UP) == pytest.approx(0.0)
