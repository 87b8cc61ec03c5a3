"""Palm placement of the criteria planner: where the fingertips' centroid goes for an approach."""

import numpy as np
import pytest

from drake_grasp.objects import get_object
from drake_grasp.synthesis.criteria_palm import grasp_centre

DOWN = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]).T  # x_H down: from above
SIDE = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]).T  # x_H along -x, z_H up


@pytest.mark.parametrize("R", [DOWN, SIDE])
def test_rotations_are_proper(R):
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)


def test_a_cylinder_from_above_is_grasped_near_its_top():
    cyl = get_object("cylinder")  # radius 33 mm, height 120 mm, centre of mass at 60 mm
    c = grasp_centre(cyl, DOWN)
    top, radius = float(cyl.mesh.vertices[:, 2].max()), 0.5 * float(np.ptp(cyl.mesh.vertices[:, 0]))
    assert c[:2] == pytest.approx(np.asarray(cyl.com)[:2])
    assert c[2] == pytest.approx(top - radius, abs=1e-3)  # a ball as wide as the cylinder under its top face


def test_no_shift_from_the_side_or_for_a_sphere():
    cyl, ball = get_object("cylinder"), get_object("sphere")
    assert grasp_centre(cyl, SIDE) == pytest.approx(np.asarray(cyl.com))
    for R in (DOWN, SIDE):
        assert grasp_centre(ball, R) == pytest.approx(np.asarray(ball.com), abs=2e-3)
