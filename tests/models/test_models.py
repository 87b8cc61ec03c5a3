"""Every model file loads strictly, finalizes, simulates, and has the published kinematics."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_grasp.models import sdf
from drake_grasp.paths import models_dir

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "drake_grasp" / "models"
FILES = ["iiwa14/iiwa14.sdf", "allegro_right/allegro_right.sdf", "table/table.sdf"]


@pytest.mark.parametrize("rel", FILES)
def test_model_loads_strictly_and_simulates(rel):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"), builder)
    parser = Parser(plant)
    parser.SetStrictParsing()  # any parser warning becomes an error
    (instance,) = parser.AddModels(str(MODELS / rel))
    root = plant.GetBodyByName({"iiwa14": "iiwa_link_0", "allegro_right": "allegro_mount", "table": "table_top"}[rel.split("/")[0]])
    plant.WeldFrames(plant.world_frame(), root.body_frame())
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    # Start inside the joint limits.
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    q0 = np.where(np.isfinite(lo), np.clip(0.0, lo, hi), 0.0)
    plant.SetPositions(plant_context, q0)
    for i in range(plant.num_model_instances()):
        from pydrake.multibody.tree import ModelInstanceIndex

        port = plant.get_actuation_input_port(ModelInstanceIndex(i))
        port.FixValue(plant_context, np.zeros(port.size()))
    Simulator(diagram, context).AdvanceTo(0.2)
    x = plant.GetPositionsAndVelocities(plant_context)
    assert np.all(np.isfinite(x))
    # Every body has a physically valid inertia.
    for b in plant.GetBodyIndices(instance):
        M = plant.get_body(b).CalcSpatialInertiaInBodyFrame(plant_context)
        assert M.IsPhysicallyValid(), plant.get_body(b).name()


def test_committed_sdf_matches_generator():
    assert sorted(sdf.FILES) == sorted(FILES)
    for rel, make in sdf.FILES.items():
        assert (MODELS / rel).read_text() == make(), f"{rel} is stale: run python models/generate.py"


def test_generate_script_writes_the_shipped_files(tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "models" / "generate.py"), "--out", str(tmp_path)],
                         capture_output=True, text=True, check=True)
    assert out.stdout.count("wrote") == len(FILES)
    for rel in FILES:
        assert (tmp_path / rel).read_text() == (MODELS / rel).read_text(), rel


def test_models_dir_is_inside_the_package(monkeypatch, tmp_path):
    monkeypatch.delenv("DRAKE_GRASP_MODELS", raising=False)
    assert models_dir() == MODELS
    assert all((models_dir() / rel).is_file() for rel in FILES)
    monkeypatch.setenv("DRAKE_GRASP_MODELS", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="has no iiwa14/"):
        models_dir()
    (tmp_path / "iiwa14").mkdir()
    assert models_dir() == tmp_path


def test_iiwa_ee_height_at_zero(kinematics):
    kinematics.set(np.zeros(7), np.zeros(16))
    X = kinematics.plant.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(kinematics.context)
    np.testing.assert_allclose(X.translation(), [0, 0, 1.306], atol=1e-8)


def _rot(rpy):
    return RollPitchYaw(*rpy).ToRotationMatrix().matrix()


def test_fingertips_at_zero_match_hand_computation(kinematics):
    """Fingertip centres at q = 0 from the issue's table, computed by hand with numpy."""
    finger_len = 0.0164 + 0.054 + 0.0384 + 0.0267
    d5 = np.deg2rad(5)
    expected = {
        "index": np.array([0, 0.0435, 0.093458]) + _rot([-d5, 0, 0]) @ [0, 0, finger_len],
        "middle": np.array([0, 0, 0.0957 + finger_len]),
        "ring": np.array([0, -0.0435, 0.093458]) + _rot([d5, 0, 0]) @ [0, 0, finger_len],
        "thumb": np.array([-0.0182, 0.019333, 0.049013])
        + _rot([np.pi, -1.48353, np.pi / 2]) @ (np.array([-0.027, 0.005, 0.0399]) + [0, 0, 0.0177 + 0.0514 + 0.0423]),
    }
    tips = kinematics.fingertips_in_hand(np.zeros(16))
    for k, name in enumerate(["index", "middle", "ring", "thumb"]):
        np.testing.assert_allclose(tips[k], expected[name], atol=1e-9, err_msg=name)
    # Spot values, so a shared mistake in both computations still shows.
    np.testing.assert_allclose(tips[1], [0, 0, 0.2312], atol=1e-9)
    np.testing.assert_allclose(tips[0], [0, 0.05531, 0.22844], atol=1e-5)


def test_allegro_mass_and_limits(kinematics):
    plant, ctx = kinematics.plant, kinematics.context
    hand = kinematics.robot.allegro
    mount = plant.GetBodyByName("allegro_mount", hand).get_mass(ctx)
    assert plant.CalcTotalMass(ctx, [hand]) - mount == pytest.approx(0.955, abs=1e-3)
    lo, hi = kinematics.hand_limits()
    np.testing.assert_allclose(lo[[0, 1, 2, 3]], [-0.47, -0.196, -0.174, -0.227])
    np.testing.assert_allclose(hi[12:], [1.396, 1.163, 1.644, 1.719])
    for a in range(plant.num_actuators()):
        from pydrake.multibody.tree import JointActuatorIndex

        act = plant.get_joint_actuator(JointActuatorIndex(a))
        if act.model_instance() == hand:
            assert act.effort_limit() == pytest.approx(0.7)
            assert act.joint().default_damping() == pytest.approx(0.015)


def test_thumb_palm_collision_filtered():
    from drake_grasp.station import Scenario, make_station

    station = make_station(scenario=Scenario())
    inspector = station.scene_graph.model_inspector()
    plant = station.plant

    def ids(name):
        return plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, station.robot.allegro))

    for a in ids("hand_root"):
        for b in ids("link_12") + ids("link_13"):
            assert inspector.CollisionFiltered(a, b)
    # Fingertips of different fingers still collide with each other.
    assert not inspector.CollisionFiltered(ids("link_3")[-1], ids("link_15")[-1])


def test_drake_model_set_fails_fast_offline():
    import time

    from drake_grasp.errors import ModelUnavailableError
    from drake_grasp.station import require_drake_models

    start = time.monotonic()
    try:
        path = require_drake_models(timeout_s=30)
    except ModelUnavailableError as exc:
        assert "models: local" in str(exc)
        assert time.monotonic() - start < 35
    else:  # a machine with network access: the package is really there
        assert path.is_dir()
