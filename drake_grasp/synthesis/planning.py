"""HFTS planning for an object standing on the table: the planner, its arm and finger checks.

* :func:`make_planner` — the reachability table (cached) and an :class:`HFTSPlanner`.
* :func:`arm_checker` — the iiwa IK for a candidate's palm pose, X_WH = X_WO X_OH, with the
  object standing at ``scenario.object.position`` turned by ``yaw`` (Alg. 1's last check).
  Crossed fingers (:class:`FingerClearance`, on the station's collision geometry) are
  rejected by the planner itself (:func:`make_planner` attaches the check).
* :func:`attach_arm_map` — the arm map's palm-orientation screen inside Alg. 1.
* :func:`synthesize` — runs of Alg. 1 until one gives a stable, collision-free, reachable
  grasp (or ``max_runs``), timed.
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np

from drake_grasp.errors import InvalidInputError, UnreachableTargetError
from drake_grasp.synthesis.arm_reach import NOMINAL_ARM
from drake_grasp.synthesis.hfts_planner import GraspCandidate, HFTSPlanner, PlannerSettings
from drake_grasp.synthesis.reachability import load_or_build_table

def object_pose(scenario):
    """(R_WO, p_WO): the object's bottom-face frame on the table."""
    c, s = np.cos(scenario.object.yaw), np.sin(scenario.object.yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.asarray(scenario.object.position, float)


def make_planner(grasp_object, *, scenario=None, table=None, settings: PlannerSettings | None = None,
                 max_leaf_units: int = 10, num_samples: int = 3000, seed: int = 0, progress: bool = True,
                 finger_check: bool = True) -> HFTSPlanner:
    """The planner for an object; with a scenario, palm normals are kept within 80° of the
    horizontal direction from the arm base to the object (an arm on the near side).

    With ``finger_check`` (default) the planner rejects crossed fingers in its realisation
    step (:meth:`HFTSPlanner.set_finger_check` with :meth:`FingerClearance.overlap` on the
    station's collision geometry of ``scenario.models``), with its own failure reason."""
    table = table if table is not None else load_or_build_table(progress=progress)
    settings = dc.replace(settings or PlannerSettings())
    if scenario is not None and settings.approach_direction is None:
        R_WO, p_WO = object_pose(scenario)
        a = np.array([p_WO[0], p_WO[1], 0.0])
        if np.linalg.norm(a) > 1e-6:
            settings.approach_direction = tuple(R_WO.T @ (a / np.linalg.norm(a)))
    planner = HFTSPlanner(grasp_object, table, settings=settings, max_leaf_units=max_leaf_units,
                          num_samples=num_samples, seed=seed)
    if finger_check:
        planner.set_finger_check(finger_clearance(scenario.models if scenario is not None else "local").overlap)
    return planner


def arm_checker(scenario, kin):
    """A callback for :meth:`HFTSPlanner.plan`: iiwa joint angles for the candidate, or None.

    The arm only: crossed fingers are the planner's own check (:func:`make_planner`); for a
    planner built without it, wrap the callback in :func:`with_finger_check`.
    """
    from pydrake.math import RigidTransform, RotationMatrix

    R_WO, p_WO = object_pose(scenario)

    def check(cand: GraspCandidate):
        """IK at the grasp, the pre-grasp (8 cm back along the palm normal) and 10 cm up."""
        R_WH = R_WO @ cand.R_OH
        p_WH = R_WO @ cand.p_OH + p_WO
        R = RotationMatrix(R_WH)
        try:
            try:  # one solve from the nominal arm usually succeeds; restarts only when it does not
                q = kin.palm_ik(RigidTransform(R, p_WH), NOMINAL_ARM, cand.hand_q_open)
            except UnreachableTargetError:
                q = kin.palm_ik(RigidTransform(R, p_WH), NOMINAL_ARM, cand.hand_q_open, restarts=2)
            kin.palm_ik(RigidTransform(R, p_WH - 0.08 * R_WH[:, 0]), q, cand.hand_q_open)
            kin.palm_ik(RigidTransform(R, p_WH + [0, 0, 0.10]), q, cand.hand_q_open)
            return q
        except UnreachableTargetError:
            return None

    return check


def attach_arm_map(planner: HFTSPlanner, scenario, kin, *, seed: int = 0):
    """Builds the arm map of the scenario's object placement
    (:class:`~drake_grasp.synthesis.arm_reach.ArmReach`: palm orientations the iiwa reaches,
    solved offline with a batched numpy IK), attaches it to ``planner`` so that Alg. 1
    screens palm orientations inside the climb, precomputes the planner's start level,
    and returns the matching ``arm_check``: the numpy IK seeded from the map at the grasp,
    pre-grasp and lift poses (verified with Drake's FK). Crossed fingers are the planner's
    own check (:func:`make_planner`). About 3 s per object on an idle machine."""
    from drake_grasp.synthesis.arm_reach import ArmReach

    if planner.failure is not None:  # no fingertip space to search: plan() reports why
        return arm_checker(scenario, kin)
    palm_offset_H = np.median(planner.table.centres.mean(axis=1), axis=0)
    reach = ArmReach.for_scenario(scenario, kin, np.asarray(planner.object.com, float), palm_offset_H, seed=seed)
    planner.set_arm_reach(reach)
    planner.start_nodes()
    return reach.check


def with_finger_check(arm_check, model_set: str = "local"):
    """``arm_check`` (a :meth:`HFTSPlanner.plan` callback) preceded by a finger-versus-finger
    check, for planners built without :func:`make_planner`'s own finger check: a candidate
    whose fingers interpenetrate deeper than ``FINGER_OVERLAP`` at
    contact or in the opened hand of the approach gives None. The planner's hand checks
    cover object and table only; in the station two crossed fingers push each other apart
    with ~100 N and shove one of them into the object during the approach."""
    fingers = finger_clearance(model_set)

    def check(cand: GraspCandidate):
        if max(fingers.overlap(cand.hand_q)[0], fingers.overlap(cand.hand_q_open)[0]) > FINGER_OVERLAP:
            return None
        return arm_check(cand)

    return check


FINGER_OVERLAP = 0.001  # m, deepest finger-versus-finger penetration accepted (contact tolerance)


class FingerClearance:
    """Finger-versus-finger penetration of an Allegro configuration, on the station's own
    collision geometry (the robot alone in a plant with a SceneGraph, built once).

    Links ``link_<4k>`` … ``link_<4k+3>`` form finger k (index, middle, ring, thumb); pairs
    within one finger and with the palm are not counted.
    """

    def __init__(self, model_set: str = "local"):
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        from drake_grasp.station.models import add_robot

        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self.robot = add_robot(self.plant, Parser(self.plant), model_set)
        self.plant.Finalize()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self._plant_context = self.plant.GetMyContextFromRoot(self.context)
        self._sg_context = self.scene_graph.GetMyContextFromRoot(self.context)
        self._finger = {}
        for index in self.plant.GetBodyIndices(self.robot.allegro):
            name = self.plant.get_body(index).name()
            if name.startswith("link_") and name[5:].isdigit():
                self._finger[index] = int(name[5:]) // 4

    def overlap(self, hand_q) -> tuple[float, str]:
        """(deepest penetration between two different fingers (m, 0 if none), "link_a-link_b")."""
        hand_q = np.asarray(hand_q, float)
        if hand_q.shape != (16,) or not np.all(np.isfinite(hand_q)):
            raise InvalidInputError(f"hand_q must be 16 finite joint angles (rad), got {hand_q}")
        self.plant.SetPositions(self._plant_context, self.robot.allegro, hand_q)
        query = self.scene_graph.get_query_output_port().Eval(self._sg_context)
        inspector = query.inspector()
        worst, pair = 0.0, ""
        for pp in query.ComputePointPairPenetration():
            a = self.plant.GetBodyFromFrameId(inspector.GetFrameId(pp.id_A))
            b = self.plant.GetBodyFromFrameId(inspector.GetFrameId(pp.id_B))
            fa, fb = self._finger.get(a.index()), self._finger.get(b.index())
            if fa is not None and fb is not None and fa != fb and pp.depth > worst:
                worst, pair = float(pp.depth), f"{a.name()}-{b.name()}"
        return worst, pair


_FINGER_CLEARANCE: dict[str, FingerClearance] = {}


def finger_clearance(model_set: str = "local") -> FingerClearance:
    """The :class:`FingerClearance` of a model set, built on first use and kept."""
    if model_set not in _FINGER_CLEARANCE:
        _FINGER_CLEARANCE[model_set] = FingerClearance(model_set)
    return _FINGER_CLEARANCE[model_set]


def synthesize(planner: HFTSPlanner, rng: np.random.Generator, *, arm_check=None, max_runs: int = 10):
    """Runs of Alg. 1 until one succeeds. Returns (last result, runs used, total time s)."""
    start = time.perf_counter()
    result = None
    for run in range(1, max_runs + 1):
        result = planner.plan(rng, arm_check=arm_check)
        if result.success or planner.failure is not None:
            return result, run, time.perf_counter() - start
    return result, max_runs, time.perf_counter() - start
