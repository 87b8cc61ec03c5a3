"""Arm-to-obstacle distances and the velocity-damper rows of the reach's differential IK.

:class:`ArmClearance` is a robot-only plant (the same iiwa + Allegro models as the
station, :func:`~drake_grasp.station.models.add_robot`) with its own SceneGraph that holds
copies of the obstacles' collision geometry (the convex parts of each catalog object,
cloned from the station's SceneGraph so both see the same surfaces), anchored at their
world poses. Robot-robot pairs are filtered out, so SceneGraph's broad phase returns
only robot-obstacle pairs closer than the influence distance: the query costs tens of
microseconds, not the milliseconds of the station's full query.

Velocity damper (Faverjon & Tournassoud 1987; Kanoun et al. 2011): for each pair of a
robot geometry and an obstacle at signed distance ``d < d_i`` (the *influence
distance*), with witness point ``C`` on the robot body ``B`` and unit normal ``n`` (W,
from the obstacle towards the robot), the arm velocity ``v`` (7, rad/s) must satisfy

    n^T J_C(q) v  >=  -k (d - d_s) / dt,

``J_C`` the translational Jacobian of ``C`` w.r.t. the 7 arm joints, ``d_s`` the safety
distance, ``dt`` the control period and ``k`` in (0, 1] the fraction of the remaining gap
``d - d_s`` that may close in one period (``k = 1`` is Drake's
``DifferentialInverseKinematicsSystem.CollisionConstraint``; smaller ``k`` brakes
exponentially, with time constant ``dt / k``, instead of in one step). Below ``d_s`` the
right-hand side turns positive: the arm must move away.

Frames: W world (= arm base). Lengths in m.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.errors import InvalidInputError


@dc.dataclass(frozen=True)
class ObstacleGeometry:
    """One obstacle for :class:`ArmClearance`: its shapes and their world poses.

    Attributes:
        name: for messages and reports.
        shapes: ``(pydrake.geometry.Shape, RigidTransform X_WG)`` pairs.
        safety_distance: ``d_s`` for this obstacle (m), None for the clearance default.
    """

    name: str
    shapes: tuple
    safety_distance: float | None = None


@dc.dataclass(frozen=True)
class ClearanceRows:
    """Velocity-damper constraints ``A v >= b`` at one configuration (see module doc).

    Attributes:
        A: (m, 7) rows ``n^T J_C``.
        b: (m,) right-hand sides (m/s).
        distance: (m,) signed distance of each pair (m).
        obstacle: (m,) index of the obstacle of each pair.
        min_distance: per obstacle, the smallest distance found (``influence`` if none).
    """

    A: np.ndarray
    b: np.ndarray
    distance: np.ndarray
    obstacle: np.ndarray
    min_distance: np.ndarray


def obstacles_from_station(station, bodies=None, *, safety_distance: dict | None = None) -> list[ObstacleGeometry]:
    """The collision shapes of ``bodies`` (default: the station's welded extras), posed in W.

    Poses are read from the station plant's default context, so a free body (e.g. the
    target) is taken at its initial pose.

    Args:
        safety_distance: optional body name → ``d_s`` (m) overrides.
    """
    plant = station.plant
    inspector = station.scene_graph.model_inspector()
    context = plant.CreateDefaultContext()
    bodies = station.extra_bodies if bodies is None else bodies
    safety_distance = safety_distance or {}
    out = []
    for body in bodies:
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        shapes = []
        for gid in plant.GetCollisionGeometriesForBody(body):
            X_BG = inspector.GetPoseInFrame(gid)
            shapes.append((inspector.GetShape(gid).Clone(), X_WB.multiply(X_BG)))
        out.append(ObstacleGeometry(body.name(), tuple(shapes), safety_distance.get(body.name())))
    return out


class ArmClearance:
    """Signed distances from the robot to fixed obstacles, and the damper rows of the QP.

    Args:
        obstacles: the :class:`ObstacleGeometry` to keep away from.
        hand_q: the hand configuration (16, rad), held fixed (the reach moves the arm only).
        model_set: robot models, as in the station (``"local"`` or ``"drake"``).
        influence_distance: ``d_i`` (m): pairs farther apart add no constraint.
        safety_distance: default ``d_s`` (m), ``0 <= d_s < d_i``.
        gain: ``k`` in (0, 1].
        period: ``dt`` (s).

    Raises:
        InvalidInputError: no obstacle, bad distances or gain.
    """

    def __init__(
        self,
        obstacles,
        hand_q,
        *,
        model_set: str = "local",
        influence_distance: float = 0.06,
        safety_distance: float = 0.015,
        gain: float = 0.1,
        period: float = 0.01,
    ):
        from pydrake.geometry import (
            CollisionFilterDeclaration,
            GeometryInstance,
            ProximityProperties,
        )
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        from drake_grasp.station.models import add_robot

        obstacles = list(obstacles)
        if not obstacles:
            raise InvalidInputError("ArmClearance needs at least one obstacle")
        d_s = [safety_distance if o.safety_distance is None else o.safety_distance for o in obstacles]
        if not (np.isfinite(influence_distance) and all(0 <= s < influence_distance for s in d_s)):
            raise InvalidInputError(
                f"need 0 <= safety_distance < influence_distance (m), got {d_s} and {influence_distance}"
            )
        if not (np.isfinite(gain) and 0 < gain <= 1 and np.isfinite(period) and period > 0):
            raise InvalidInputError(f"need 0 < gain <= 1 and period > 0 s, got {gain} and {period}")
        self.names = tuple(o.name for o in obstacles)
        self.influence = float(influence_distance)
        self.safety = np.asarray(d_s, float)
        self.gain, self.period = float(gain), float(period)

        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self.robot = add_robot(plant, Parser(plant), model_set)
        plant.Finalize()
        source = plant.get_source_id()
        self._owner = {}
        for k, o in enumerate(obstacles):
            for i, (shape, X_WG) in enumerate(o.shapes):
                instance = GeometryInstance(X_WG, shape, f"obstacle{k}_{o.name}_{i}")
                instance.set_proximity_properties(ProximityProperties())
                gid = scene_graph.RegisterAnchoredGeometry(source, instance)
                self._owner[gid] = k
        robot_bodies = [plant.get_body(b) for m in (self.robot.iiwa, self.robot.allegro) for b in plant.GetBodyIndices(m)]
        robot_geometries = plant.CollectRegisteredGeometries(robot_bodies)
        scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(robot_geometries))
        self._body_of = {}
        for body in robot_bodies:
            for gid in plant.GetCollisionGeometriesForBody(body):
                self._body_of[gid] = body
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self.plant, self._scene_graph = plant, scene_graph
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = scene_graph.GetMyContextFromRoot(self._context)
        self._inspector = scene_graph.model_inspector()
        plant.SetPositions(self._plant_context, self.robot.allegro, np.asarray(hand_q, float))
        self._world = plant.world_frame()

    def _query(self, q_arm):
        self.plant.SetPositions(self._plant_context, self.robot.iiwa, np.asarray(q_arm, float))
        query = self._scene_graph.get_query_output_port().Eval(self._sg_context)
        return query.ComputeSignedDistancePairwiseClosestPoints(self.influence)

    def distances(self, q_arm) -> np.ndarray:
        """Per obstacle, the smallest robot-obstacle distance (m), capped at ``influence``."""
        out = np.full(len(self.names), self.influence)
        for pair in self._query(q_arm):
            k = self._owner.get(pair.id_B, self._owner.get(pair.id_A))
            out[k] = min(out[k], pair.distance)
        return out

    def rows(self, q_arm) -> ClearanceRows:
        """The damper constraints ``A v >= b`` at arm configuration ``q_arm`` (7, rad)."""
        from pydrake.multibody.tree import JacobianWrtVariable

        pairs = self._query(q_arm)
        A, b, dist, owner = [], [], [], []
        mins = np.full(len(self.names), self.influence)
        for pair in pairs:
            if pair.id_B in self._owner:  # robot is A; nhat_BA_W points from B to A
                robot_id, p_GC, n, k = pair.id_A, pair.p_ACa, pair.nhat_BA_W, self._owner[pair.id_B]
            else:
                robot_id, p_GC, n, k = pair.id_B, pair.p_BCb, -pair.nhat_BA_W, self._owner[pair.id_A]
            if not np.all(np.isfinite(n)):  # touching at a point with no defined normal
                continue
            body = self._body_of[robot_id]
            p_BC = self._inspector.GetPoseInFrame(robot_id).multiply(p_GC)
            J = self.plant.CalcJacobianTranslationalVelocity(
                self._plant_context, JacobianWrtVariable.kV, body.body_frame(), p_BC, self._world, self._world
            )[:, :7]
            d = float(pair.distance)
            A.append(n @ J)
            b.append(-self.gain * (d - self.safety[k]) / self.period)
            dist.append(d)
            owner.append(k)
            mins[k] = min(mins[k], d)
        return ClearanceRows(
            np.reshape(A, (-1, 7)), np.asarray(b, float), np.asarray(dist, float), np.asarray(owner, int), mins
        )


def arm_clearance(scene, station, hand_q, *, period: float = 0.01):
    """The diff IK's :class:`~drake_grasp.reach.clearance.ArmClearance`: obstacles and target.

    None when ``scene.arm_clearance.enabled`` is false. The target is held at its initial
    pose (it is free in the station, but a reach that moves it has failed anyway).

    Args:
        scene: the :class:`~drake_grasp.reach.scene.ReachScene` (its ``arm_clearance`` settings).
        station: the station holding the obstacles (``extra_bodies``) and the target.
        hand_q: the hand's joint angles (16, rad) the arm carries while it reaches.
        period: the diff IK's control period (s).
    """

    c = scene.arm_clearance
    if not c.enabled:
        return None
    target = station.object_body
    obstacles = obstacles_from_station(
        station, [*station.extra_bodies, target], safety_distance={target.name(): c.target_safety_distance}
    )
    return ArmClearance(
        obstacles,
        hand_q,
        model_set=station.scenario.models,
        influence_distance=c.influence_distance,
        safety_distance=c.safety_distance,
        gain=c.gain,
        period=period,
    )
