"""Ferrari–Canny epsilon: known answers, agreement with ConvexHull, invariances, errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis import (
    contact_wrenches,
    epsilon,
    epsilon_exact,
    force_closure,
)

AXES = np.vstack([np.eye(3), -np.eye(3)])  # six contacts at ±x, ±y, ±z; outward normals = p


def ellipsoid_grasps(num, seed, semi_axes=(0.05, 0.04, 0.08)):
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(num, 3, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    points = u * semi_axes
    normals = points / np.square(semi_axes)
    return points, normals / np.linalg.norm(normals, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def grasps():
    return ellipsoid_grasps(300, seed=7)


@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0])
def test_six_contacts_match_the_many_edge_limit(mu):
    # Limit of many edges: mu * sqrt(2/3), the pure torque about (1, 1, 1)/sqrt(3). The
    # inscribed 24-gon is within cos(pi/24) of it whatever its phase; ours hits it.
    eps = epsilon_exact(AXES, AXES, mu=mu, num_edges=24)
    assert eps == pytest.approx(mu * np.sqrt(2 / 3), rel=1e-9)


def test_six_contacts_with_eight_edges_depend_on_the_edge_phase_within_bounds():
    values = []
    for seed in range(4):
        R = Rotation.random(random_state=seed).as_matrix()
        values.append(epsilon(AXES @ R.T, AXES @ R.T, mu=0.5, num_edges=8))
    assert all(0.37717 - 1e-5 <= v <= 0.40825 + 1e-9 for v in values)
    assert max(values) - min(values) > 1e-3  # the fallback tangent follows the object axes


def test_two_contacts_are_never_force_closure():
    p = np.array([[0.05, 0, 0], [-0.05, 0, 0]])
    assert epsilon(p, p, mu=1.0) == 0.0
    assert epsilon_exact(p, p, mu=1.0) == 0.0


def test_frictionless_contacts_through_the_centre_give_zero():
    assert epsilon(AXES, AXES, mu=0.0) == 0.0
    assert epsilon_exact(AXES, AXES, mu=0.0) == 0.0
    assert epsilon(AXES[[0, 1, 3]], AXES[[0, 1, 3]], mu=0.0) == 0.0


@pytest.mark.parametrize("num_edges", [4, 8])
@pytest.mark.parametrize("mu", [0.5, 1.0])
def test_batched_equals_looped_convex_hull(grasps, mu, num_edges):
    points, normals = grasps
    fast = epsilon(points, normals, mu=mu, num_edges=num_edges)
    exact = np.array([epsilon_exact(p, n, mu=mu, num_edges=num_edges) for p, n in zip(points, normals)])
    fc = exact > 0
    assert fc.sum() > 20  # the sample exercises force-closure grasps
    np.testing.assert_allclose(fast[fc], exact[fc], rtol=1e-6)
    np.testing.assert_array_equal(fast > 0, fc)


def test_force_closure_agrees_with_epsilon(grasps):
    points, normals = grasps
    np.testing.assert_array_equal(force_closure(points, normals, mu=0.5),
                                  epsilon(points, normals, mu=0.5) > 1e-9)


def test_more_friction_never_lowers_epsilon(grasps):
    points, normals = grasps
    low, high = epsilon(points, normals, mu=0.4), epsilon(points, normals, mu=0.8)
    assert np.all(high >= low - 1e-12)
    assert np.sum(high > 0) > np.sum(low > 0)


def test_epsilon_is_unitless_under_scaling(grasps):
    points, normals = grasps
    np.testing.assert_allclose(epsilon(10 * points, normals, mu=0.5), epsilon(points, normals, mu=0.5),
                               rtol=1e-9, atol=1e-12)


def test_four_contacts_use_the_exact_hull():
    p = AXES[:4]
    assert epsilon(p, p, mu=0.7) == pytest.approx(epsilon_exact(p, p, mu=0.7))


def test_wrenches_have_unit_normal_force_and_scaled_torque():
    p = np.array([[[0.1, 0, 0], [0, 0.05, 0], [0, 0, -0.05]]])
    w = contact_wrenches(p, p, mu=0.3, num_edges=6)
    assert w.shape == (1, 3, 6, 6)
    inward = -p / np.linalg.norm(p, axis=-1, keepdims=True)
    np.testing.assert_allclose(np.einsum("bmkd,bmd->bmk", w[..., :3], inward), 1.0)
    # default torque scale 1 / 0.1 m: |torque| of the farthest contact's edge = mu * 0.1 / 0.1
    np.testing.assert_allclose(np.linalg.norm(w[0, 0, :, 3:], axis=-1), 0.3)


unit_vectors = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.2)


@settings(max_examples=25, deadline=None)
@given(rotvec=st.tuples(*[st.floats(-3, 3)] * 3), seed=st.integers(0, 10_000),
       order=st.permutations([0, 1, 2]))
def test_invariant_to_rotation_and_permutation(rotvec, seed, order):
    points, normals = ellipsoid_grasps(8, seed)
    R = Rotation.from_rotvec(rotvec).as_matrix()
    base = epsilon(points, normals, mu=0.8)
    rotated = epsilon(points @ R.T, normals @ R.T, mu=0.8)
    permuted = epsilon(points[:, list(order)], normals[:, list(order)], mu=0.8)
    np.testing.assert_allclose(rotated, base, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(permuted, base, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(points=np.zeros((2, 3, 2)), normals=np.ones((2, 3, 2)), mu=0.5), "shape"),
    (dict(points=np.zeros((2, 3, 3)), normals=np.ones((2, 4, 3)), mu=0.5), "same shape"),
    (dict(points=np.full((1, 3, 3), np.nan), normals=np.ones((1, 3, 3)), mu=0.5), "finite"),
    (dict(points=np.zeros((1, 3, 3)), normals=np.zeros((1, 3, 3)), mu=0.5), "non-zero"),
    (dict(points=np.zeros((1, 3, 3)), normals=np.ones((1, 3, 3)), mu=-0.1), "mu"),
    (dict(points=np.zeros((1, 3, 3)), normals=np.ones((1, 3, 3)), mu=0.5, num_edges=2), "num_edges"),
    (dict(points=np.eye(3)[None], normals=np.ones((1, 3, 3)), mu=0.5, torque_scale=-1.0), "torque_scale"),
    (dict(points=np.eye(3)[None], normals=np.ones((1, 3, 3)), mu=0.5, center=[0, 0]), "center"),
])
def test_bad_inputs_raise_clear_errors(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        epsilon(**kwargs)


def test_dependent_tangent_wrenches_fall_back_to_the_exact_hull():
    # Two coincident contacts make the 6x6 tangent-wrench matrix singular.
    p = np.array([[[0.05, 0, 0], [0.05, 0, 0], [-0.05, 0.01, 0]],
                  [[0.05, 0, 0], [0, 0.05, 0], [-0.05, 0, 0.01]]])
    np.testing.assert_allclose(epsilon(p, p, mu=0.8), epsilon_exact(p, p, mu=0.8), atol=1e-12)
    assert epsilon(p, p, mu=0.8)[0] == 0.0


def test_rounded_negative_norm_is_unknown_not_a_warning():
    """A candidate facet whose |u|² rounds below 0 gives NaN (exact hull fallback), silently."""
    import warnings

    from drake_grasp.synthesis.wrench_facets import _min_offset

    b = np.array([[1.0, 2.0]])
    norm2 = np.array([[-1e-18, 4.0]])
    pos = np.array([[True, True]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = _min_offset(b, norm2, pos, ~pos, np.zeros_like(pos))
    assert np.isnan(out[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _min_offset(b, norm2, pos, ~pos, np.array([[True, False]]))[0] == 1.0


def test_signed_epsilon_is_negative_below_force_closure():
    """signed=True keeps epsilon of force-closure grasps and gives < 0, ordered, short of closure."""
    from drake_grasp.synthesis import epsilon as eps

    ang = np.radians([90.0, 210.0, 330.0])
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], axis=1)  # three contacts around z
    fc = eps(ring, ring, mu=0.5)
    assert fc > 0 and eps(ring, ring, mu=0.5, signed=True) == fc
    # Tilt the normals towards +z: the contacts push ever more downwards (no balance in z).
    tilted = []
    for t in (0.9, 1.2):
        n = ring * np.cos(t) + np.array([0.0, 0.0, np.sin(t)])
        assert eps(ring, n, mu=0.5) == 0.0
        tilted.append(eps(ring, n, mu=0.5, signed=True))
    assert tilted[0] < 0 and tilted[1] < tilted[0]


def test_tilt_approximates_parallel_normal_triples_without_the_hull():
    """Two fingers on one face of a box and the thumb on the opposite face (the tangent
    wrenches are dependent): ``tilt`` gives the exact epsilon to ~1e-4, not NaN or qhull's."""
    from drake_grasp.synthesis.quality import _cone_parts
    from drake_grasp.synthesis.wrench_facets import epsilon3

    rng = np.random.default_rng(3)
    B = 40
    p = np.zeros((B, 3, 3))
    p[:, 0] = np.c_[np.full(B, -0.03), rng.uniform(-0.02, 0.02, (B, 2))]  # thumb on x = -3 cm
    p[:, 1:] = np.concatenate([np.full((B, 2, 1), 0.03), rng.uniform(-0.02, 0.02, (B, 2, 2))], axis=2)
    n = np.sign(p[..., :1]) * np.array([1.0, 0.0, 0.0])  # outward ±x
    a, Bt = _cone_parts(p, n, 0.5, None, 10.0)
    assert np.all(np.isnan(epsilon3(a, Bt, 8)))  # the facet enumeration does not apply
    exact = epsilon_exact(p, n, mu=0.5, torque_scale=10.0)
    tilted = epsilon(p, n, mu=0.5, torque_scale=10.0, tilt=1e-4)
    assert np.any(exact > 0) and np.any(exact == 0)
    np.testing.assert_allclose(tilted, exact, atol=2e-4)
    np.testing.assert_array_equal(epsilon(p, n, mu=0.5, torque_scale=10.0), exact)  # default: the hull


def test_vectorised_and_looped_facet_enumeration_agree(grasps):
    """Small batches take the permutation-vectorised (polygon, edge, vertex) path, large ones
    the loop; both give the same numbers."""
    from drake_grasp.synthesis import wrench_facets
    from drake_grasp.synthesis.quality import _cone_parts

    points, normals = grasps
    a, Bt = _cone_parts(points[:40], normals[:40], 0.5, None, None)
    small = wrench_facets.epsilon3(a, Bt, 8, signed=True)
    big = wrench_facets.epsilon3(np.concatenate([a] * 2), np.concatenate([Bt] * 2), 8, signed=True)
    assert 40 <= wrench_facets._SMALL_BATCH < 80
    np.testing.assert_array_equal(np.isnan(small), np.isnan(big[:40]))
    np.testing.assert_allclose(small, big[:40], rtol=1e-12, atol=1e-15)
