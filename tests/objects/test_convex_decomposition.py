"""Convex primitives, the distance measure and the decomposition fallback."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import InvalidInputError
from drake_grasp.objects import convex_decomposition, get_object, inside_convex_parts, shapes
from drake_grasp.objects.decompose import _distance_to_parts, bisection_parts, protrusion, surface_error


def _l_shape() -> trimesh.Trimesh:
    a = trimesh.creation.box(extents=(0.1, 0.03, 0.03))
    a.apply_translation((0.05, 0.015, 0.015))
    b = trimesh.creation.box(extents=(0.03, 0.1, 0.03))
    b.apply_translation((0.015, 0.05, 0.015))
    return trimesh.boolean.union([a, b], engine="manifold")


def test_fast_distance_equals_brute_force_closest_points():
    jug = get_object("jug")
    rng = np.random.default_rng(0)
    lo, hi = jug.mesh.bounds
    points = rng.uniform(lo - 0.01, hi + 0.01, size=(400, 3))
    brute = np.min([trimesh.proximity.closest_point(p, points)[1] for p in jug.parts], axis=0)
    # Face planes of sliver hull triangles carry ~1e-5 rad of normal round-off: agree to 1 um.
    np.testing.assert_allclose(_distance_to_parts(points, jug.parts), brute, atol=1e-6)


def test_inside_convex_parts_is_exact_for_a_box():
    box = get_object("box")  # 60 x 60 x 120 mm on z = 0
    points = np.array([[0, 0, 0.06], [0.0299, 0, 0.06], [0.0301, 0, 0.06], [0, 0, -0.001]])
    np.testing.assert_array_equal(inside_convex_parts(box.parts, points), [True, True, False, False])


def test_protrusion_measures_an_oversized_part():
    mesh = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    bigger = trimesh.creation.box(extents=(0.05, 0.04, 0.04))  # 5 mm out on both x faces
    assert protrusion(mesh, [bigger]) == pytest.approx(0.005, abs=1e-6)
    assert protrusion(mesh, [mesh]) == pytest.approx(0.0, abs=1e-9)


def test_convex_mesh_gives_its_hull():
    cylinder = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32)
    parts = convex_decomposition(cylinder)
    assert len(parts) == 1
    assert parts[0].volume == pytest.approx(cylinder.volume)


def test_bisection_fallback_splits_an_l_shape_exactly():
    mesh = _l_shape()
    parts = bisection_parts(mesh)
    assert len(parts) == 2
    assert sum(p.volume for p in parts) == pytest.approx(mesh.volume, rel=1e-5)
    assert surface_error(mesh, parts, n=5000).max < 1e-6
    assert protrusion(mesh, parts) < 1e-6


def test_frustum_volume_matches_the_polygon_formula():
    n, r0, r1, h = 48, 0.03, 0.02, 0.05
    area = lambda r: 0.5 * n * r**2 * np.sin(2 * np.pi / n)  # noqa: E731
    expected = h / 3 * (area(r0) + area(r1) + np.sqrt(area(r0) * area(r1)))
    assert shapes.frustum(0.0, h, r0, r1, segments=n).volume == pytest.approx(expected, rel=1e-9)


def test_revolved_profile_skips_steps_and_rejects_bad_profiles():
    parts = shapes.revolved([(0, 0.03), (0.1, 0.03), (0.1, 0.015), (0.12, 0.015)])
    assert len(parts) == 2
    assert all(p.is_convex for p in parts)
    with pytest.raises(InvalidInputError):
        shapes.revolved([(0.1, 0.03), (0.0, 0.03)])
    with pytest.raises(InvalidInputError):
        shapes.revolved([(0.0, 0.03)])
    with pytest.raises(InvalidInputError):
        shapes.frustum(0.1, 0.0, 0.03, 0.03)


def test_arc_handle_is_a_connected_chain_of_convex_segments():
    segments = shapes.arc_handle(
        (0.0, 0.0), (0.05, 0.04), (-1.0, 1.0), width=0.02, thickness=0.015, n_segments=6
    )
    assert len(segments) == 6 and all(s.is_convex for s in segments)
    union = trimesh.boolean.union(segments, engine="manifold")
    assert union.is_watertight and union.body_count == 1
    assert union.volume < sum(s.volume for s in segments)  # neighbours overlap, not just touch
    with pytest.raises(InvalidInputError):
        shapes.arc_handle((0.0, 0.0), (0.05, 0.04), (-1.0, 1.0), width=-0.02, thickness=0.015)


def test_without_coacd_the_bisection_fallback_is_used(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "coacd", None)  # makes `import coacd` raise ImportError
    mesh = _l_shape()
    parts = convex_decomposition(mesh)
    assert len(parts) == 2
    assert surface_error(mesh, parts, n=5000).max < 1e-6


def test_decomposition_is_deterministic():
    mesh = _l_shape()
    first = convex_decomposition(mesh, seed=0)
    second = convex_decomposition(mesh, seed=0)
    assert len(first) == len(second)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(np.sort(a.vertices, axis=0), np.sort(b.vertices, axis=0))
