"""HFTS grasp synthesis with the object on the table, and its execution in the station.

* :func:`make_planner` — the reachability table (cached) and an :class:`HFTSPlanner`.
* :func:`arm_checker` — the iiwa IK for a candidate's palm pose, X_WH = X_WO X_OH, with the
  object standing at ``scenario.object.position`` turned by ``yaw`` (Alg. 1's last check).
* :func:`synthesize` — runs of Alg. 1 until one gives a stable, collision-free, reachable
  grasp (or ``max_runs``), timed.
* :func:`execute_grasp` — the grasp in simulation: approach along the palm normal with
  the fingers open (tips 2.5 cm off the surface), close with joint targets past contact
  (tips 1.5 cm inside the surface, so the effort-limited PD squeezes), lift 10 cm, then
  the six-direction test: an external force of 10·m (N) on the object's centre of mass
  along +x, −x, +y, −y, +z, −z (world) for 2 s each, through the station's
  ``applied_spatial_force`` port. Success: the object moves less than 2 cm in the hand
  frame over the whole test (10 cm reported too).
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np

from drake_grasp.errors import InvalidInputError, UnreachableTargetError, TaskFailedError
from drake_grasp.synthesis.hfts_planner import GraspCandidate, HFTSPlanner, PlannerSettings, SynthesisResult
from drake_grasp.synthesis.reachability import load_or_build_table

NOMINAL_ARM = np.array([0.0, 1.3, 0.0, -1.6, 0.0, 1.2, 0.0])
DIRECTIONS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}


@dc.dataclass
class ExecutionTiming:
    """Segments of the executed grasp (s)."""

    approach: float = 1.5
    close: float = 1.0
    settle: float = 0.5
    lift: float = 1.5
    hold: float = 0.5
    per_direction: float = 2.0

    @property
    def grasp_total(self) -> float:
        return self.approach + self.close + self.settle + self.lift + self.hold


def object_pose(scenario):
    """(R_WO, p_WO): the object's bottom-face frame on the table."""
    c, s = np.cos(scenario.object.yaw), np.sin(scenario.object.yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.asarray(scenario.object.position, float)


def make_planner(grasp_object, *, scenario=None, table=None, settings: PlannerSettings | None = None,
                 max_leaf_units: int = 10, num_samples: int = 3000, seed: int = 0, progress: bool = True) -> HFTSPlanner:
    """The planner for an object; with a scenario, palm normals are kept within 80° of the
    horizontal direction from the arm base to the object (an arm on the near side)."""
    table = table if table is not None else load_or_build_table(progress=progress)
    settings = dc.replace(settings or PlannerSettings())
    if scenario is not None and settings.approach_direction is None:
        R_WO, p_WO = object_pose(scenario)
        a = np.array([p_WO[0], p_WO[1], 0.0])
        if np.linalg.norm(a) > 1e-6:
            settings.approach_direction = tuple(R_WO.T @ (a / np.linalg.norm(a)))
    return HFTSPlanner(grasp_object, table, settings=settings, max_leaf_units=max_leaf_units,
                       num_samples=num_samples, seed=seed)


def arm_checker(scenario, kin):
    """A callback for :meth:`HFTSPlanner.plan`: iiwa joint angles for the candidate, or None."""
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


def synthesize(planner: HFTSPlanner, rng: np.random.Generator, *, arm_check=None, max_runs: int = 10):
    """Runs of Alg. 1 until one succeeds. Returns (last result, runs used, total time s)."""
    start = time.perf_counter()
    result = None
    for run in range(1, max_runs + 1):
        result = planner.plan(rng, arm_check=arm_check)
        if result.success or planner.failure is not None:
            return result, run, time.perf_counter() - start
    return result, max_runs, time.perf_counter() - start


def execute_grasp(scenario, grasp: GraspCandidate, *, kin, timing: ExecutionTiming | None = None,
                  lift_height: float = 0.10, six_direction: bool = True, meshcat=None,
                  on_station=None) -> dict:
    """Approach, close, lift and (optionally) the six-direction test in the station.

    ``on_station``, if given, is called with the simulated :class:`Station` at the end
    (e.g. to save a Meshcat replay from ``station.visualizer``).

    Returns a dict: ``lifted_m``, ``held`` (lifted >= 80 % of ``lift_height``), and per
    direction the object's largest displacement in the hand frame (m), ``max_displacement_m``,
    ``stable_2cm``, ``stable_10cm``, ``wall_s``.
    """
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_grasp.station import make_station

    timing = timing or ExecutionTiming()
    if grasp.arm_q is None:
        raise InvalidInputError("execute_grasp needs a grasp with arm_q (plan with arm_check)")
    wall = time.perf_counter()
    station = make_station(scenario=scenario, meshcat=meshcat)
    R_WO, p_WO = object_pose(scenario)
    R_WH = R_WO @ grasp.R_OH
    p_grasp = R_WO @ grasp.p_OH + p_WO
    approach = R_WH[:, 0]
    p_pre = p_grasp - 0.08 * approach
    p_lift = p_grasp + np.array([0, 0, lift_height])
    R = RotationMatrix(R_WH)

    def ik(p, seed):
        return kin.palm_ik(RigidTransform(R, p), seed, grasp.hand_q_open)

    s = 10 * np.linspace(0, 1, 7) ** 3 - 15 * np.linspace(0, 1, 7) ** 4 + 6 * np.linspace(0, 1, 7) ** 5
    knots, times = [ik(p_pre, grasp.arm_q)], [0.0]
    for k, v in enumerate(s[1:], 1):
        knots.append(ik(p_pre + (p_grasp - p_pre) * v, knots[-1]))
        times.append(timing.approach * k / 6)
    t_lift = timing.approach + timing.close + timing.settle
    knots.append(knots[-1])
    times.append(t_lift)
    for k, v in enumerate(s[1:], 1):
        knots.append(ik(p_grasp + (p_lift - p_grasp) * v, knots[-1]))
        times.append(t_lift + timing.lift * k / 6)
    t_end = timing.grasp_total + (6 * timing.per_direction if six_direction else 0.0)
    knots.append(knots[-1])
    times.append(t_end)
    arm = PiecewisePolynomial.CubicShapePreserving(np.array(times), np.array(knots).T, zero_end_point_derivatives=True)
    h_times = [0.0, timing.approach, timing.approach + timing.close, t_end]
    h_knots = [grasp.hand_q_open, grasp.hand_q_open, grasp.hand_q_close, grasp.hand_q_close]
    hand = PiecewisePolynomial.CubicShapePreserving(np.array(h_times), np.array(h_knots).T,
                                                    zero_end_point_derivatives=True)

    builder = DiagramBuilder()
    st = builder.AddNamedSystem("station", station.diagram)
    arm_src = builder.AddNamedSystem("arm_trajectory", TrajectorySource(arm, output_derivative_order=1))
    hand_src = builder.AddNamedSystem("hand_trajectory", TrajectorySource(hand, output_derivative_order=1))
    zero_ff = builder.AddNamedSystem("hand_torque_ff_zero", ConstantVectorSource(np.zeros(16)))
    force = builder.AddNamedSystem("disturbance", DisturbanceSource(
        station.object_body.index(), np.asarray(station.grasp_object.com, float), 10.0 * station.grasp_object.mass,
        timing.grasp_total, timing.per_direction))
    builder.Connect(arm_src.get_output_port(), st.GetInputPort("iiwa_state_desired"))
    builder.Connect(hand_src.get_output_port(), st.GetInputPort("hand_state_desired"))
    builder.Connect(zero_ff.get_output_port(), st.GetInputPort("hand_torque_ff"))
    builder.Connect(force.get_output_port(), st.GetInputPort("applied_spatial_force"))
    diagram = builder.Build()

    context = diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=knots[0], hand_q=grasp.hand_q_open)
    plant, pc = station.plant, station.plant_context(context)
    hand_body = plant.GetBodyByName("hand_root", station.robot.allegro)

    def object_in_hand():
        return (hand_body.EvalPoseInWorld(pc).inverse() @ station.object_body.EvalPoseInWorld(pc)).translation()

    z0 = float(station.object_body.EvalPoseInWorld(pc).translation()[2])
    sim = Simulator(diagram, context)
    sim.set_target_realtime_rate(0)
    if station.visualizer is not None:
        station.visualizer.StartRecording(False)
    sim.Initialize()
    try:
        sim.AdvanceTo(timing.grasp_total)
    except TaskFailedError as exc:  # the simulation diverged: a failed grasp, not a crash
        return {"lifted_m": float("nan"), "held": False, "diverged": str(exc), "stable_2cm": False,
                "stable_10cm": False, "wall_s": round(time.perf_counter() - wall, 2)}
    lifted = float(station.object_body.EvalPoseInWorld(pc).translation()[2]) - z0
    out = {"lifted_m": round(lifted, 4), "held": bool(lifted >= 0.8 * lift_height)}
    if six_direction:
        ref = object_in_hand()
        worst = 0.0
        per = {}
        t = timing.grasp_total
        for name in DIRECTIONS:
            seg = 0.0
            for _ in range(10):
                t += timing.per_direction / 10
                try:
                    sim.AdvanceTo(t)
                except TaskFailedError as exc:
                    out["diverged"] = str(exc)
                    seg = float("inf")
                    break
                d = object_in_hand() - ref
                seg = max(seg, float(np.linalg.norm(d)) if np.all(np.isfinite(d)) else float("inf"))
            per[name] = round(seg, 4)
            worst = max(worst, seg)
            if "diverged" in out:
                break
        out |= {"displacement_m": per, "max_displacement_m": round(worst, 4),
                "stable_2cm": bool(out["held"] and worst < 0.02), "stable_10cm": bool(out["held"] and worst < 0.10)}
    out["wall_s"] = round(time.perf_counter() - wall, 2)
    if on_station is not None:
        on_station(station)
    return out


