"""The station scenario's object: where it may stand, and the mesh scale."""

import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.station import Scenario
from drake_grasp.station.scenario import REACH_RADIUS, apply_overrides


def _validate(**object_fields):
    return apply_overrides(Scenario(), {f"object.{k}": v for k, v in object_fields.items()}).validate()


@pytest.mark.parametrize("position, match", [
    ([5.0, 0.0, 0.0], r"is 5.00 m from the arm base; place it 0.35-0.85 m away"),
    ([0.1, 0.1, 0.0], r"is 0.14 m from the arm base"),
    ([0.0, -0.9, 0.0], r"is 0.90 m from the arm base"),
    ([0.62, 0.0, 0.5], r"object.position z = 0.5 m: the object must stand on the table"),
    ([0.62, 0.0, -0.01], r"must stand on the table"),
])
def test_object_off_the_table_or_out_of_reach_is_refused(position, match):
    with pytest.raises(InvalidInputError, match=match):
        _validate(position=position)


@pytest.mark.parametrize("position", [[0.35, 0.0, 0.0], [0.6, 0.59, 0.0], [0.0, 0.85, 0.0005]])
def test_positions_within_reach_on_the_table_are_accepted(position):
    assert _validate(position=position).object.position == position


def test_the_station_and_the_reach_scenes_share_the_reach_rule():
    from drake_grasp.reach.scene import REACH_RADIUS as SCENE_RADIUS

    assert REACH_RADIUS == SCENE_RADIUS == (0.35, 0.85)


def test_scale_is_a_mesh_option():
    with pytest.raises(InvalidInputError, match="object.scale applies to a user mesh"):
        _validate(scale=0.001)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidInputError, match="object.scale must be > 0"):
            _validate(mesh="part.obj", mass=0.1, scale=bad)
    assert _validate(mesh="part.obj", mass=0.1, scale=0.001).object.scale == 0.001


def test_scale_key_in_a_scenario_file_loads_a_millimetre_mesh(tmp_path):
    import trimesh

    from drake_grasp.station.station import object_for

    mesh = trimesh.creation.box([60.0, 40.0, 120.0])
    mesh.export(tmp_path / "mm.obj")
    (tmp_path / "s.yaml").write_text(f"object: {{mesh: {tmp_path / 'mm.obj'}, mass: 0.2, scale: 0.001}}\n")
    from drake_grasp.station import load_scenario

    obj = object_for(load_scenario(tmp_path / "s.yaml"))
    assert obj.extents == pytest.approx([0.06, 0.04, 0.12], rel=1e-6)
