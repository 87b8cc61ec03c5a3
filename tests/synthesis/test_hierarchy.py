"""Surrogate hierarchy G_Φ (HFTS Eqs. 3–5): partition, balance, sibling edges, node means."""

import itertools

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis import build_hierarchy, fingertip_space

T_P = 10


@pytest.fixture(scope="module")
def space():
    return fingertip_space(trimesh.creation.cylinder(0.033, 0.12, sections=64), num_samples=1500, seed=0)


@pytest.fixture(scope="module")
def tree(space):
    return build_hierarchy(space.points, space.normals, space.penalty, max_leaf_units=T_P, seed=0)


def test_every_unit_is_in_exactly_one_leaf(tree, space):
    assert tree.num_units == space.num_units
    np.testing.assert_array_equal(tree.sizes[0], 1)
    np.testing.assert_array_equal(np.sort(tree.labels[0]), np.arange(space.num_units))


def test_levels_are_nested_partitions_and_the_tree_is_balanced(tree):
    assert tree.level_size(tree.top) == 1 and tree.parents[tree.top][0] == -1
    for level in range(tree.num_levels):
        assert tree.sizes[level].sum() == tree.num_units  # every level covers every unit
    for level in range(tree.num_levels - 1):
        # a unit's node at level i+1 is the parent of its node at level i
        np.testing.assert_array_equal(tree.labels[level + 1], tree.parents[level][tree.labels[level]])
    for level in range(1, tree.num_levels):  # no leaf above level 0
        assert all(len(tree.children(level, j)) >= 1 for j in range(tree.level_size(level)))


def test_branching_follows_the_paper(tree):
    assert tree.level_size(tree.top - 1) == 20
    for level in range(1, tree.top):
        for j in range(tree.level_size(level)):
            size, kids = tree.sizes[level][j], tree.children(level, j)
            if size == 1:
                assert len(kids) == 1  # copied down
            elif size <= T_P:
                assert len(kids) == size  # split into all its units
            else:
                assert 2 <= len(kids) <= 4


def test_sibling_edges_are_exactly_the_nodes_within_the_hop_limit(tree):
    for level in range(tree.top - 2, 0, -1):
        n = tree.level_size(level)
        for a in range(0, n, max(1, n // 12)):
            sib = set(tree.siblings(level, a).tolist())
            within = {b for b in range(n) if b != a and tree.hops(level, a, b) <= tree.hop_limit}
            assert sib == within


def test_hops_count_parent_child_edges(tree):
    level = 1
    a = 0
    b_same_parent = [b for b in tree.children(2, tree.parent(1, a)) if b != a]
    if b_same_parent:
        assert tree.hops(level, a, int(b_same_parent[0])) == 2
    assert tree.hops(level, a, a) == 0


def test_node_means_are_the_means_of_their_units(tree, space):
    for level, j in [(tree.top, 0), (tree.top - 1, 3), (2, 5), (1, 7)]:
        units = tree.units(level, j)
        np.testing.assert_allclose(tree.positions[level][j], space.points[units].mean(axis=0))
        n = space.normals[units].sum(axis=0)
        np.testing.assert_allclose(tree.normals[level][j], n / np.linalg.norm(n))
        assert tree.penalties[level][j] == pytest.approx(space.penalty[units].mean())  # Eq. 5


def test_larger_leaf_threshold_gives_fewer_levels(space, tree):
    coarse = build_hierarchy(space.points, space.normals, space.penalty, max_leaf_units=40, seed=0)
    assert coarse.num_levels < tree.num_levels
    stats = tree.stats()
    assert stats["units"] == space.num_units and stats["levels"] == tree.num_levels
    assert stats["nodes"] == sum(stats["nodes_per_level"])


def test_same_seed_same_tree(space, tree):
    again = build_hierarchy(space.points, space.normals, space.penalty, max_leaf_units=T_P, seed=0)
    for a, b in zip(tree.labels, again.labels):
        np.testing.assert_array_equal(a, b)


def test_few_units_split_directly():
    p = np.random.default_rng(0).normal(size=(5, 3))
    tree = build_hierarchy(p, p / np.linalg.norm(p, axis=1, keepdims=True))
    assert tree.num_levels == 2 and tree.level_size(0) == 5


@pytest.mark.parametrize("points, normals, match", [
    (np.zeros((0, 3)), np.zeros((0, 3)), "no fingertip units"),
    (np.zeros((4, 3)), np.zeros((4, 2)), "shape|\\(n, 3\\)"),
    (np.full((4, 3), np.nan), np.ones((4, 3)), "finite"),
])
def test_bad_inputs_raise(points, normals, match):
    with pytest.raises(InvalidInputError, match=match):
        build_hierarchy(points, normals)


def test_bad_parameters_raise(space):
    for kwargs in (dict(max_leaf_units=0), dict(branching=1), dict(hop_limit=1), dict(seed=1.5)):
        with pytest.raises(InvalidInputError):
            build_hierarchy(space.points, space.normals, **kwargs)
    with pytest.raises(InvalidInputError, match="level"):
        build_hierarchy(space.points, space.normals).siblings(99, 0)


def test_units_cover_the_level(tree):
    level = 2
    allunits = list(itertools.chain.from_iterable(tree.units(level, j) for j in range(tree.level_size(level))))
    assert sorted(allunits) == list(range(tree.num_units))
