"""The criteria planner set up for the arm, and repeated planning until a grasp is found.

:func:`arm_criteria_planner` builds a :class:`~drake_grasp.synthesis.criteria_planner.CriteriaPlanner`
for a station scenario's object: the reachability table, the finger check of the scenario's
models (crossed fingers, as HFTS's), and palm poses from the HFTS arm map
(:class:`~drake_grasp.synthesis.arm_reach.ArmReach` at the object's placement, orientations near
the direction from the arm base to the object, :func:`~drake_grasp.synthesis.criteria_palm.arm_palm_poses`)
whose arm check each grasp passes. :func:`plan_until_found` runs the planner like
:func:`~drake_grasp.synthesis.planning.synthesize` runs HFTS: ``(result, runs, seconds)``.
"""

from __future__ import annotations

import time

import numpy as np

from drake_grasp.synthesis.arm_reach import ArmReach
from drake_grasp.synthesis.criteria_palm import arm_palm_poses
from drake_grasp.synthesis.criteria_planner import CriteriaPlanner, CriteriaSettings
from drake_grasp.synthesis.planning import arm_checker, finger_clearance, object_pose
from drake_grasp.synthesis.reachability import load_or_build_table

__all__ = ["arm_criteria_planner", "plan_until_found"]


def arm_criteria_planner(grasp_object, scenario, kin, *, settings: CriteriaSettings | None = None,
                         arm_ik: str = "map", seed: int = 0, progress: bool = False, table=None):
    """(planner, arm_check) for ``grasp_object`` placed by the station ``scenario`` (module doc).

    ``arm_ik="drake"``: the default palm poses around the object and Drake's InverseKinematics as
    the arm check (:func:`~drake_grasp.synthesis.planning.arm_checker`) instead of the arm map.
    """
    table = load_or_build_table(progress=progress) if table is None else table
    planner = CriteriaPlanner(grasp_object, table, settings=settings, seed=seed)
    planner.set_finger_check(finger_clearance(scenario.models).overlap)
    if arm_ik == "drake" or planner.failure is not None:
        return planner, arm_checker(scenario, kin)
    offset = np.median(table.centres.mean(axis=1), axis=0)
    reach = ArmReach.for_scenario(scenario, kin, planner.center, offset, seed=seed)
    R_WO, p_WO = object_pose(scenario)
    toward = np.array([p_WO[0], p_WO[1], 0.0])
    approach = R_WO.T @ (toward / np.linalg.norm(toward)) if np.linalg.norm(toward) > 1e-6 else None
    planner.use_palm_poses(arm_palm_poses(grasp_object, table, planner.checker, reach, approach_direction=approach))
    return planner, reach.check


def plan_until_found(planner: CriteriaPlanner, rng: np.random.Generator, *, arm_check=None, max_runs: int = 20):
    """Plans up to ``max_runs`` times until a grasp is found: (last result, runs, seconds)."""
    start, result, runs = time.perf_counter(), None, 0
    while runs < max(1, max_runs):
        runs += 1
        result = planner.plan(rng, arm_check=arm_check)
        if result.success or planner.failure is not None:
            break
    return result, runs, time.perf_counter() - start
