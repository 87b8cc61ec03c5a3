import numpy as np
import pytest

from drake_grasp.enclose import KnotStatus, MomentumModel, PlanarFinger, allegro_finger, estimate_convergence, plan_knots
from drake_grasp.errors import InvalidInputError


def _finite(res):
    return all(np.isfinite(a).all() for a in (res.knots, res.errors, res.momenta, res.tips))


def test_planar_iteration_converges_from_a_grid_of_starts():
    f = PlanarFinger()
    contact = f.point(np.array([np.pi / 2 + 0.4, 1.0]))
    results = [plan_knots(f, [a, b], contact)
               for a in np.linspace(0.6, 2.6, 9) for b in np.linspace(0.2, 2.4, 9)]
    converged = [r for r in results if r.converged]
    assert len(converged) / len(results) > 0.9
    for r in converged:
        assert r.errors[-1] <= 1e-6
        assert r.arrival_momentum < 1e-15  # |G2| ~ |r|^3 / dt^2
        assert np.all(np.diff(r.momenta) < 0)  # monotone decrease of the momentum
    assert all(_finite(r) for r in results)


def test_planar_discrepancy_converges_linearly_with_ratio_two_thirds():
    f = PlanarFinger()
    res = plan_knots(f, [1.2, 0.8], f.point(np.array([1.9, 1.1])))
    rate = estimate_convergence(res.errors)
    assert res.converged
    assert rate.order == pytest.approx(1.0, abs=0.05)
    assert rate.ratio == pytest.approx(2 / 3, abs=0.01)
    ratios = res.momenta[-6:][1:] / res.momenta[-6:][:-1]
    np.testing.assert_allclose(ratios, (2 / 3) ** 3, rtol=0.02)  # momentum shrinks by 8/27 per knot


def test_spatial_momentum_converges_quadratically_on_the_allegro_index():
    chain = allegro_finger("index")
    contact = chain.point(np.array([0.1, 0.9, 0.8, 0.6]))
    res = plan_knots(chain, [0.0, 0.4, 0.4, 0.3], contact, tol=1e-10)
    assert res.converged
    assert estimate_convergence(res.errors).order > 1.8
    assert res.iterations <= 8
    res_curl = plan_knots(chain, [0.0, 0.4, 0.4, 0.3], contact, MomentumModel(
        "spatial", curl_ratio=1.0, curl_axis=(0, 1, 0)), tol=1e-10)
    assert res_curl.converged and estimate_convergence(res_curl.errors).order > 1.8


def test_straight_finger_aiming_along_itself_is_singular():
    f = PlanarFinger()
    res = plan_knots(f, [np.pi / 2, 0.0], [0.0, -1.5])
    assert res.status is KnotStatus.SINGULAR
    assert "singular" in res.message
    assert _finite(res) and len(res.knots) == 1


def test_contact_beyond_reach_is_unreachable():
    f = PlanarFinger()
    res = plan_knots(f, [1.0, 0.5], [0.0, -2.5])
    assert res.status is KnotStatus.UNREACHABLE
    assert "reachable" in res.message and _finite(res)
    chain = allegro_finger("middle")
    assert plan_knots(chain, np.zeros(4), [0.0, 0.0, 0.5]).status is KnotStatus.UNREACHABLE


def test_contact_outside_joint_limits_is_unreachable():
    chain = allegro_finger("index")
    # inside the links' reach, but only with abduction -1.2 rad (limit -0.47)
    contact = chain.point(np.array([-1.2, 0.8, 0.7, 0.6]))
    res = plan_knots(chain, [0.0, 0.3, 0.3, 0.3], contact)
    assert res.status is KnotStatus.UNREACHABLE
    assert "joint limits" in res.message
    assert np.all(res.knots >= chain.lower) and np.all(res.knots <= chain.upper)
    assert _finite(res)


def test_bad_inputs_raise():
    f = PlanarFinger()
    with pytest.raises(InvalidInputError, match="finite"):
        plan_knots(f, [np.nan, 0.0], [0.0, -1.0])
    with pytest.raises(InvalidInputError, match="2-vector"):
        plan_knots(f, [1.0, 0.5], [0.0, -1.0, 0.0])
    with pytest.raises(InvalidInputError, match="joint limits"):
        plan_knots(allegro_finger("index"), [1.0, 0.0, 0.0, 0.0], [0.05, 0.05, 0.2])
