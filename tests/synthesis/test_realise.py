"""The realisation step's candidate loop (drake_grasp.synthesis.realise), without a table or a mesh."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis import hfts_planner, realise
from drake_grasp.synthesis.hfts_graph import HFTSNode
from drake_grasp.synthesis.planner_settings import PlannerSettings
from drake_grasp.synthesis.quality import cross3


def _row(q, r):
    return np.array([q - 5 * r, q - 5 * r, 0.1, 0, q, r])  # (θ, w θ, A, index, Q, R)


def _stub_realiser(outcomes, **kw):
    """A Realiser whose per-triple realisation returns the queued (candidate, why) outcomes."""
    rz = realise.Realiser(None, None, PlannerSettings(realize_attempts=3, diversity=0.01), **kw)
    queue = list(outcomes)
    rz.realise = lambda pts, nrm, quality: queue.pop(0)
    return rz


def _contacts(node):
    return np.full((3, 3), float(node.nodes[0])), np.zeros((3, 3))  # node k: every contact at (k, k, k)


def test_public_names_stay_importable_from_the_planner():
    assert hfts_planner.GraspCandidate is realise.GraspCandidate
    assert hfts_planner.PlannerSettings is PlannerSettings


def test_best_of_skips_infeasible_counts_reasons_and_stops_at_the_attempt_limit():
    cand = object.__new__(realise.GraspCandidate)
    rz = _stub_realiser([(None, "hand collides with the object (3.0 mm)"), (None, "hand below the table (x)"),
                         (cand, "ok")])
    ranked = [(HFTSNode(0, (0, 1, 2)), _row(0.0, 0.001)),  # Q = 0: not tried
              (HFTSNode(0, (1, 2, 3)), _row(0.1, 0.03)),  # R > max_residual: not tried
              (HFTSNode(0, (2, 3, 4)), _row(0.1, 0.001)),
              (HFTSNode(0, (3, 4, 5)), _row(0.1, 0.001)),
              (HFTSNode(0, (4, 5, 6)), _row(0.1, 0.001))]
    assert rz.best_of(ranked, _contacts) is cand
    assert rz.rejections == {"hand collides with the object": 1, "hand below the table": 1}
    assert rz.any_clear and len(rz.tried) == 3
    # the same nodes again (the next descent): all tried already, nothing realised, reason kept
    assert rz.best_of(ranked, _contacts) is None
    assert rz.reason == "hand below the table (x)"


class _Table:
    """Table stand-in: ``alternatives`` gives ``count`` configurations, all within max_residual."""

    def alternatives(self, pts, nrm, count):
        return np.arange(count), np.zeros(count)


def _stub_configurations(outcomes, **kw):
    """A Realiser whose per-configuration realisation (realise_with) returns the queued outcomes."""
    rz = realise.Realiser(_Table(), None, PlannerSettings(realize_attempts=3, diversity=0.01), **kw)
    queue = list(outcomes)
    rz.realise_with = lambda pts, nrm, idx, res, quality: queue.pop(0)
    return rz


def test_best_of_skips_triples_next_to_a_failed_one_and_reports_the_arm():
    def cand():
        return object.__new__(realise.GraspCandidate)

    # every configuration realises, the arm never reaches: 1 + arm_alternatives configurations tried
    calls = []
    rz = _stub_configurations([(cand(), "ok")] * 4, arm_check=lambda c: calls.append(c))
    ranked = [(HFTSNode(0, (5, 1, 2)), _row(0.1, 0.001)), (HFTSNode(1, (5, 1, 2)), _row(0.1, 0.001))]
    assert rz.best_of(ranked, _contacts) is None  # arm fails; the second triple is at the same contacts
    assert len(calls) == 1 + rz.settings.arm_alternatives
    assert rz.reason == "the arm cannot reach the palm pose (iiwa IK failed)"
    assert rz.rejections == {realise.ARM_REASON: 1} and rz.any_clear and len(rz.tried) == 1


def test_an_arm_failure_moves_on_to_the_next_table_configuration():
    first, third = object.__new__(realise.GraspCandidate), object.__new__(realise.GraspCandidate)
    third.arm_q = None
    rz = _stub_configurations([(first, "ok"), (None, "hand below the table (-3 mm)"), (third, "ok")],
                              arm_check=lambda c: np.ones(7) if c is third else None)
    got = rz.best_of([(HFTSNode(0, (5, 1, 2)), _row(0.1, 0.001))], _contacts)
    assert got is third and np.array_equal(got.arm_q, np.ones(7)) and rz.rejections == {}
    # without an arm failure the realisation failures alone end the triple after table_alternatives
    rz = _stub_configurations([(None, "hand below the table (-3 mm)"), (None, "hand collides with the object (2 mm)")])
    assert rz.best_of([(HFTSNode(0, (5, 1, 2)), _row(0.1, 0.001))], _contacts) is None
    assert rz.rejections == {"hand collides with the object": 1} and not rz.any_clear


def test_cross3_is_np_cross_bit_for_bit():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(50, 3, 3)), rng.normal(size=(3,))
    assert np.array_equal(cross3(a, b), np.cross(a, b))
    assert np.array_equal(cross3(a, a[::-1]), np.cross(a, a[::-1]))


def test_node_hash_and_order_are_the_tuples():
    a, b = HFTSNode(1, (2, 3, 4)), HFTSNode(1, (2, 3, 5))
    assert hash(a) == hash((1, (2, 3, 4))) and a < b and {a: 1}[HFTSNode(1, (2, 3, 4))] == 1


@pytest.mark.parametrize("change", [{"start_window": 2.5}, {"table_alternatives": 0}, {"arm_alternatives": -1},
                                    {"arm_alternatives": 1.5}])
def test_bad_realisation_and_start_settings_are_refused(change):
    with pytest.raises(InvalidInputError, match=next(iter(change))):
        PlannerSettings(**change).validate()
