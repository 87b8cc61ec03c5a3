import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.reach import (
    CLASSES,
    OBJECT_CLASSES,
    EvidentialClassifier,
    default_classifier,
    disambiguate,
    evaluate_accuracy,
    observe,
    prototype_mesh,
    random_viewpoint,
)


@pytest.fixture(scope="module")
def clf():
    return default_classifier()


def _view(cls, seed, distance=0.5):
    rng = np.random.default_rng(seed)
    return observe(prototype_mesh(cls, rng), random_viewpoint(rng), distance, rng)


def test_observe_is_deterministic_and_noise_grows_with_distance():
    a, b = _view("BOX", 3), _view("BOX", 3)
    assert np.array_equal(a.points, b.points)
    near, far = _view("CYL", 4, 0.3), _view("CYL", 4, 3.0)
    assert len(far.points) < len(near.points)


def test_classifier_is_deterministic(clf):
    other = EvidentialClassifier.build(0)
    obs = _view("LSHP", 7)
    assert clf.classify(obs).masses == other.classify(obs).masses


def test_masses_sum_to_one_and_mass_on_frame(clf):
    b = clf.classify(_view("PYRD", 8))
    assert sum(b.masses.values()) == pytest.approx(1.0)
    assert b.mass(CLASSES) > 0


def test_ambiguous_view_gives_composite_element(clf):
    # Far, noisy views of L-shapes often look like boxes or pyramids: some neighbours of
    # different classes are then equally close and their mass goes to the union.
    found = []
    for seed in range(40):
        b = clf.classify(_view("LSHP", seed, 1.5))
        found += b.composite_elements()
    assert found
    assert all(1 < len(q) < len(CLASSES) for q in found)


def test_online_update_sharpens_belief(clf):
    rng = np.random.default_rng(11)
    mesh = prototype_mesh("CYL", rng)
    b = clf.classify(observe(mesh, random_viewpoint(rng), 0.5, rng))
    for _ in range(3):
        b = clf.update(b, observe(mesh, random_viewpoint(rng), 0.5, rng))
    assert b.mass(CLASSES) < 1e-3
    assert disambiguate(b).label == "CYL"


def test_accuracy_is_good_near_and_drops_with_noise(clf):
    acc = evaluate_accuracy((0.5, 3.0), n_views=12, seed=1, classifier=clf)
    assert acc[0.5] >= 0.9  # measured 0.97
    assert acc[3.0] < acc[0.5] - 0.2


def test_bad_inputs():
    with pytest.raises(UnknownNameError, match="valid: BOX, CYL"):
        prototype_mesh("MUG", np.random.default_rng(0))
    mesh = prototype_mesh("BOX", np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="viewpoint"):
        observe(mesh, [np.nan, 0, 1], 0.5, np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="distance"):
        observe(mesh, [0, 0, 1], -1.0, np.random.default_rng(0))


def test_object_mapping_covers_catalog():
    objects = pytest.importorskip("drake_grasp.objects")
    assert set(OBJECT_CLASSES) == set(objects.object_names())
    assert set(OBJECT_CLASSES.values()) <= set(CLASSES)


def test_catalog_jug_box_and_sphere_are_recognised_at_half_a_metre(clf):
    # 48 views per object: the box is told from the L-shape prototypes in 0.90 of them
    # (43/48; at 12 views one view is 8 points, and the box's rate swings by 0.2-0.3 with
    # the random draws of the prototype views). The prototypes' triangulation is pinned by
    # tests/objects/test_catalog_geometry.py.
    from drake_grasp.reach import evaluate_catalog

    acc = evaluate_catalog(0.5, n_views=48, seed=2, classifier=clf, names=["jug", "box", "sphere", "milk"])
    assert acc["jug"] >= 0.95 and acc["sphere"] >= 0.95 and acc["milk"] >= 0.9
    assert acc["box"] >= 0.85
