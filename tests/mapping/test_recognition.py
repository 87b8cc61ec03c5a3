"""Grasp recognition: cohesive index, virtual fingers, classification, a noise-free demo."""

import numpy as np
import pytest

from drake_grasp.errors import UnknownNameError
from drake_grasp.mapping.generate_demos import make_demo
from drake_grasp.mapping.grasp_recipes import RECIPES
from drake_grasp.mapping.demo_io import validate_demo
from drake_grasp.mapping.recognition import Contact, classify, recognise
from drake_grasp.mapping.segmentation import motion_profiles, segment_task
from drake_grasp.mapping.surface import ObjectSurface
from drake_grasp.mapping.taxonomy import GRASP_CLASSES, is_volar, taxonomy_path
from drake_grasp.mapping.virtual_fingers import cohesive_index, group_virtual_fingers

X, Y, Z = np.eye(3)


def test_cohesive_index_hand_computed():
    assert cohesive_index([X, X, X]) == pytest.approx(1.0)
    assert cohesive_index([X, Y]) == pytest.approx(np.sqrt(2) / 2)  # cos(45°)
    assert cohesive_index([X, -X]) == pytest.approx(0.0)
    assert cohesive_index([X, Y, -X]) == pytest.approx(1 / 3)
    a = np.deg2rad(60)
    assert cohesive_index([X, [np.cos(a), np.sin(a), 0]]) == pytest.approx(np.cos(a / 2))
    assert cohesive_index([2 * X]) == 1.0  # normals are normalised first


def test_virtual_fingers_group_neighbours_acting_alike():
    tilt = np.array([np.cos(0.2), np.sin(0.2), 0])
    normals = {"thumb": -X, "index": X, "middle": X, "ring": tilt, "little": Y}
    vfs = group_virtual_fingers(normals, palm_normal=Z)
    assert [v.name for v in vfs] == ["palm", "VF1", "VF2", "VF3"]
    assert vfs[1].fingers == ("thumb",)
    assert vfs[2].fingers == ("index", "middle", "ring")  # within 0.2 rad: one VF
    assert vfs[2].cohesive_index == pytest.approx(cohesive_index([X, X, tilt]))
    assert vfs[3].fingers == ("little",)  # 90° off: its own VF


def _contacts(spec):
    return [Contact(f, s, np.zeros(3), np.asarray(n, float), 0.0) for f, s, n in spec]


@pytest.mark.parametrize("spec, abduction, expected", [
    ([("palm", -1, -X), ("index", 2, X), ("middle", 2, X), ("thumb", 2, Y)], 50.0, "cylindrical_power"),
    ([("palm", -1, -X), ("index", 2, X), ("middle", 2, X)], 5.0, "cylindrical_power_adducted"),
    ([("palm", -1, -X), ("index", 2, X), ("middle", 2, Y), ("thumb", 2, Y)], 50.0, "spherical_power"),
    ([("thumb", 2, -X), ("index", 2, X)], 50.0, "pinch"),
    ([("thumb", 2, -X), ("index", 2, X), ("middle", 2, Y)], 50.0, "tripod"),
    ([("thumb", 2, -X), ("index", 2, X), ("middle", 2, Y), ("ring", 2, -Y)], 50.0, "disc"),
    ([("thumb", 2, -X), ("index", 2, X), ("middle", 2, X), ("ring", 2, X)], 50.0, "prismatic"),
    ([("thumb", 2, -X), ("index", 1, X)], 30.0, "lateral_pinch"),
    ([("index", 1, X), ("middle", 1, X)], 0.0, "hook"),
    ([("thumb", 2, -X), ("index", 1, X), ("middle", 2, X)], 30.0, "composite"),
])
def test_classification_rules(spec, abduction, expected):
    assert classify(_contacts(spec), abduction)[0] == expected


def test_taxonomy():
    assert len(GRASP_CLASSES) == 10
    assert taxonomy_path("tripod") == ("nonvolar", "fingertip", "tripod")
    assert is_volar("spherical_power") and not is_volar("hook")
    with pytest.raises(UnknownNameError, match="valid: "):
        taxonomy_path("fist")


@pytest.mark.parametrize("grasp_class", ["tripod", pytest.param("cylindrical_power", marks=pytest.mark.slow),
                                         pytest.param("hook", marks=pytest.mark.slow)])
def test_noise_free_demo_is_recognised(grasp_class):
    recipe = next(r for r in RECIPES if r.grasp_class == grasp_class)
    demo = validate_demo(make_demo(recipe, seed=0, noise=0.0))
    seg = segment_task(motion_profiles(demo.t, demo.keypoints))
    g = recognise(demo, seg, ObjectSurface(demo.object.load()))
    assert g.grasp_class == grasp_class
    touching = {c.finger for c in g.contacts}
    assert touching == set(demo.labels["touching"])
    assert g.to_json()["taxonomy"][-1] == grasp_class
