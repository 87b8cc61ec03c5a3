"""The simulated station: iiwa 14 on a table, Allegro hand on its flange, a free object.

``make_station(scenario=..., meshcat=...)`` returns a :class:`Station` holding the
diagram and handles to its plant. The diagram's exported ports:

Inputs:
    ``iiwa_state_desired`` (14): arm joint positions (rad) and velocities (rad/s)
        tracked by the in-plant PD (plus gravity compensation).
    ``hand_state_desired`` (32): Allegro joint positions and velocities, same scheme.
    ``hand_torque_ff`` (16, N·m): extra Allegro joint torques (the impedance controller
        of the adaptation phase drives this); connect it or fix it to zeros.
    ``applied_spatial_force`` (abstract, list of ExternallyAppliedSpatialForce): external
        wrenches on bodies (disturbance tests); none if left unconnected.
Outputs:
    ``iiwa_state_measured`` (14), ``hand_state_measured`` (32),
    ``object_state`` (13: quaternion wxyz, position (m), angular and linear velocity in
        the world frame), ``plant_state``, ``body_poses``, ``contact_results``,
    ``query_object``.

Commanded positions beyond the joint limits are clamped to them; NaN on a command port
stops the simulation with the plant's own error naming the model instance.
"""

from __future__ import annotations

import dataclasses as dc
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from drake_grasp.station.control import GravityCompensation, actuation_selector
from drake_grasp.station.models import OBSTACLE_RGBA, RobotInstances, add_robot, add_table, object_sdf
from drake_grasp.station.scenario import Scenario

@dc.dataclass
class Station:
    """A built station. ``diagram`` is the Drake diagram; the rest are handles into it."""

    diagram: object
    plant: object
    scene_graph: object
    robot: RobotInstances
    object_instance: object
    object_body: object
    grasp_object: object  # drake_grasp.objects.GraspObject
    scenario: Scenario
    asset_dir: Path
    visualizer: object = None
    # Fixed extra objects (``make_station(extra_objects=...)``), in the order given.
    extra_instances: tuple = ()  # ModelInstanceIndex of each
    extra_bodies: tuple = ()  # its (welded) body

    def plant_context(self, root_context):
        """The plant's context inside the root context of the outermost diagram."""
        return self.plant.GetMyContextFromRoot(root_context)

    def set_object_mass(self, root_context, mass: float) -> None:
        """Changes the object's mass in a running simulation (inertia scales with it)."""
        from drake_grasp.errors import InvalidInputError

        if not np.isfinite(mass) or mass <= 0:
            raise InvalidInputError(f"object mass must be a finite number > 0 kg, got {mass}")
        self.object_body.SetMass(self.plant_context(root_context), float(mass))

    def object_mass(self, root_context) -> float:
        return float(self.object_body.get_mass(self.plant_context(root_context)))

    def set_initial_state(self, root_context, *, iiwa_q, hand_q, object_pose=None) -> None:
        """Puts arm and hand at ``iiwa_q``, ``hand_q`` at rest, and the object at
        ``object_pose`` (default: where the scenario puts it). Command inputs are not
        touched: start them at the same joint angles, or the PD snaps the fingers."""
        from drake_grasp.errors import InvalidInputError

        iiwa_q, hand_q = np.asarray(iiwa_q, float), np.asarray(hand_q, float)
        if iiwa_q.shape != (7,) or hand_q.shape != (16,) or not (np.all(np.isfinite(iiwa_q)) and np.all(np.isfinite(hand_q))):
            # Drake aborts the process on a non-finite SetPositions; refuse it here.
            raise InvalidInputError(
                f"initial state needs 7 finite arm and 16 finite hand joint angles (rad), got {iiwa_q} and {hand_q}"
            )
        plant, ctx = self.plant, self.plant_context(root_context)
        plant.SetPositions(ctx, self.robot.iiwa, iiwa_q)
        plant.SetPositions(ctx, self.robot.allegro, hand_q)
        plant.SetVelocities(ctx, self.robot.iiwa, np.zeros(7))
        plant.SetVelocities(ctx, self.robot.allegro, np.zeros(16))
        if object_pose is not None:
            plant.SetFreeBodyPose(ctx, self.object_body, object_pose)


