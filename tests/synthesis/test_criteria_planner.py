"""The criteria planner on the cylinder at its default palm poses: force-closure grasps at a local
maximum of the search's score, distinct across trials, reproducible with a seed."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.objects import get_object
from drake_grasp.synthesis.criteria_planner import CriteriaPlanner, CriteriaSettings


@pytest.fixture(scope="module")
def planner(full_table):
    return CriteriaPlanner(get_object("cylinder"), full_table)


def test_trials_give_distinct_force_closure_grasps(planner):
    rng = np.random.default_rng(0)
    results = [planner.plan(rng) for _ in range(3)]
    assert all(r.success for r in results), [r.reason for r in results]
    for r in results:
        assert r.grasp.quality > 0 and r.criteria["GQ"] > 0 and np.isfinite(r.criteria["JTR"])
        assert r.criteria["vtr_Gh"] > 0
    c = [r.grasp.contacts for r in results]
    for i in range(3):
        for j in range(i):
            assert np.linalg.norm(c[i] - c[j], axis=1).max() > planner.settings.distinct_radius


def test_direct_search_ends_at_a_local_maximum(planner):
    searched = 0
    for k in range(len(planner.palm_poses)):
        setup = planner.setup(k)
        start = planner.preliminary(setup)
        if start is None:
            continue
        triple, values, _ = planner.direct_search(setup, start)
        best = planner.score(values)[0]
        moves = planner.neighbourhood(setup, triple)
        if len(moves):
            searched += 1
            break
    assert searched, "no palm pose with a searchable neighbourhood"
    assert np.all(planner.score(planner.evaluate(setup, moves)) <= best + 1e-12)
    assert best >= planner.score(planner.evaluate(setup, start[None]))[0]


def test_same_seed_same_grasp(full_table):
    a = CriteriaPlanner(get_object("cylinder"), full_table).plan(np.random.default_rng(5))
    b = CriteriaPlanner(get_object("cylinder"), full_table).plan(np.random.default_rng(5))
    assert a.success and np.array_equal(a.grasp.contacts, b.grasp.contacts)


def test_bad_settings_are_refused(full_table):
    with pytest.raises(InvalidInputError, match="gamma"):
        CriteriaSettings(gamma=2.0).validate()
    with pytest.raises(InvalidInputError, match="task wrenches"):
        CriteriaSettings(task_wrenches=np.zeros((2, 6))).validate()


def test_grasp_properties_of_a_realised_grasp_match_the_planners(planner):
    """JTR and vtr(G_h) from a record's contacts, hand configuration and palm (any planner's grasp)
    equal the planner's own, computed from its accessible-point Jacobians."""
    from drake_grasp.synthesis.criteria_realise import grasp_properties

    result = planner.plan(np.random.default_rng(11))
    assert result.success
    g = result.grasp
    props = grasp_properties(g.contacts, g.normals, g.hand_q, g.R_OH, center=planner.center, settings=planner.settings)
    assert props["JTR"] == pytest.approx(result.criteria["JTR"], rel=1e-6)
    assert props["vtr_Gh"] == pytest.approx(result.criteria["vtr_Gh"], rel=1e-6)
