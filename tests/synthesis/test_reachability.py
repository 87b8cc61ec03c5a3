"""Reachability table (HFTS Eqs. 10–12): encoding invariance, round trip, adaptability priority."""

from pathlib import Path

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.models.allegro import TIP_RADIUS
from drake_grasp.synthesis.reachability import (
    ReachabilityTable,
    build_reachability_table,
    encode_contacts,
    encode_tips,
)


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_encoding_is_invariant_to_rigid_motion():
    rng = np.random.default_rng(0)
    for _ in range(20):
        c = rng.normal(0, 0.05, (3, 3))
        d = rng.normal(size=(3, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        R, t = _random_rotation(rng), rng.normal(size=3)
        np.testing.assert_allclose(encode_tips(c @ R.T + t, d @ R.T), encode_tips(c, d), atol=1e-12)


def test_encoding_tells_a_mirror_image_apart():
    rng = np.random.default_rng(1)
    c = rng.normal(0, 0.05, (3, 3))
    d = rng.normal(size=(3, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    mirror = np.diag([1.0, 1.0, -1.0])
    assert np.linalg.norm(encode_tips(c @ mirror, d @ mirror) - encode_tips(c, d)) > 1e-3


def test_table_filters_and_sizes(small_table):
    t = small_table
    assert 0 < len(t) < t.num_samples
    assert t.adaptability.min() >= t.min_adaptability
    assert t.q.shape == (len(t), 12) and t.centres.shape == (len(t), 3, 3)
    facing = np.einsum("nfi,nfi->nf", t.pads, t.centres.mean(1, keepdims=True) - t.centres)
    assert np.all(facing > 0)


def test_round_trip_own_contacts_give_zero_residual(small_table):
    t = small_table
    rng = np.random.default_rng(2)
    for i in rng.choice(len(t), 25, replace=False):
        R, shift = _random_rotation(rng), rng.normal(size=3)
        points = (t.centres[i] + TIP_RADIUS * t.pads[i]) @ R.T + shift  # where the pads touch
        normals = -t.pads[i] @ R.T  # outward object normals
        j, res = t.lookup(points, normals)
        assert res < 1e-3  # m; an exact match or a near-equal, more adaptable one
        if j != i:
            assert t.adaptability[j] >= t.adaptability[i]


def test_batched_lookup_matches_single(small_table):
    t = small_table
    pts = t.centres[:5] + TIP_RADIUS * t.pads[:5]
    idx, res = t.lookup(pts, -t.pads[:5])
    for k in range(5):
        assert (idx[k], res[k]) == pytest.approx(t.lookup(pts[k], -t.pads[k]))


def test_same_seed_same_table():
    a = build_reachability_table(3000, seed=5)
    b = build_reachability_table(3000, seed=5)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.codes, b.codes)


def test_save_and_load(tmp_path, small_table):
    path = small_table.save(tmp_path / "t.npz")
    loaded = ReachabilityTable.load(path)
    np.testing.assert_array_equal(loaded.q, small_table.q)
    np.testing.assert_array_equal(loaded.clear, small_table.clear)
    code = encode_contacts(small_table.centres[7] + TIP_RADIUS * small_table.pads[7], -small_table.pads[7])
    assert loaded.lookup_codes(code) == small_table.lookup_codes(code)


def test_bad_parameters():
    with pytest.raises(InvalidInputError, match="num_samples"):
        build_reachability_table(0)
    with pytest.raises(InvalidInputError, match="min_adaptability"):
        build_reachability_table(10, min_adaptability=-1.0)


def test_cache_key_follows_the_hand_description(tmp_path, monkeypatch):
    from drake_grasp.models import allegro
    from drake_grasp.synthesis import reachability

    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(tmp_path))
    assert allegro.__file__ in reachability.HAND_SOURCES
    before = reachability.table_path(1000, 0, 0.008, 0.005)
    assert reachability.table_path(1000, 0, 0.008, 0.005) == before  # deterministic
    assert reachability.table_path(1000, 1, 0.008, 0.005) != before  # the seed is in the key
    changed = tmp_path / "allegro.py"
    changed.write_text(Path(allegro.__file__).read_text().replace("TIP_RADIUS = 0.012", "TIP_RADIUS = 0.013"))
    sources = tuple(str(changed) if s == allegro.__file__ else s for s in reachability.HAND_SOURCES)
    monkeypatch.setattr(reachability, "HAND_SOURCES", sources)
    assert reachability.table_path(1000, 0, 0.008, 0.005) != before  # a changed hand number rebuilds