def object_for(scenario: Scenario):
    """The :class:`~drake_grasp.objects.GraspObject` a scenario puts on the table (by name or mesh)."""
    from drake_grasp.objects import get_object, load_mesh_object

    o = scenario.object
    if o.mesh:
        return load_mesh_object(o.mesh, o.mass, scale=o.scale)
    obj = get_object(o.name)
    return obj.with_mass(o.mass) if o.mass > 0 else obj


def object_pose_on_table(scenario: Scenario):
    """The object's initial pose: bottom-face centre at ``object.position``, turned by yaw."""
    from pydrake.math import RigidTransform, RollPitchYaw

    o = scenario.object
    return RigidTransform(RollPitchYaw(0, 0, o.yaw), np.asarray(o.position, float) + [0, 0, 1e-4])


def make_station(
    *, scenario: Scenario, meshcat=None, asset_dir: str | Path | None = None, extra_objects: Sequence = ()
) -> Station:
    """Builds the station diagram for ``scenario`` (validated here).

    Args:
        scenario: the configuration; see :class:`~drake_grasp.station.scenario.Scenario`.
        meshcat: a ``pydrake.geometry.Meshcat`` to draw into, or None.
        asset_dir: where the object's SDF and meshes are written (default: a temporary
            folder, removed with the station; a replay embeds the meshes it draws).
        extra_objects: ``(GraspObject, X_WO)`` pairs: further objects *welded* to the
            world at ``X_WO`` (object frame: bottom-face centre), e.g. the obstacles of a
            reach scene. Same contact properties as the free object; model instances are
            named ``extra{i}_{name}``. Fixed, so they neither tip over nor add states.
    """
    from pydrake.systems.framework import DiagramBuilder

    scenario.validate()
    grasp_object = object_for(scenario)
    temporary = not asset_dir
    asset_dir = Path(asset_dir) if asset_dir else Path(tempfile.mkdtemp(prefix="drake_grasp_"))

    builder = DiagramBuilder()
    plant, scene_graph, robot, obj_instance, extra_instances = add_station_plant(
        builder, scenario, grasp_object, asset_dir, extra_objects
    )
    obj_body = plant.GetBodyByName(grasp_object.name, obj_instance)
    extra_bodies = [plant.GetBodyByName(extra.name, inst) for (extra, _), inst in zip(extra_objects, extra_instances)]
    hand_sum = _add_gravity_compensation(builder, plant, robot)
    _export_ports(builder, plant, scene_graph, robot, obj_instance, hand_sum)

    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration, prefix="station")
        )
    diagram = builder.Build()
    diagram.set_name("drake_grasp_station")
    station = Station(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        robot=robot,
        object_instance=obj_instance,
        object_body=obj_body,
        grasp_object=grasp_object,
        scenario=scenario,
        asset_dir=asset_dir,
        visualizer=visualizer,
        extra_instances=tuple(extra_instances),
        extra_bodies=tuple(extra_bodies),
    )
    if temporary:
        import shutil
        import weakref

        weakref.finalize(station, shutil.rmtree, str(asset_dir), True)
    return station


