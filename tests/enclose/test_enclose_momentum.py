import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.enclose import PLANAR, SPATIAL, MomentumModel, PlanarFinger, finger_momentum, \
    finger_momentum_jacobian
from drake_grasp.errors import InvalidInputError

vec = st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=3, max_size=3).map(np.array)


def central_fd(f, q, h=1e-6):
    q = np.asarray(q, dtype=float)
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)


@given(vec, vec)
@settings(max_examples=50, deadline=None)
def test_planar_discrepancy_is_the_triple_product(r3, v3):
    r, v = r3[:2], v3[:2]
    G = MomentumModel(PLANAR, mass=2.0).momentum(r, v)
    R, V = np.append(r, 0.0), np.append(v, 0.0)
    np.testing.assert_allclose(G, 2.0 * np.cross(np.cross(V, R), V)[:2], atol=1e-9)


@given(vec, vec)
@settings(max_examples=50, deadline=None)
def test_spatial_momentum_is_angular_plus_linear(r, v):
    G = MomentumModel(SPATIAL, mass=0.5).momentum(r, v)
    np.testing.assert_allclose(G, np.cross(r, 0.5 * v) + 0.5 * v, atol=1e-12)


@pytest.mark.parametrize("kind,kappa", [(PLANAR, 1.0), (SPATIAL, 0.0), (SPATIAL, 0.7)])
def test_partials_and_total_gradient_fd(kind, kappa):
    m = MomentumModel(kind, knot_interval=0.2, curl_ratio=kappa, curl_axis=(0.2, 1.0, 0.1))
    rng = np.random.default_rng(0)
    r, v = rng.normal(size=m.dim), rng.normal(size=m.dim)
    G_r, G_v = m.partials(r, v)
    np.testing.assert_allclose(G_r, central_fd(lambda x: m.momentum(x, v), r), atol=1e-7)
    np.testing.assert_allclose(G_v, central_fd(lambda x: m.momentum(r, x), v), atol=1e-7)
    np.testing.assert_allclose(m.gradient(r), central_fd(m.momentum, r), atol=1e-6)


def test_closing_field_flux_and_curl():
    m = MomentumModel(PLANAR, knot_interval=0.5, curl_ratio=2.0)
    assert np.trace(m.V) == pytest.approx(-2 / 0.5)
    assert m.V[1, 0] - m.V[0, 1] == pytest.approx(-2 * 2.0 / 0.5)


def test_momentum_vanishes_only_at_contact():
    f = PlanarFinger()
    m = MomentumModel(PLANAR)
    q = np.array([1.3, 0.8])
    c = f.point(q)
    assert np.all(finger_momentum(f, q, c, m) == 0)
    assert np.linalg.norm(finger_momentum(f, q + 0.01, c, m)) > 0
    np.testing.assert_allclose(finger_momentum_jacobian(f, q + 0.1, c, m),
                               central_fd(lambda x: finger_momentum(f, x, c, m), q + 0.1), rtol=1e-6)


def test_invalid_models_say_what_is_valid():
    with pytest.raises(InvalidInputError, match="curl_ratio != 0"):
        MomentumModel(PLANAR, curl_ratio=0.0)
    with pytest.raises(InvalidInputError, match="positive time"):
        MomentumModel(SPATIAL, knot_interval=0.0)
    with pytest.raises(InvalidInputError, match="'planar' or 'spatial'"):
        MomentumModel("cubic")
