"""The 3D palm field: the path to the pre-grasp stand-off point among the table's objects."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach import pregrasp_point, reach_path_3d


def test_3d_reach_ends_at_standoff():
    obstacles = [np.array([[0.25, 0.1, 0.1], [0.2, 0.2, 0.12]]), np.array([[0.35, 0.2, 0.1]])]
    target = np.array([0.0, 0.0, 0.1])
    r = reach_path_3d([0.6, 0.3, 0.4], target, obstacles, (0.2, (0.5, 1.0)), standoff=0.08)
    assert r.field.converged
    assert np.linalg.norm(r.field.final - target) == pytest.approx(0.08, abs=2e-4)
    assert min(r.field.min_clearance) > 0.04


def test_pregrasp_point_default_approach_is_horizontal_from_the_start():
    p, u = pregrasp_point([0.5, 0.0, 0.4], [0.0, 0.0, 0.1], 0.1)
    np.testing.assert_allclose(u, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(p, [0.1, 0.0, 0.1])
    _, u = pregrasp_point([0.0, 0.0, 0.4], [0.0, 0.0, 0.1], 0.1)  # straight above: from +z
    np.testing.assert_allclose(u, [0.0, 0.0, 1.0])
    with pytest.raises(InvalidInputError, match="standoff"):
        pregrasp_point([0.5, 0.0, 0.4], [0.0, 0.0, 0.1], -0.1)
    with pytest.raises(InvalidInputError, match="non-zero"):
        pregrasp_point([0.5, 0.0, 0.4], [0.0, 0.0, 0.1], 0.1, approach=[0.0, 0.0, 0.0])
