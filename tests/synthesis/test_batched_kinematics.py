"""Batched refinement and batched product-graph moves agree with their one-at-a-time versions."""

import numpy as np
import pytest

from drake_grasp.objects import get_object
from drake_grasp.synthesis.fingertip_space import fingertip_space
from drake_grasp.synthesis.grasp_pose import refine_fingers
from drake_grasp.synthesis.hfts_graph import HFTSGraph
from drake_grasp.synthesis.hierarchy import build_hierarchy


def test_batched_refinement_equals_one_at_a_time(small_table):
    i = 123
    c, d = small_table.centres[i], small_table.pads[i]
    targets = np.stack([c + 0.004, c - 0.003])
    inward = np.stack([d, d])
    both = refine_fingers(small_table.q[i], targets, inward)
    for b in range(2):
        one = refine_fingers(small_table.q[i], targets[b], inward[b])
        np.testing.assert_allclose(both.position_error[b], one.position_error, atol=1e-6)
        start = np.linalg.norm(targets[b] - c, axis=1)
        assert np.all(one.position_error < 0.5 * start)  # every fingertip moved most of the way


@pytest.fixture(scope="module")
def graph():
    obj = get_object("cylinder")
    space = fingertip_space(obj.mesh, num_samples=1500, seed=0)
    return HFTSGraph(build_hierarchy(space.points, space.normals, space.penalty, seed=0))


def test_random_neighbours_are_neighbours(graph):
    rng = np.random.default_rng(1)
    level = 1
    node = graph.random_node(level, rng)
    allowed = set(graph.neighbours(node))
    props = graph.random_neighbours(node, 200, rng)
    assert len(props) == 200 and set(props) <= allowed and node not in props
    a = graph.random_neighbours(node, 50, np.random.default_rng(5))
    assert a == graph.random_neighbours(node, 50, np.random.default_rng(5))  # seeded


def test_child_batch_enumerates_small_products(graph):
    rng = np.random.default_rng(2)
    node = graph.random_node(2, rng)
    every = list(graph.children(node))
    assert sorted(graph.child_batch(node, len(every), rng)) == sorted(every)
    few = graph.child_batch(node, 3, rng) if len(every) > 3 else []
    assert set(few) <= set(every)