def _add_gravity_compensation(builder, plant, robot):
    """Gravity compensation, sampled at 100 Hz (one Python call per 10 plant steps), into
    the per-instance actuation inputs through C++ selector gains. Returns the hand's
    torque adder (its second input is the exported ``hand_torque_ff``)."""
    from pydrake.systems.primitives import Adder, MatrixGain

    gravity = builder.AddNamedSystem("gravity_compensation", GravityCompensation(plant))
    builder.Connect(plant.get_state_output_port(), gravity.get_input_port())
    hand_sum = builder.AddNamedSystem("hand_torque_sum", Adder(2, 16))
    for name, instance, target in (("iiwa", robot.iiwa, None), ("hand", robot.allegro, hand_sum.get_input_port(0))):
        select = builder.AddNamedSystem(f"{name}_gravity", MatrixGain(actuation_selector(plant, instance)))
        builder.Connect(gravity.get_output_port(), select.get_input_port())
        builder.Connect(select.get_output_port(), target or plant.get_actuation_input_port(instance))
    builder.Connect(hand_sum.get_output_port(), plant.get_actuation_input_port(robot.allegro))
    # The object and the table have no actuators; their ports are zero-sized.
    return hand_sum


def _export_ports(builder, plant, scene_graph, robot, obj_instance, hand_sum) -> None:
    """The station's exported inputs (desired states clamped to the joint limits, torque
    feedforward, applied forces) and outputs (module docstring)."""
    from pydrake.systems.primitives import Saturation

    # Desired positions are clamped to the joint limits (a target past a limit would
    # make the PD push against it forever). C++ Saturation keeps this off the Python
    # path; NaN on any command port is caught by the plant itself ("... contains NaN").
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    for name, instance in (("iiwa_state_desired", robot.iiwa), ("hand_state_desired", robot.allegro)):
        n = plant.num_positions(instance)
        lo = np.r_[plant.GetPositionsFromArray(instance, lower), np.full(n, -np.inf)]
        hi = np.r_[plant.GetPositionsFromArray(instance, upper), np.full(n, np.inf)]
        clamp = builder.AddNamedSystem(f"{name}_limits", Saturation(lo, hi))
        builder.Connect(clamp.get_output_port(), plant.get_desired_state_input_port(instance))
        builder.ExportInput(clamp.get_input_port(), name)
    builder.ExportInput(hand_sum.get_input_port(1), "hand_torque_ff")
    builder.ExportInput(plant.get_applied_spatial_force_input_port(), "applied_spatial_force")
    builder.ExportOutput(plant.get_state_output_port(robot.iiwa), "iiwa_state_measured")
    builder.ExportOutput(plant.get_state_output_port(robot.allegro), "hand_state_measured")
    builder.ExportOutput(plant.get_state_output_port(obj_instance), "object_state")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")


