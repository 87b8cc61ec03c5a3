"""Tactile electrode layout, the force-spreading kernel, the hydroelastic pressure source,
and fault handling."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.adaptation.tactile import (
    TactileNoise,
    TactileSensor,
    electrode_cells,
    electrode_directions,
    electrode_readings,
    pressure_readings,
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


def test_pressure_readings_integrate_over_the_electrode_cells():
    e = electrode_directions()
    # Two samples near electrode 0, one at electrode 9, one on the back of the sphere.
    dirs = np.array([e[0] + 0.05 * e[1], 2.0 * e[0], e[9], -e[0]])
    p = np.array([1e4, 3e4, 2e4, 5e3])  # Pa
    a = np.array([1e-6, 2e-6, 1e-6, 4e-6])  # m²
    s = pressure_readings(dirs, p, a)
    assert s[0] == pytest.approx(1e4 * 1e-6 + 3e4 * 2e-6)
    assert s[9] == pytest.approx(2e-2)
    assert s.sum() == pytest.approx(np.sum(p * a))  # every direction lies in some cell
    assert electrode_cells(-e[0])[0] != 0
    with pytest.raises(InvalidInputError, match="one pressure and area"):
        pressure_readings(dirs, p[:2], a)


@pytest.fixture(scope="module")
def pressed_thumb():
    """A hydroelastic and a point-contact station, each with the box's top face pressed
    2 mm into the thumb's fingertip right over electrode 0; one 1 ms step, so the
    plant's (sampled) contact results describe the pressed pose. Returns, per contact
    model, (plant, allegro instance, contact results, body poses before the step)."""
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.systems.analysis import Simulator

    from drake_grasp.station import Scenario, make_station
    from drake_grasp.station.scenario import apply_overrides

    out = {}
    for model in ("hydroelastic", "point"):
        station = make_station(scenario=apply_overrides(Scenario(), {"plant.contact_model": model,
                                                                     "object.name": "box"}))
        d, plant = station.diagram, station.plant
        ctx = d.CreateDefaultContext()
        pc = station.plant_context(ctx)
        X_WL = plant.GetBodyByName("link_15", station.robot.allegro).EvalPoseInWorld(pc)
        p_WT = plant.GetFrameByName("thumb_tip", station.robot.allegro).CalcPoseInWorld(pc).translation()
        e0 = X_WL.rotation().multiply(electrode_directions()[0])
        R = RotationMatrix.MakeFromOneVector(-e0, 2)  # the box's +z (its top face normal) into the tip
        top = p_WT + e0 * (0.012 - 0.002)
        plant.SetFreeBodyPose(pc, station.object_body, RigidTransform(R, top - R.multiply([0, 0, 0.12])))
        for name, q in (("iiwa_state_desired", plant.GetPositions(pc, station.robot.iiwa)),
                        ("hand_state_desired", plant.GetPositions(pc, station.robot.allegro))):
            d.GetInputPort(name).FixValue(ctx, np.r_[q, 0 * q])
        d.GetInputPort("hand_torque_ff").FixValue(ctx, np.zeros(16))
        poses = list(d.GetOutputPort("body_poses").Eval(ctx))
        Simulator(d, ctx).AdvanceTo(plant.time_step())
        out[model] = (plant, station.robot.allegro, d.GetOutputPort("contact_results").Eval(ctx), poses)
    return out


def _sensor_output(sensor, results, poses):
    ctx = sensor.CreateDefaultContext()
    sensor.GetInputPort("contact_results").FixValue(ctx, results)
    sensor.GetInputPort("body_poses").FixValue(ctx, poses)
    sensor.ExecuteForcedEvents(ctx)
    return (sensor.GetOutputPort("tactile").Eval(ctx).copy(), sensor.GetOutputPort("fingertip_forces").Eval(ctx).copy())


def test_hydroelastic_source_integrates_the_pressure_field(pressed_thumb):
    plant, allegro, results, poses = pressed_thumb["hydroelastic"]
    assert results.num_hydroelastic_contacts() == 1 and results.num_point_pair_contacts() == 0
    sensor = TactileSensor(plant, allegro)  # auto: the plant is hydroelastic
    assert sensor.source == "hydroelastic"
    tactile, forces = _sensor_output(sensor, results, poses)
    surface = results.hydroelastic_contact_info(0).contact_surface()
    mesh, field = surface.poly_mesh_W(), surface.poly_e_MN()
    # The integral of a face-wise linear field = Σ area · value at the area centroid.
    integral = sum(mesh.area(f) * field.EvaluateCartesian(f, mesh.element_centroid(f))
                   for f in range(surface.num_faces()))
    assert integral > 0.5  # N: a real press, not numerical dust
    assert tactile[:19].sum() == pytest.approx(integral, rel=1e-9)
    assert forces[0] == pytest.approx(integral, rel=1e-9) and forces[1] == forces[2] == 0.0
    assert np.all(tactile[19:] == 0.0)
    thumb = tactile[:19]
    assert np.argmax(thumb) == 0  # the press is centred on electrode 0
    assert thumb[1:7].min() > thumb[7:].max()  # the inner ring reads more than the outer ring
    # Point pairs only (the point source) see nothing of a hydroelastic contact.
    point, _ = _sensor_output(TactileSensor(plant, allegro, source="point"), results, poses)
    assert np.all(point == 0.0)


def test_point_contact_stays_the_default_source(pressed_thumb):
    plant, allegro, results, poses = pressed_thumb["point"]
    sensor = TactileSensor(plant, allegro)
    assert sensor.source == "point"
    tactile, forces = _sensor_output(sensor, results, poses)
    assert results.num_point_pair_contacts() == 1
    assert forces[0] > 0.5 and tactile[:19].sum() == pytest.approx(forces[0], rel=1e-9)
    # The first step's impulse is far from static and has a large shear, which tilts the
    # kernel (shear_gain); without the tilt the reading peaks where the box presses.
    untilted, _ = _sensor_output(TactileSensor(plant, allegro, shear_gain=0.0), results, poses)
    assert np.argmax(untilted[:19]) == 0
    with pytest.raises(InvalidInputError, match="tactile source"):
        TactileSensor(plant, allegro, source="capacitive")
