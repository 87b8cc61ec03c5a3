"""The depth grid behind the planner's cheap collision screen: signs and magnitudes on a box."""

import numpy as np
import trimesh

from drake_grasp.synthesis.occupancy import DepthGrid


def test_depth_grid_of_a_box():
    box = trimesh.creation.box(extents=(0.04, 0.06, 0.10))
    grid = DepthGrid([box], resolution=0.002, margin=0.01)
    centre, near_face = grid(np.zeros(3)), grid(np.array([0.015, 0.0, 0.0]))
    assert abs(centre - 0.02) <= 0.002  # half the smallest extent
    assert abs(near_face - 0.005) <= 0.002
    outside = grid(np.array([0.026, 0.0, 0.0]))  # 6 mm off the +x face
    assert -0.008 <= outside <= -0.004
    assert grid(np.array([1.0, 1.0, 1.0])) == -0.01  # beyond the grid: "at least margin away"
    assert grid(np.zeros((4, 5, 3))).shape == (4, 5)


def test_depth_grid_takes_the_deepest_part():
    a = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    b = trimesh.creation.box(extents=(0.06, 0.06, 0.06))
    b.apply_translation([0.05, 0.0, 0.0])
    grid = DepthGrid([a, b], resolution=0.002)
    assert abs(grid(np.array([0.05, 0.0, 0.0])) - 0.03) <= 0.002
    assert abs(grid(np.zeros(3)) - 0.01) <= 0.002