def add_station_plant(builder, scenario: Scenario, grasp_object, asset_dir: Path, extra_objects: Sequence = ()):
    """Adds the station's MultibodyPlant + SceneGraph (table, robot, object, welded
    extra objects, PD gains, contact properties, collision filters) to ``builder``,
    finalized, with no controllers around it.

    Returns:
        (plant, scene_graph, robot, object_instance, extra_instances)
    """
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig

    p = scenario.plant
    config = MultibodyPlantConfig(
        time_step=p.time_step,
        discrete_contact_approximation=p.discrete_contact_approximation,
        contact_model="point" if p.contact_model == "point" else "hydroelastic_with_fallback",
        sap_near_rigid_threshold=p.sap_near_rigid_threshold,
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    plant.mutable_gravity_field().set_gravity_vector([0, 0, -p.gravity])
    parser = Parser(plant)
    table = add_table(parser)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table_top", table))
    robot = add_robot(plant, parser, scenario.models)
    obj_instance = parser.AddModels(str(object_sdf(grasp_object, asset_dir)))[0]
    plant.RenameModelInstance(obj_instance, "object")
    obj_body = plant.GetBodyByName(grasp_object.name, obj_instance)
    plant.SetDefaultFloatingBaseBodyPose(obj_body, object_pose_on_table(scenario))
    extra_instances = []
    for i, (extra, X_WO) in enumerate(extra_objects):
        sdf = object_sdf(extra, Path(asset_dir) / f"extra{i}", rgba=OBSTACLE_RGBA)
        instance = Parser(plant, f"extra{i}").AddModels(str(sdf))[0]
        plant.RenameModelInstance(instance, f"extra{i}_{extra.name}")
        plant.WeldFrames(plant.world_frame(), plant.GetBodyByName(extra.name, instance).body_frame(), X_WO)
        extra_instances.append(instance)
    _set_gains(plant, robot, scenario)
    _set_contact_properties(plant, scene_graph, robot, table, [obj_instance, *extra_instances], scenario)
    plant.Finalize()
    _filter_wrist_collisions(plant, scene_graph, robot)
    return plant, scene_graph, robot, obj_instance, extra_instances


def _set_gains(plant, robot: RobotInstances, scenario: Scenario) -> None:
    """In-plant PD gains on every robot actuator (must run before Finalize)."""
    from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains

    g = scenario.gains
    arm = [plant.get_joint_actuator(JointActuatorIndex(i)) for i in range(plant.num_actuators())]
    arm_actuators = [a for a in arm if a.model_instance() == robot.iiwa]
    hand_actuators = [a for a in arm if a.model_instance() == robot.allegro]
    if len(arm_actuators) != 7 or len(hand_actuators) != 16:
        raise RuntimeError(f"expected 7 arm and 16 hand actuators, found {len(arm_actuators)} and {len(hand_actuators)}")
    for k, a in enumerate(arm_actuators):
        a.set_controller_gains(PdControllerGains(p=g.arm_kp[k], d=g.arm_kd[k]))
    for a in hand_actuators:
        a.set_controller_gains(PdControllerGains(p=g.hand_kp, d=g.hand_kd))


def _set_contact_properties(plant, scene_graph, robot, table, obj_instances, scenario: Scenario) -> None:
    """One friction coefficient, point stiffness and dissipation for every touching pair.

    Drake combines two geometries' friction as 2·mu1·mu2/(mu1+mu2): giving every
    geometry the scenario's mu makes every pair's friction exactly mu. In hydroelastic
    mode the hand and object are compliant and the table rigid.
    """
    from pydrake.geometry import (
        AddCompliantHydroelasticProperties,
        AddContactMaterial,
        AddRigidHydroelasticProperties,
        ProximityProperties,
        RoleAssign,
    )
    from pydrake.multibody.plant import CoulombFriction

    p = scenario.plant
    source = plant.get_source_id()
    hydro = p.contact_model == "hydroelastic"
    groups = {
        "robot": [robot.iiwa, robot.allegro],
        "object": list(obj_instances),
        "table": [table],
    }
    for kind, instances in groups.items():
        for instance in instances:
            for body_index in plant.GetBodyIndices(instance):
                body = plant.get_body(body_index)
                for gid in plant.GetCollisionGeometriesForBody(body):
                    props = ProximityProperties()
                    AddContactMaterial(
                        dissipation=None,
                        point_stiffness=p.point_stiffness,
                        friction=CoulombFriction(p.friction, p.friction),
                        properties=props,
                    )
                    props.AddProperty("material", "relaxation_time", p.dissipation_time)
                    if hydro and kind == "table":
                        AddRigidHydroelasticProperties(0.01, props)
                    elif hydro and (kind == "object" or instance == robot.allegro):
                        AddCompliantHydroelasticProperties(0.005, p.hydroelastic_modulus, props)
                        props.AddProperty("hydroelastic", "hunt_crossley_dissipation", 5.0)
                    scene_graph.AssignRole(source, gid, props, RoleAssign.kReplace)


def _filter_wrist_collisions(plant, scene_graph, robot: RobotInstances) -> None:
    """The wrist links' primitives and the hand's mount overlap by design; filter them."""
    from pydrake.geometry import CollisionFilterDeclaration

    names = [("iiwa_link_5", robot.iiwa), ("iiwa_link_6", robot.iiwa), ("iiwa_link_7", robot.iiwa)]
    names += [("allegro_mount", robot.allegro), ("hand_root", robot.allegro)]
    bodies = [plant.GetBodyByName(n, m) for n, m in names if plant.HasBodyNamed(n, m)]
    geometries = plant.CollectRegisteredGeometries(bodies)
    scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(geometries))
