"""Fingertip space (HFTS Eqs. 1–2): curvature, threshold, logistic penalty, determinism."""

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import InvalidInputError, MeshError
from drake_grasp.objects import get_object
from drake_grasp.synthesis import (
    fingertip_space,
    logistic_penalty,
    sample_surface,
    surface_curvature,
)

BOX = trimesh.creation.box((0.08, 0.08, 0.12))


def edge_distance(points, half=(0.04, 0.04, 0.06)):
    """Distance from a point on the box surface to the nearest box edge (m)."""
    gap = np.asarray(half) - np.abs(points)  # ~0 along the face's own axis
    return np.sort(gap, axis=1)[:, 1]


def test_same_seed_same_units_bit_for_bit():
    a, b = fingertip_space(BOX, num_samples=800, seed=3), fingertip_space(BOX, num_samples=800, seed=3)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.penalty, b.penalty)
    c = fingertip_space(BOX, num_samples=800, seed=np.random.default_rng(3))
    np.testing.assert_array_equal(a.points, c.points)
    assert not np.array_equal(a.points, fingertip_space(BOX, num_samples=800, seed=4).points)


def test_samples_lie_on_the_surface_with_outward_normals():
    sphere = trimesh.creation.icosphere(4, radius=0.05)
    p, n = sample_surface(sphere, 500, seed=0)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 0.05, rtol=2e-3)
    assert np.all(np.einsum("ij,ij->i", p, n) > 0)


@pytest.mark.parametrize("radius", [0.03, 0.05])
def test_curvature_is_one_over_radius_on_a_sphere(radius):
    p, n = sample_surface(trimesh.creation.icosphere(5, radius=radius), 4000, seed=1)
    K = surface_curvature(p, n, 0.012)
    assert np.median(K) == pytest.approx(1 / radius, rel=0.1)


def test_curvature_on_a_cylinder_side_is_rms_of_principal_curvatures():
    R = 0.033
    p, n = sample_surface(trimesh.creation.cylinder(R, 0.3, sections=128), 6000, seed=2)
    side = (np.abs(p[:, 2]) < 0.1) & (np.abs(n[:, 2]) < 0.1)
    assert np.median(surface_curvature(p, n, 0.012)[side]) == pytest.approx(1 / (np.sqrt(2) * R), rel=0.1)


def test_flat_face_centres_are_units_and_small_spheres_are_not():
    box = fingertip_space(BOX, num_samples=2000, seed=0)
    centre = edge_distance(box.cloud_points) > 0.015
    assert np.all(box.accepted[centre]) and np.all(box.cloud_curvature[centre] < 1e-6)
    small = fingertip_space(trimesh.creation.icosphere(4, radius=0.01), num_samples=1000, seed=0)
    assert small.num_units == 0
    assert np.median(small.cloud_curvature) > small.kappa


def test_penalty_is_lowest_beside_high_curvature_regions():
    fs = fingertip_space(BOX, num_samples=3000, seed=0)
    d = edge_distance(fs.points)
    near, far = fs.penalty[d < 0.016], fs.penalty[d > 0.025]
    assert near.size and far.size
    assert near.mean() < far.mean() - 0.1
    assert np.all((fs.penalty >= 0.5) & (fs.penalty <= 1.0))
    # Eq. 2 on the distance to the nearest rejected point
    rejected = fs.cloud_points[~fs.accepted]
    dist = np.linalg.norm(fs.points[:, None] - rejected[None], axis=-1).min(axis=1)
    np.testing.assert_allclose(fs.penalty, logistic_penalty(dist, fs.gamma))


def test_nothing_rejected_gives_penalty_one():
    fs = fingertip_space(trimesh.creation.icosphere(4, radius=0.06), num_samples=500, seed=0)
    assert fs.num_units == 500 and np.all(fs.penalty == 1.0)


def test_works_on_a_catalogue_object():
    fs = fingertip_space(get_object("cylinder").mesh, num_samples=1500, seed=0)
    assert 0.4 * 1500 < fs.num_units < 1500
    assert np.all(fs.curvature <= fs.kappa)


@pytest.mark.parametrize("mesh", [trimesh.Trimesh(), "box.obj"])
def test_unusable_meshes_raise_mesh_error(mesh):
    with pytest.raises(MeshError):
        fingertip_space(mesh)


@pytest.mark.parametrize("kwargs, match", [
    (dict(num_samples=0), "num_samples"), (dict(radius=0.0), "radius"),
    (dict(kappa=-1.0), "kappa"), (dict(gamma=float("nan")), "gamma"),
])
def test_bad_parameters_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        fingertip_space(BOX, **kwargs)


def test_curvature_rejects_nan():
    with pytest.raises(InvalidInputError, match="finite"):
        surface_curvature(np.full((3, 3), np.nan), np.ones((3, 3)), 0.01)
