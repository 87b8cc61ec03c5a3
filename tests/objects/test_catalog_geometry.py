"""The built-in objects' geometry is pinned: volume, area, triangle count and surface points.

The planner surface of a built-in object (and of a reach prototype) is a boolean union made
by manifold3d, and its triangulation moves with the engine's version (manifold3d 4.0 gives
the jug 2,552 triangles instead of 2,912, the milk 28 instead of 32). Surface sampling — the
fingertip space, the recognition views — draws from those triangles, so every measured
table moves with them. These numbers were taken with the versions in ``constraints.txt``;
a changed engine fails here, loudly, before it changes a result silently. After a
deliberate upgrade (``make upgrade``), rerun the measured tables and update the numbers.
"""

import numpy as np
import pytest
import trimesh

from drake_grasp.objects.catalog import get_object, object_names
from drake_grasp.reach.prototypes import CLASSES, prototype_mesh

# name: (volume m^3, area m^2, triangles, distances (m) from PROBES to the surface)
CATALOG = {
    "bottle1": (5.451901531e-04, 4.071256475e-02, 956, [0.041, 0.0132, 0.0132, 0.022340834, 0.001337255]),
    "bottle2": (4.263153146e-04, 3.593462563e-02, 764, [0.038, 0.014, 0.0096, 0.016459223, 0.002691838]),
    "box": (4.320000000e-04, 3.600000000e-02, 12, [0.024, 0.012, 0.012, 0.006, 0.006]),
    "cylinder": (4.098841567e-04, 3.170282538e-02, 252, [0.024, 0.0132, 0.0132, 0.004335238, 0.003451205]),
    "jug": (1.359885545e-03, 7.787551048e-02, 2912, [0.040000001, 0.031075832, 0.025043219, 0.047585337, 0.005578884]),
    "milk": (1.007539994e-03, 6.829175709e-02, 32, [0.046000001, 0.014, 0.014, 0.008351828, 0.007]),
    "rivella": (5.329301096e-04, 4.158540376e-02, 1436, [0.043200001, 0.012955308, 0.012800001, 0.019768723, 0.000709343]),
    "sphere": (2.657754123e-04, 2.001038837e-02, 1280, [0.016, 0.016, 0.018245644, 0.015606761, 0.00070132]),
    "spray": (7.401255267e-04, 6.044448748e-02, 1098, [0.052399999, 0.037599999, 0.01185139, 0.012581092, 0.006586376]),
}
# Probe points as fractions of the bounding box (some outside it, some inside the solid).
PROBES = np.array([[0.5, 0.5, 1.2], [1.2, 0.5, 0.5], [0.5, -0.2, 0.3], [0.9, 0.9, 0.9], [0.1, 0.3, 0.7]])

# class: (volume, area, triangles) of its prototype drawn with default_rng(0)
PROTOTYPES = {
    "PYRD": (5.603172616e-04, 4.949636926e-02, 6),
    "LSHP": (3.140420077e-04, 3.775382130e-02, 26),
    "HNDL": (3.377709499e-04, 3.290882135e-02, 896),
    "CYL": (1.503028313e-04, 1.566796294e-02, 192),
    "BOX": (2.521152066e-04, 2.387209121e-02, 16),
}


def test_every_built_in_object_is_pinned():
    assert sorted(CATALOG) == object_names()
    assert sorted(PROTOTYPES) == sorted(CLASSES)


@pytest.mark.parametrize("name", sorted(CATALOG))
def test_catalogue_object_geometry_is_what_the_tables_were_measured_on(name):
    volume, area, triangles, distances = CATALOG[name]
    mesh = get_object(name).mesh
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(volume, rel=1e-8)
    assert mesh.area == pytest.approx(area, rel=1e-8)
    lo, hi = mesh.bounds
    d = trimesh.proximity.closest_point(mesh, lo + (hi - lo) * PROBES)[1]
    np.testing.assert_allclose(d, distances, atol=2e-9)
    assert len(mesh.faces) == triangles, (
        f"{name} has {len(mesh.faces)} triangles, not {triangles}: the boolean engine (manifold3d) "
        "re-triangulated it; install with constraints.txt, or rerun the measured tables and update these numbers"
    )


@pytest.mark.parametrize("cls", sorted(PROTOTYPES))
def test_reach_prototype_geometry_is_what_the_classifier_was_built_on(cls):
    volume, area, triangles = PROTOTYPES[cls]
    mesh = prototype_mesh(cls, np.random.default_rng(0))
    assert mesh.volume == pytest.approx(volume, rel=1e-8)
    assert mesh.area == pytest.approx(area, rel=1e-8)
    assert len(mesh.faces) == triangles, f"{cls} prototype re-triangulated: {len(mesh.faces)} triangles, not {triangles}"
