import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach import (
    PAPER_ATTRACTORS,
    PAPER_REPELLERS,
    PAPER_SETTINGS,
    FieldStatus,
    ReachField,
)

STARTS = [(0.2, 0.2), (0.2, 5.0), (5.5, 5.5), (5.8, 0.3), (0.0, 2.5), (3.0, 5.5), (1.5, 0.2), (-0.2, -0.4)]


def paper_field(setting, **kw):
    return ReachField(PAPER_ATTRACTORS, PAPER_REPELLERS, PAPER_SETTINGS[setting], obstacle_radius=0.2, **kw)


@pytest.mark.parametrize("setting", ["T", "S"])
def test_converges_to_an_attractor_without_collision(setting):
    field = paper_field(setting)
    for s in STARTS:
        r = field.run(s)
        assert r.status is FieldStatus.CONVERGED, (s, r.status)
        assert np.linalg.norm(r.final - PAPER_ATTRACTORS[r.attractor_index]) <= field.tol
        assert not r.collided
        assert np.all(np.isfinite(r.path))


def test_s_trajectories_pass_closer_to_obstacles_than_t():
    t, s = paper_field("T"), paper_field("S")
    ct = np.array([min(t.run(x).min_clearance) for x in STARTS])
    cs = np.array([min(s.run(x).min_clearance) for x in STARTS])
    assert np.all(cs <= ct + 1e-9)
    assert cs.mean() < ct.mean() - 0.05


def test_2d_step_is_complex_newton_step_of_attractor_polynomial():
    field = ReachField(PAPER_ATTRACTORS, [], None, max_step=1e9)
    a = PAPER_ATTRACTORS[:, 0] + 1j * PAPER_ATTRACTORS[:, 1]
    for z in (1.3 + 0.7j, -2.0 + 4.0j, 5.0 - 1.0j):
        h = np.prod(z - a)
        dh = (z - a[0]) + (z - a[1])
        nxt = z - h / dh
        assert np.allclose(field.step([z.real, z.imag]), [nxt.real, nxt.imag])


def test_scalar_and_vectorised_steps_agree():
    field = paper_field("S")
    pts = np.random.default_rng(0).uniform(-1, 7, size=(300, 2))
    assert np.allclose(field.step_many(pts), [field.step(p) for p in pts], atol=1e-13)


def test_never_nan_at_roots_and_far_away():
    field = paper_field("T")
    for p in [*PAPER_ATTRACTORS, *np.concatenate(PAPER_REPELLERS), (1e6, -1e6), (3.75, 2.75)]:
        nxt = field.step(np.asarray(p, dtype=float))
        assert np.all(np.isfinite(nxt))
        assert np.linalg.norm(nxt - p) <= field.max_step + 1e-12


def test_singular_point_between_two_attractors():
    field = ReachField([[-1.0, 0.0], [1.0, 0.0]], [], None)
    r = field.run([0.0, 0.0])
    assert r.status is FieldStatus.SINGULAR and r.iterations == 0


def test_failure_is_a_status_not_an_exception():
    stalled = paper_field("T").run((0.3, 3.5))
    assert stalled.status is FieldStatus.STALLED
    few = paper_field("T", max_iterations=3).run((0.2, 0.2))
    assert few.status is FieldStatus.MAX_ITERATIONS and few.iterations == 3


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(attractors=[[2.5, 2.0]]), "inside an obstacle"),
        (dict(attractors=[[np.nan, 1.0]]), "NaN"),
        (dict(entropies=(1.0, [1.0])), "one per set"),
        (dict(entropies=(-1.0, [1.0, 1.0])), ">= 0"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    args = dict(attractors=PAPER_ATTRACTORS, repeller_sets=PAPER_REPELLERS, entropies=PAPER_SETTINGS["T"])
    args.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        ReachField(args["attractors"], args["repeller_sets"], args["entropies"], obstacle_radius=0.2)


def test_bad_start_raises():
    field = paper_field("T")
    with pytest.raises(InvalidInputError, match="finite"):
        field.run((np.nan, 0.0))
    with pytest.raises(InvalidInputError, match="inside an obstacle"):
        field.run((2.55, 2.0))
    with pytest.raises(InvalidInputError, match="finite"):
        field.step([np.inf, 0.0])