class DisturbanceSource:
    """Factory of the LeafSystem below (keeps pydrake imports lazy)."""

    def __new__(cls, body_index, p_BoBq_B, magnitude, t_start, per_direction):
        return _disturbance_system(body_index, p_BoBq_B, magnitude, t_start, per_direction)


def _disturbance_system(body_index, p_BoBq_B, magnitude, t_start, per_direction):
    from pydrake.common.value import AbstractValue
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.framework import LeafSystem

    class _Disturbance(LeafSystem):
        """Six-direction test force on one body.

        Output ports:
            ``applied_spatial_force``: list of ExternallyAppliedSpatialForce: ``magnitude`` (N)
            at ``p_BoBq_B`` (m, body frame) along +x, −x, +y, −y, +z, −z (world), each for
            ``per_direction`` s from ``t_start`` (s); empty list before and after.
        """

        def __init__(self):
            super().__init__()
            self.DeclareAbstractOutputPort(
                "applied_spatial_force",
                lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc)

        def _calc(self, context, output):
            k = int((context.get_time() - t_start) // per_direction)
            if context.get_time() < t_start or k >= 6:
                output.set_value([])
                return
            f = ExternallyAppliedSpatialForce()
            f.body_index = body_index
            f.p_BoBq_B = p_BoBq_B
            f.F_Bq_W = SpatialForce(np.zeros(3), magnitude * np.asarray(list(DIRECTIONS.values())[k], float))
            output.set_value([f])

    return _Disturbance()


def result_record(result: SynthesisResult, runs: int, elapsed: float, sim: dict | None = None) -> dict:
    """One JSON record per trial (the CLI's output)."""
    rec = result.to_json()
    rec |= {"runs": runs, "time_s": round(elapsed, 5), "stable": bool(result.success and result.grasp.quality > 0)}
    if sim is not None:
        rec["simulation"] = {k: v for k, v in sim.items() if not k.startswith("_")}
        rec["stable"] = rec["stable"] and bool(sim.get("stable_2cm", sim.get("held")))
    return rec
