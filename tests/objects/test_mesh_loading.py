"""User meshes: loading, repair, re-centring, validation errors."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import InvalidInputError, MeshError
from drake_grasp.objects import (
    collision_protrusion,
    collision_surface_error,
    inside_convex_parts,
    load_mesh_object,
)


def _box(size, offset=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation(offset)
    return mesh


def _l_shape() -> trimesh.Trimesh:
    """Two 30 mm-thick arms of 100 mm meeting at a corner; the notch is at x, y > 30 mm."""
    a = _box((0.1, 0.03, 0.03), (0.05, 0.015, 0.015))
    b = _box((0.03, 0.1, 0.03), (0.015, 0.05, 0.015))
    return trimesh.boolean.union([a, b], engine="manifold")


def test_box_obj_loads_with_mass_name_and_recentred_frame(tmp_path):
    path = tmp_path / "crate.obj"
    _box((0.05, 0.04, 0.1), (0.3, -0.2, 0.5)).export(path)
    obj = load_mesh_object(path, 0.2)
    assert obj.name == "crate"
    assert obj.mass == 0.2
    assert obj.volume == pytest.approx(0.05 * 0.04 * 0.1)
    np.testing.assert_allclose(obj.mesh.bounds, [[-0.025, -0.02, 0.0], [0.025, 0.02, 0.1]], atol=1e-9)
    np.testing.assert_allclose(obj.com, [0, 0, 0.05], atol=1e-9)
    assert len(obj.parts) == 1
    assert load_mesh_object(path, 0.2, name="my_box").name == "my_box"


def test_scale_converts_millimetre_files(tmp_path):
    path = tmp_path / "box_mm.stl"
    _box((50.0, 40.0, 100.0)).export(path)
    obj = load_mesh_object(path, 0.1, scale=0.001)
    np.testing.assert_allclose(obj.extents, [0.05, 0.04, 0.1], rtol=1e-6)


def test_box_with_a_missing_face_is_repaired(tmp_path):
    mesh = _box((0.05, 0.04, 0.1))
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)
    assert not mesh.is_watertight
    path = tmp_path / "open.ply"
    mesh.export(path)
    obj = load_mesh_object(path, 0.1)
    assert obj.mesh.is_watertight
    assert obj.volume == pytest.approx(0.05 * 0.04 * 0.1, rel=1e-5)


def test_inverted_box_is_fixed_to_positive_volume(tmp_path):
    mesh = _box((0.05, 0.05, 0.05))
    mesh.invert()
    path = tmp_path / "inverted.obj"
    mesh.export(path)
    assert load_mesh_object(path, 0.1).volume == pytest.approx(0.05**3)


def test_l_shape_gets_several_convex_parts_within_2mm(tmp_path):
    path = tmp_path / "ell.obj"
    mesh = _l_shape()
    mesh.export(path)
    obj = load_mesh_object(path, 0.1)
    assert len(obj.parts) >= 2
    assert all(p.is_convex for p in obj.parts)
    assert collision_surface_error(obj).max < 2e-3
    assert collision_protrusion(obj) < 2e-3
    shift = obj.mesh.bounds[0] - mesh.bounds[0]
    notch = np.array([[0.065, 0.065, 0.015]]) + shift
    arm = np.array([[0.08, 0.015, 0.015]]) + shift
    assert not inside_convex_parts(obj.parts, notch)[0]
    assert inside_convex_parts(obj.parts, arm)[0]


@settings(max_examples=20, deadline=None)
@given(size=st.tuples(*[st.floats(0.01, 0.3)] * 3))
def test_loaded_box_volume_is_the_product_of_its_sides(size):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "b.obj"
        _box(size, (0.1, 0.2, -0.3)).export(path)
        obj = load_mesh_object(path, 0.5)
    # OBJ text keeps about 8 significant digits, so a few 1e-7 of each side are lost.
    assert obj.volume == pytest.approx(np.prod(size), rel=1e-5)
    np.testing.assert_allclose(obj.extents, size, rtol=1e-5)
    np.testing.assert_allclose(obj.com, [0, 0, size[2] / 2], atol=1e-7)
    assert len(obj.parts) == 1


def _expect_mesh_error(path, *fragments, **kwargs):
    with pytest.raises(MeshError) as info:
        load_mesh_object(path, 0.1, **kwargs)
    for fragment in fragments:
        assert fragment in str(info.value)
    return str(info.value)


def test_missing_and_unsupported_files(tmp_path):
    _expect_mesh_error(tmp_path / "none.obj", "no such mesh file")
    (tmp_path / "mesh.txt").write_text("v 0 0 0\n")
    _expect_mesh_error(tmp_path / "mesh.txt", "unsupported mesh format", ".obj", ".stl", ".ply")


def test_garbage_files_are_rejected(tmp_path):
    (tmp_path / "garbage.obj").write_text("hello world\nthis is no mesh 1 2 3\nf 1 2 3\n")
    _expect_mesh_error(tmp_path / "garbage.obj", "garbage.obj")
    (tmp_path / "garbage.stl").write_bytes(b"\x00\xff" * 100)
    _expect_mesh_error(tmp_path / "garbage.stl", "garbage.stl")  # "cannot read" or "holds no triangles"
    (tmp_path / "empty.ply").write_bytes(b"")
    _expect_mesh_error(tmp_path / "empty.ply", "empty.ply")


def test_single_triangle_is_not_a_solid(tmp_path):
    path = tmp_path / "tri.obj"
    trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], [[0, 1, 2]]).export(path)
    message = _expect_mesh_error(path)
    assert "watertight" in message or "volume" in message


def test_nan_vertices_are_rejected(tmp_path):
    path = tmp_path / "nan.obj"
    path.write_text("v 0 0 0\nv 0.05 0 0\nv 0 nan 0\nv 0 0 0.05\nf 1 2 3\nf 1 2 4\nf 2 3 4\nf 1 3 4\n")
    _expect_mesh_error(path, "NaN")


def test_tiny_and_huge_meshes_name_the_extent_and_suggest_a_scale(tmp_path):
    _box((1e-4, 1e-4, 1e-4)).export(tmp_path / "tiny.obj")
    _expect_mesh_error(tmp_path / "tiny.obj", "0.0001 m", "[0.005, 1] m", "scale=1000")
    _box((50.0, 20.0, 10.0)).export(tmp_path / "huge.obj")
    _expect_mesh_error(tmp_path / "huge.obj", "50 m", "[0.005, 1] m", "scale=0.001")


@pytest.mark.parametrize("mass", [0.0, -0.1, float("nan"), float("inf"), None, "1kg"])
def test_bad_mass_is_rejected(tmp_path, mass):
    path = tmp_path / "b.obj"
    _box((0.05, 0.05, 0.05)).export(path)
    with pytest.raises(InvalidInputError, match="mass"):
        load_mesh_object(path, mass)


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan")])
def test_bad_scale_is_rejected(tmp_path, scale):
    path = tmp_path / "b.obj"
    _box((0.05, 0.05, 0.05)).export(path)
    with pytest.raises(InvalidInputError, match="scale"):
        load_mesh_object(path, 0.1, scale=scale)
