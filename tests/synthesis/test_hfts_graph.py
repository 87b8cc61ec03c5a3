"""The lazy HFTS product graph (Eqs. 6–9): edges, parents/children, quality, penalty."""

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis import (
    HFTSGraph,
    HFTSNode,
    build_hierarchy,
    epsilon,
    fingertip_space,
)


@pytest.fixture(scope="module")
def graph():
    fs = fingertip_space(trimesh.creation.cylinder(0.033, 0.12, sections=64), num_samples=1200, seed=0)
    return HFTSGraph(build_hierarchy(fs.points, fs.normals, fs.penalty, seed=0), mu=0.5,
                     center=np.zeros(3))


def test_same_level_neighbours_change_components_to_siblings_only(graph):
    h = graph.hierarchy
    node = graph.random_node(h.top - 3, np.random.default_rng(0))  # grandparent below the root
    options = [set([j]) | set(h.siblings(node.level, j).tolist()) for j in node.nodes]
    neighbours = list(graph.neighbours(node))
    assert len(neighbours) == np.prod([len(o) for o in options]) - 1
    assert node not in neighbours
    assert all(nb.level == node.level and all(c in o for c, o in zip(nb.nodes, options)) for nb in neighbours)
    rng = np.random.default_rng(1)
    assert all(graph.random_neighbour(node, rng) in set(neighbours) for _ in range(20))


def test_children_and_parents_are_inverse(graph):
    rng = np.random.default_rng(2)
    node = graph.random_node(graph.hierarchy.top - 1, rng)
    kids = list(graph.children(node))
    assert len(kids) == np.prod([len(graph.hierarchy.children(node.level, j)) for j in node.nodes])
    assert all(graph.parent(k) == node for k in kids)
    assert graph.parent(graph.random_child(node, rng)) == node


def test_the_product_is_never_materialised(graph):
    level = 1
    assert graph.level_size(level) == graph.hierarchy.level_size(level) ** 3 > 10**8
    node = graph.random_node(level, np.random.default_rng(3))
    assert next(graph.neighbours(node)).level == level


def test_quality_is_epsilon_of_the_node_means_and_penalty_the_minimum(graph):
    rng = np.random.default_rng(4)
    nodes = [graph.random_node(graph.hierarchy.top - 1, rng) for _ in range(40)]
    q = graph.quality(nodes)
    p = np.stack([graph.contacts(nd)[0] for nd in nodes])
    n = np.stack([graph.contacts(nd)[1] for nd in nodes])
    np.testing.assert_allclose(q, epsilon(p, n, mu=0.5, torque_scale=graph.torque_scale, center=np.zeros(3)))
    assert graph.quality(nodes[0]) == q[0]
    h = graph.hierarchy
    for nd in nodes[:5]:
        assert graph.penalty(nd) == min(h.penalties[nd.level][j] for j in nd.nodes)  # Eq. 7


def test_a_force_closure_node_exists_at_the_second_top_level(graph):
    rng = np.random.default_rng(5)
    nodes = [graph.random_node(graph.hierarchy.top - 1, rng) for _ in range(200)]
    assert np.max(graph.quality(nodes)) > 0


def test_edges_at_the_ends_of_the_hierarchy_raise(graph):
    with pytest.raises(InvalidInputError):
        graph.parent(HFTSNode(graph.hierarchy.top, (0, 0, 0)))
    with pytest.raises(InvalidInputError):
        graph.random_child(HFTSNode(0, (0, 1, 2)), np.random.default_rng(0))
