"""The built-in objects: geometry, masses, collision parts, sampling, assets."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest
import trimesh

from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.models.allegro import TIP_RADIUS as FINGERTIP_RADIUS
from drake_grasp.objects import (
    JUG_HANDLE_HOLE_CENTRE,
    PAPER_OBJECTS,
    GraspObject,
    collision_protrusion,
    collision_surface_error,
    get_object,
    inside_convex_parts,
    object_names,
)

ALL = ["bottle1", "bottle2", "box", "cylinder", "jug", "milk", "rivella", "sphere", "spray"]


def test_names_are_sorted_and_complete():
    assert object_names() == ALL
    assert set(PAPER_OBJECTS) <= set(ALL)
    assert PAPER_OBJECTS == ("bottle1", "bottle2", "jug", "rivella", "milk", "spray")


def test_paper_masses_are_the_hfts_empty_weights():
    grams = {"bottle1": 34, "bottle2": 39, "jug": 112, "rivella": 24, "milk": 34, "spray": 63}  # HFTS Fig. 15
    for name, g in grams.items():
        assert get_object(name).mass == pytest.approx(g / 1000.0)


@pytest.mark.parametrize("name", ALL)
def test_object_is_one_watertight_graspable_solid(name):
    obj = get_object(name)
    assert obj.mesh.is_watertight
    assert obj.mesh.body_count == 1  # no internal double walls left by the union
    assert obj.volume > 0
    assert 0.05 <= obj.mass <= 0.12 or name in PAPER_OBJECTS
    smallest_horizontal = min(obj.extents[:2])
    assert 0.03 <= smallest_horizontal <= 0.11
    assert 0.05 <= obj.extents[2] <= 0.30
    assert max(obj.extents) <= 0.30


@pytest.mark.parametrize("name", ALL)
def test_origin_is_centre_of_bottom_face(name):
    obj = get_object(name)
    assert obj.mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
    bottom = obj.mesh.vertices[np.abs(obj.mesh.vertices[:, 2]) < 1e-9]
    if name == "sphere":
        assert len(bottom) == 0 or np.allclose(bottom[:, :2], 0.0, atol=1e-6)
    else:
        np.testing.assert_allclose((bottom.min(axis=0) + bottom.max(axis=0))[:2] / 2, 0.0, atol=1e-4)


@pytest.mark.parametrize("name", ALL)
def test_collision_parts_are_convex_and_match_the_surface(name):
    obj = get_object(name)
    assert all(part.is_convex for part in obj.parts)
    max_err, rms = collision_surface_error(obj)
    assert max_err < 2e-3
    assert rms <= max_err
    assert collision_protrusion(obj) < 2e-3


def test_collision_error_detects_a_wrong_part():
    """A part 5 mm smaller than a 60 mm cube is 5..8.7 mm (face..corner) from its surface."""
    box = get_object("box")
    inner = trimesh.creation.box(extents=(0.05, 0.05, 0.11))
    inner.apply_translation([0, 0, 0.06])
    bad = GraspObject(name="bad", mass=0.1, mesh=box.mesh, parts=(inner,))
    max_err, rms = collision_surface_error(bad, n=5000)
    assert 0.005 - 1e-9 <= rms <= max_err <= np.sqrt(3) * 0.005 + 1e-9


def test_jug_handle_has_a_hole_a_fingertip_can_hook():
    jug = get_object("jug")
    centre = JUG_HANDLE_HOLE_CENTRE[None, :]
    assert not jug.mesh.contains(centre)[0]
    assert not inside_convex_parts(jug.parts, centre)[0]
    assert jug.mesh.convex_hull.contains(centre)[0]
    _, gap, _ = trimesh.proximity.closest_point(jug.mesh, centre)
    assert gap[0] > FINGERTIP_RADIUS


def test_get_object_is_cached_and_rejects_unknown_names():
    assert get_object("jug") is get_object("jug")
    with pytest.raises(UnknownNameError) as info:
        get_object("teapot")
    message = str(info.value)
    assert "teapot" in message
    assert all(name in message for name in ALL)
    assert isinstance(info.value, InvalidInputError)
    assert isinstance(info.value, KeyError)


@pytest.mark.parametrize("name", ["jug", "spray", "bottle2", "cylinder"])
def test_sample_surface_is_deterministic_with_outward_unit_normals(name):
    obj = get_object(name)
    p1, n1 = obj.sample_surface(3000, seed=7)
    p2, n2 = obj.sample_surface(3000, seed=7)
    p3, _ = obj.sample_surface(3000, seed=8)
    assert p1.shape == n1.shape == (3000, 3)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(n1, n2)
    assert not np.array_equal(p1, p3)
    np.testing.assert_allclose(np.linalg.norm(n1, axis=1), 1.0, atol=1e-12)
    # Exact inside test on the convex parts. A point within 1 mm of a concave crease (e.g.
    # under a cap's overhang) may step into the neighbouring part, hence the 99 %.
    outside = ~inside_convex_parts(obj.parts, p1 + 1e-3 * n1)
    inside = inside_convex_parts(obj.parts, p1 - 1e-3 * n1)
    assert outside.mean() >= 0.99
    assert inside.mean() >= 0.99
    if name == "cylinder":
        assert outside.all() and inside.all()


def test_sample_surface_accepts_a_generator_and_rejects_bad_counts():
    obj = get_object("box")
    a, _ = obj.sample_surface(10, seed=np.random.default_rng(3))
    b, _ = obj.sample_surface(10, seed=np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    for bad in (0, -5, 2.5, True):
        with pytest.raises(InvalidInputError):
            obj.sample_surface(bad, seed=0)


@pytest.mark.parametrize("name", ALL)
def test_inertia_is_a_valid_rigid_body_inertia(name):
    inertia = get_object(name).inertia
    np.testing.assert_allclose(inertia, inertia.T, atol=1e-15)
    moments = np.linalg.eigvalsh(inertia)
    assert np.all(moments > 0)
    for a, b, c in itertools.permutations(moments):
        assert a + b >= c * (1 - 1e-9)


def test_inertia_matches_analytic_solids():
    box = get_object("box")  # 0.06 x 0.06 x 0.12, 0.1 kg
    m = box.mass
    side = m * (0.06**2 + 0.12**2) / 12
    np.testing.assert_allclose(np.diag(box.inertia), [side, side, m * 2 * 0.06**2 / 12])
    np.testing.assert_allclose(box.com, [0, 0, 0.06], atol=1e-12)
    cyl = get_object("cylinder")  # r 0.033, h 0.12 (64-gon)
    r, h, m = 0.033, 0.12, cyl.mass
    expected = [m * (3 * r**2 + h**2) / 12] * 2 + [m * r**2 / 2]
    np.testing.assert_allclose(np.diag(cyl.inertia), expected, rtol=5e-3)
    sphere = get_object("sphere")
    np.testing.assert_allclose(np.diag(sphere.inertia), [0.4 * sphere.mass * 0.04**2] * 3, rtol=1e-2)


def test_with_mass_scales_inertia_and_keeps_geometry():
    jug = get_object("jug")
    heavy = jug.with_mass(2.5 * jug.mass)
    assert heavy.mass == pytest.approx(0.28)
    np.testing.assert_allclose(heavy.inertia, 2.5 * jug.inertia)
    np.testing.assert_array_equal(heavy.com, jug.com)
    assert heavy.mesh is jug.mesh and heavy.parts == jug.parts
    assert jug.mass == pytest.approx(0.112)  # the cached original is untouched
    for bad in (0.0, -1.0, float("nan"), float("inf"), "heavy"):
        with pytest.raises(InvalidInputError):
            jug.with_mass(bad)


def test_grasp_object_is_immutable():
    jug = get_object("jug")
    with pytest.raises(dataclasses.FrozenInstanceError):
        jug.mass = 1.0
    with pytest.raises(ValueError):
        jug.inertia[0, 0] = 1.0


def test_write_assets_writes_deterministic_objs(tmp_path):
    spray = get_object("spray")
    paths = spray.write_assets(tmp_path / "assets")
    assert paths["visual"].endswith("spray_visual.obj")
    names = [p.rsplit("/", 1)[1] for p in paths["parts"]]
    assert names == [f"spray_part{i:02d}.obj" for i in range(len(spray.parts))]
    visual = trimesh.load(paths["visual"], force="mesh")
    assert visual.is_watertight
    assert visual.volume == pytest.approx(spray.volume, rel=1e-6)
    part = trimesh.load(paths["parts"][3], force="mesh")
    assert part.volume == pytest.approx(spray.parts[3].volume, rel=1e-6)
    first = Path(paths["visual"]).read_text()
    spray.write_assets(tmp_path / "assets")
    assert Path(paths["visual"]).read_text() == first


def test_summary_reports_si_facts():
    summary = get_object("milk").summary()
    assert summary == {
        "name": "milk",
        "mass_kg": pytest.approx(0.034),
        "volume_m3": pytest.approx(get_object("milk").volume),
        "size_m": pytest.approx([0.07, 0.07, 0.23]),
        "num_parts": 3,
        "watertight": True,
    }
