"""Tactile electrode layout, the force-spreading kernel, and fault handling."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.adaptation.tactile import (
    TactileNoise,
    electrode_directions,
    electrode_readings,
    sanitize_readings,
)
from drake_grasp.errors import InvalidInputError


def test_layout_has_19_distinct_unit_directions_on_the_pad():
    e = electrode_directions()
    assert e.shape == (19, 3)
    np.testing.assert_allclose(np.linalg.norm(e, axis=1), 1.0, atol=1e-12)
    gaps = np.linalg.norm(e[:, None] - e[None], axis=2) + 10 * np.eye(19)
    assert gaps.min() > 0.2  # no two electrodes closer than ~12 degrees
    assert np.all(e[:, 0] > 0.0)  # every electrode faces the pad side (+x of the distal link)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 10.0), st.floats(-1, 1), st.floats(-1, 1), st.floats(0.1, 1))
def test_readings_sum_to_the_normal_force(fn, a, b, c):
    s = electrode_readings([[c, a, b]], [fn], [[0.3 * b, 0.2, -0.1 * a]])
    assert s.sum() == pytest.approx(fn, rel=1e-9, abs=1e-12)
    assert np.all(s >= 0)


def test_contact_on_an_electrode_peaks_there_and_shear_moves_the_peak():
    e = electrode_directions()
    for k in (0, 3, 11):
        assert np.argmax(electrode_readings([e[k]], [2.0])) == k
    still = electrode_readings([e[0]], [2.0])
    shear_dir = e[1] - e[0]
    sheared = electrode_readings([e[0]], [2.0], [shear_dir * 2.0])
    assert sheared[1] > still[1] and sheared[0] < still[0]


def test_two_contacts_add():
    e = electrode_directions()
    both = electrode_readings([e[0], e[7]], [1.0, 2.0])
    np.testing.assert_allclose(both, electrode_readings([e[0]], [1.0]) + electrode_readings([e[7]], [2.0]))


def test_nan_and_dropout_become_zero_with_a_validity_flag():
    raw = np.ones(57)
    raw[:15] = np.nan  # thumb: 15 of 19 lost -> invalid
    raw[20] = np.inf  # index: one lost -> still valid
    readings, valid = sanitize_readings(raw)
    assert np.all(np.isfinite(readings))
    assert readings[:15].sum() == 0 and readings[20] == 0
    np.testing.assert_array_equal(valid, [0.0, 1.0, 1.0])


def test_noise_settings_are_checked():
    with pytest.raises(InvalidInputError, match="dropout"):
        TactileNoise(dropout=1.5).validate()
    with pytest.raises(InvalidInputError, match="noise"):
        TactileNoise(noise=-1.0).validate()
