"""The virtual frame of HFTS Eq. 17."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from drake_grasp.adaptation.virtual_frame import DegenerateFrameError, rest_lengths, virtual_frame

# thumb, index, middle
P = np.array([[0.10, 0.03, 0.06], [0.10, 0.05, 0.15], [0.10, 0.00, 0.15]])


def test_frame_axes_follow_eq_17():
    f = virtual_frame(P)
    np.testing.assert_allclose(f.R.T @ f.R, np.eye(3), atol=1e-12)
    assert np.linalg.det(f.R) == pytest.approx(1.0)
    v_x = (P[0] - P[1]) / np.linalg.norm(P[0] - P[1])  # index -> thumb
    np.testing.assert_allclose(f.R[:, 0], v_x)
    # v_z is normal to the fingertip plane, and along (p2 - p1) x v_x.
    np.testing.assert_allclose(f.R[:, 2] @ (P[2] - P[1]), 0.0, atol=1e-12)
    assert np.cross(P[2] - P[1], v_x) @ f.R[:, 2] > 0
    np.testing.assert_allclose(f.origin, P.mean(axis=0))
    # Here the tips lie in the plane x = 0.1, so v_z = ±x of the hand frame.
    np.testing.assert_allclose(np.abs(f.R[:, 2]), [1, 0, 0], atol=1e-12)


def test_rest_lengths_are_distances_to_the_centroid():
    L = rest_lengths(P)
    np.testing.assert_allclose(L, np.linalg.norm(P - P.mean(axis=0), axis=1))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3))
def test_frame_moves_with_the_fingertips(rotvec, shift):
    R = Rotation.from_rotvec(rotvec).as_matrix()
    f0, f1 = virtual_frame(P), virtual_frame(P @ R.T + shift)
    np.testing.assert_allclose(f1.R, R @ f0.R, atol=1e-9)
    np.testing.assert_allclose(rest_lengths(P @ R.T + shift), rest_lengths(P), atol=1e-12)


def test_collinear_fingertips_have_no_frame():
    line = np.array([[0, 0, 0], [0.05, 0, 0], [0.1, 0, 0]], float)
    with pytest.raises(DegenerateFrameError, match="collinear"):
        virtual_frame(line)
    with pytest.raises(DegenerateFrameError, match="coincide"):
        virtual_frame(np.zeros((3, 3)))
