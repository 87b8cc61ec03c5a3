"""Measurements of the reach from the simulation: the palm pose and the clearances.

Clearance is the smallest signed distance (m; negative = penetration) between any
collision geometry of the robot (iiwa and Allegro) and any collision geometry of one
object, from SceneGraph's signed-distance query on the station's ``query_object``.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem


class BodyPoseSelector(LeafSystem):
    """One body's pose out of the plant's ``body_poses``.

    Ports:
        input ``body_poses`` (abstract list of RigidTransform, indexed by BodyIndex).
        output ``pose`` (abstract RigidTransform): X_WB of the chosen body (m).
    """

    def __init__(self, body):
        super().__init__()
        self._index = int(body.index())
        self._in = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort(
            "pose", lambda: AbstractValue.Make(RigidTransform()), self._calc, {self._in.ticket()}
        )

    def _calc(self, context, output) -> None:
        output.set_value(self._in.Eval(context)[self._index])


class ClearanceMonitor(LeafSystem):
    """Robot-to-object clearance (m) for each watched object.

    Pairs farther apart than ``max_distance`` are not computed; their clearance reads
    ``max_distance``. The station's query also returns every robot-robot and robot-table
    pair within that distance (~450 pairs at 0.2 m, ~1800 at 0.5 m, each a Python object
    to look at), so the cap sets the monitor's cost: 0.2 m keeps it near 2 ms a sample.

    Ports:
        input ``query_object`` (abstract QueryObject): the station's.
        output ``clearance`` (n objects, m): per watched body, in the order given.

    Args:
        plant: the station's (finalized) plant.
        robot_instances: model instances whose geometries are "the robot".
        bodies: the watched bodies (e.g. the target and each obstacle).
    """

    def __init__(self, plant, robot_instances, bodies, max_distance: float = 0.2):
        super().__init__()
        robot = set()
        for instance in robot_instances:
            for index in plant.GetBodyIndices(instance):
                robot.update(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
        self._robot = robot
        self._owner = {}
        for k, body in enumerate(bodies):
            for gid in plant.GetCollisionGeometriesForBody(body):
                self._owner[gid] = k
        self._n = len(bodies)
        self._max = float(max_distance)
        self._query = self.DeclareAbstractInputPort("query_object", AbstractValue.Make(QueryObject()))
        self.DeclareVectorOutputPort("clearance", self._n, self._calc, {self._query.ticket()})

    def _calc(self, context, output: BasicVector) -> None:
        out = np.full(self._n, self._max)
        robot, owner = self._robot, self._owner
        for pair in self._query.Eval(context).ComputeSignedDistancePairwiseClosestPoints(self._max):
            a, b = pair.id_A, pair.id_B
            k = owner.get(b) if a in robot else owner.get(a) if b in robot else None
            if k is not None:
                d = pair.distance
                if d < out[k]:
                    out[k] = d
        output.SetFromVector(out)
