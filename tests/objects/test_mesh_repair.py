"""Meshes a user or a scanner produces: overlapping closed parts, holes, a decomposition that
would not end. Each is made usable with a warning, or refused with a MeshError."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import MeshError
from drake_grasp.objects import load_mesh_object
from drake_grasp.objects.decompose import DECOMPOSITION_TIME_LIMIT, DecompositionTimeout, coacd_parts
from drake_grasp.objects.mesh_object import MAX_CAPPED_FRACTION


def _overlapping_boxes() -> trimesh.Trimesh:
    """The issue's mesh: two closed boxes concatenated (not united) into one file."""
    a = trimesh.creation.box([0.06, 0.06, 0.15])
    a.apply_translation([0, 0, 0.075])
    b = trimesh.creation.box([0.1, 0.06, 0.04])
    b.apply_translation([0.03, 0, 0.02])
    return trimesh.util.concatenate([a, b])


def _load(path, mass=0.15, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obj = load_mesh_object(path, mass, **kw)
    return obj, [str(w.message) for w in caught]


def test_overlapping_closed_parts_become_their_union(tmp_path):
    path = tmp_path / "l.obj"
    _overlapping_boxes().export(path)
    obj, messages = _load(path)
    union = 0.06 * 0.06 * 0.15 + 0.05 * 0.06 * 0.04  # the L (b reaches 5 cm past a); concatenated: 0.00078
    assert obj.volume == pytest.approx(union, rel=1e-6)
    assert obj.mesh.is_watertight and 2 <= len(obj.parts) <= 6
    assert any("2 closed parts overlap (120.0 ml shared); using their union" in m for m in messages)


def test_disjoint_closed_parts_are_kept_without_a_warning(tmp_path):
    a = trimesh.creation.box([0.04, 0.04, 0.04])
    b = trimesh.creation.box([0.04, 0.04, 0.04])
    b.apply_translation([0.1, 0, 0])
    path = tmp_path / "two.obj"
    trimesh.util.concatenate([a, b]).export(path)
    obj, messages = _load(path)
    assert obj.volume == pytest.approx(2 * 0.04**3, rel=1e-6)
    assert not any("overlap" in m for m in messages)


def test_a_decomposition_that_does_not_end_is_stopped_at_its_time_limit():
    """CoACD on the concatenated (self-intersecting) boxes runs for minutes; the limit stops it."""
    mesh = _overlapping_boxes()
    mesh.merge_vertices()
    start = time.monotonic()
    with pytest.raises(DecompositionTimeout, match="did not finish within 2 s.*self-intersecting"):
        coacd_parts(mesh, 0.02, 0, time_limit=2.0)
    assert time.monotonic() - start < 2.0 + 3.0  # the child is killed, not waited for
    assert DECOMPOSITION_TIME_LIMIT == 60.0  # docs/cli.md documents this limit


def test_a_timeout_is_a_mesh_error_with_exit_code_2():
    assert issubclass(DecompositionTimeout, MeshError)


def _holed_sphere(radius=0.05, holes=6, hole_radius=0.012, seed=0) -> trimesh.Trimesh:
    """An icosphere with round patches cut out, as a scanner leaves them."""
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    sphere.apply_translation([0, 0, radius])
    rng = np.random.default_rng(seed)
    centres = sphere.vertices[rng.choice(len(sphere.vertices), holes, replace=False)]
    keep = np.ones(len(sphere.faces), bool)
    for c in centres:
        keep &= np.linalg.norm(sphere.triangles_center - c, axis=1) > hole_radius
    return trimesh.Trimesh(sphere.vertices, sphere.faces[keep])


def test_a_scan_with_holes_is_capped_with_a_warning(tmp_path):
    holed = _holed_sphere()
    open_edges = len(trimesh.grouping.group_rows(holed.edges_sorted, require_count=1))
    assert open_edges > 100  # beyond trimesh's fill_holes (triangles and quads only)
    path = tmp_path / "scan.obj"
    holed.export(path)
    obj, messages = _load(path)
    full = trimesh.creation.icosphere(subdivisions=4, radius=0.05).volume
    assert obj.mesh.is_watertight
    assert obj.volume == pytest.approx(full, rel=0.01)  # flat caps over 12 mm patches lose < 1 %
    assert obj.extents == pytest.approx([0.1, 0.1, 0.1], abs=2e-3)
    (message,) = [m for m in messages if "capped" in m]
    assert f"({open_edges} boundary edges)" in message and "% of the surface" in message


def test_an_open_surface_is_still_refused(tmp_path):
    bowl = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    bowl = trimesh.Trimesh(bowl.vertices, bowl.faces[bowl.triangles_center[:, 2] > 0])  # a hemisphere shell
    path = tmp_path / "bowl.obj"
    bowl.export(path)
    with pytest.raises(MeshError, match=r"the caps would be 3\d % of the surface \(an open surface"):
        load_mesh_object(path, 0.1)
    assert MAX_CAPPED_FRACTION == 0.3


def test_a_file_is_decomposed_once_per_process(tmp_path):
    path = tmp_path / "l.obj"
    _overlapping_boxes().export(path)
    first, _ = _load(path, 0.15)
    second, messages = _load(path, 0.3)
    assert second.parts is first.parts and second.mass == 0.3
    assert not messages  # the warnings came with the first load
    path.write_text(path.read_text() + "\n")  # a new version of the file is loaded again
    third, _ = _load(path, 0.15)
    assert third.parts is not first.parts
