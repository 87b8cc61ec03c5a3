"""Executing a synthesised grasp in the station: approach along the palm normal with the
fingers open (tips 2.5 cm off the surface), close with joint targets past contact (by
default twice the planner's 1.5 cm past contact, so the effort-limited PD squeezes), lift
10 cm, then the six-direction test: an external force of 10·m (N) on the object's centre
of mass along +x, −x, +y, −y, +z, −z (world) for 2 s each, through the station's
``applied_spatial_force`` port. Success: the object's centre of mass moves less than 2 cm
in the hand frame over the whole test (10 cm reported too). Only a held object is tested,
and the test stops once the object has left the hand (docs/synthesis_sim.md).

:mod:`drake_grasp.synthesis.planning` plans the grasps.
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np

from drake_grasp.errors import InvalidInputError, TaskFailedError
from drake_grasp.synthesis.hfts_planner import GraspCandidate
from drake_grasp.synthesis.planning import object_pose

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



def execute_grasp(scenario, grasp: GraspCandidate, *, kin, timing: ExecutionTiming | None = None,
                  lift_height: float = 0.10, six_direction: bool = True, force_per_kg: float = 10.0,
                  squeeze: float = 2.0, meshcat=None, on_station=None) -> dict:
    """Approach, close, lift and (optionally) the six-direction test in the station.

    The test force is ``force_per_kg`` times the object's mass (N; the test's 10·m).
    The fingers close to ``hand_q + squeeze * (hand_q_close - hand_q)``: 1 is the planner's
    targets (1.5 cm past the contacts); the default 2 closes twice as deep, a firmer PD
    squeeze within the 0.7 N·m effort limit, which held the grasps that slipped at 1
    (docs/synthesis_sim.md).

    The test runs only with the object in the hand (lifted >= 80 % of ``lift_height``);
    it ends as soon as the object's centre of mass is ``LEAVE_DISTANCE`` (10 cm) from where
    it sat in the hand, since both thresholds have failed by then. Pushing on (or dropping)
    an object that has left the hand sends it off the table into free fall, where a
    tumbling body gains energy in the discrete integration until the state overflows (see
    docs/synthesis_sim.md); a simulation that diverges anyway is a failed trial.

    ``on_station``, if given, is called with the simulated :class:`Station` at the end
    (e.g. to save a Meshcat replay from ``station.visualizer``). With ``meshcat``, the
    replay also shows the test force as a red arrow from the object's centre of mass.

    Returns a plain JSON-able dict: ``lifted_m``, ``held``, ``approach_moved_m`` (how far
    the approach pushed the object, m), ``contacts`` (hand links touching the object when
    the test starts), per direction the largest displacement of the object's centre of
    mass in the hand frame (``displacement_m``, m; directions not reached are absent),
    ``max_displacement_m``, ``stable_2cm``, ``stable_10cm`` (None with ``six_direction``
    False), ``failure`` (None, or why the trial failed at 2 cm), ``diverged`` (only if the simulation diverged), ``wall_s``.
    """
    from pydrake.systems.analysis import Simulator

    timing = timing or ExecutionTiming()
    if grasp.arm_q is None:
        raise InvalidInputError("execute_grasp needs a grasp with arm_q (plan with arm_check)")
    wall = time.perf_counter()
    if not (np.isfinite(force_per_kg) and force_per_kg >= 0):
        raise InvalidInputError(f"force_per_kg must be finite and >= 0 (N/kg), got {force_per_kg}")
    if not (np.isfinite(squeeze) and squeeze > 0):
        raise InvalidInputError(f"squeeze must be finite and > 0, got {squeeze}")
    q_close = grasp.hand_q + squeeze * (grasp.hand_q_close - grasp.hand_q)
    diagram, station, iiwa_q0, t_end = _grasp_diagram(scenario, dc.replace(grasp, hand_q_close=q_close), kin, timing,
                                                      lift_height, six_direction, force_per_kg, meshcat)
    context = diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=iiwa_q0, hand_q=grasp.hand_q_open)
    watch = _Watch(station, context, timing, meshcat)
    sim = Simulator(diagram, context)
    sim.set_target_realtime_rate(0)
    sim.set_monitor(watch)
    if station.visualizer is not None:
        station.visualizer.StartRecording(False)
    sim.Initialize()
    out = {"lifted_m": None, "held": False, "approach_moved_m": None, "contacts": [], "displacement_m": {},
           "max_displacement_m": None, "stable_2cm": False, "stable_10cm": False, "failure": None}

    def finish(failure=None):
        out["failure"] = failure
        watch.hide_arrow(context.get_time())
        out["wall_s"] = round(time.perf_counter() - wall, 2)
        if on_station is not None:
            on_station(station)
        return out

    try:
        failure = _approach_and_lift(sim, watch, timing, lift_height, out)
        if failure is not None:
            return finish(failure)
        if not six_direction:
            out["stable_2cm"] = out["stable_10cm"] = None  # not tested
            return finish()
        watch.start_test()
        sim.AdvanceTo(t_end)
    except TaskFailedError as exc:  # the simulation diverged: a failed grasp, not a crash
        out["diverged"] = str(exc)
        watch.stop_reason = out["diverged"]
    return finish(_test_outcome(watch, out))


def _approach_and_lift(sim, watch: _Watch, timing: ExecutionTiming, lift_height: float, out: dict) -> str | None:
    """Approach, close and lift; records ``approach_moved_m``, ``lifted_m``, ``held`` and
    ``contacts`` in ``out``. Returns why the trial failed, or None if the object is held."""
    sim.AdvanceTo(timing.approach)
    out["approach_moved_m"] = round(float(np.linalg.norm(watch.com_world() - watch.com0)), 4)
    sim.AdvanceTo(timing.grasp_total)
    lifted = float(watch.com_world()[2] - watch.com0[2])
    out |= {"lifted_m": round(lifted, 4), "held": bool(lifted >= 0.8 * lift_height),
            "contacts": watch.hand_contacts()}
    if not out["held"]:
        return f"not held after the lift: the object rose {100 * lifted:.1f} cm of {100 * lift_height:.0f} cm"
    return None


def _test_outcome(watch: _Watch, out: dict) -> str | None:
    """Records the six-direction test's displacements and verdicts in ``out``; returns why
    the trial failed at 2 cm, or None."""
    worst = max(watch.per.values(), default=float("inf"))
    out |= {"displacement_m": {k: round(v, 4) for k, v in watch.per.items()},
            "max_displacement_m": round(worst, 4) if np.isfinite(worst) else None,
            "stable_2cm": bool(watch.stop_reason is None and worst < 0.02),
            "stable_10cm": bool(watch.stop_reason is None and worst < LEAVE_DISTANCE)}
    if watch.stop_reason is not None:
        return watch.stop_reason
    if not out["stable_2cm"]:
        # Displacements count from the start of the test, so the first push past 2 cm is the cause.
        k = next(k for k, d in watch.per.items() if d >= 0.02)
        return f"moved {100 * watch.per[k]:.1f} cm under the {k} push (worst {100 * worst:.1f} cm)"
    return None


LEAVE_DISTANCE = 0.10  # m: the object has left the hand (the larger reported threshold)


def _grasp_diagram(scenario, grasp, kin, timing, lift_height, six_direction, force_per_kg, meshcat):
    """The station with arm and hand trajectories and the disturbance source connected.

    Arm: IK knots along the approach (``approach_distance`` back along the palm normal to
    the grasp) and the lift, minimum-jerk spaced, shape-preserving cubic in joint space.
    Hand: open until the palm is at the grasp, then to ``hand_q_close`` over ``close``.
    Returns (diagram, station, the arm's first knot, t_end).
    """
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_grasp.station import make_station

    station = make_station(scenario=scenario, meshcat=meshcat)
    R_WO, p_WO = object_pose(scenario)
    R_WH = R_WO @ grasp.R_OH
    p_grasp = R_WO @ grasp.p_OH + p_WO
    p_pre = p_grasp - 0.08 * R_WH[:, 0]
    p_lift = p_grasp + np.array([0, 0, lift_height])
    R = RotationMatrix(R_WH)

    def ik(p, seed):
        return kin.palm_ik(RigidTransform(R, p), seed, grasp.hand_q_open)

    u = np.linspace(0, 1, 7)
    s = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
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
        station.object_body.index(), np.asarray(station.grasp_object.com, float), force_per_kg * station.grasp_object.mass,
        timing.grasp_total, timing.per_direction))
    builder.Connect(arm_src.get_output_port(), st.GetInputPort("iiwa_state_desired"))
    builder.Connect(hand_src.get_output_port(), st.GetInputPort("hand_state_desired"))
    builder.Connect(zero_ff.get_output_port(), st.GetInputPort("hand_torque_ff"))
    builder.Connect(force.get_output_port(), st.GetInputPort("applied_spatial_force"))
    return builder.Build(), station, knots[0], t_end


class _Watch:
    """Simulator monitor of the six-direction test: every ``PERIOD`` (s), the displacement
    of the object's centre of mass in the hand frame; ends the simulation once it reaches
    ``LEAVE_DISTANCE``. With Meshcat, also animates the force arrow in the recording."""

    ARROW = "/disturbance"
    PERIOD = 0.005  # a held object does not move by a centimetre and back within 5 ms

    def __init__(self, station, root_context, timing: ExecutionTiming, meshcat):
        self.station, self.root, self.timing = station, root_context, timing
        self.plant, self.pc = station.plant, station.plant_context(root_context)
        self.hand = self.plant.GetBodyByName("hand_root", station.robot.allegro)
        self.com_B = np.asarray(station.grasp_object.com, float)
        self.com0 = self.com_world()
        self.ref = None
        self.per: dict[str, float] = {}
        self.stop_reason: str | None = None
        self.meshcat = meshcat
        self._frame = -1
        self._next = 0.0
        if meshcat is not None:
            _add_arrow(meshcat, self.ARROW, length=0.12)

    def com_world(self) -> np.ndarray:
        return self.station.object_body.EvalPoseInWorld(self.pc) @ self.com_B

    def com_in_hand(self) -> np.ndarray:
        return self.hand.EvalPoseInWorld(self.pc).inverse() @ self.com_world()

    def hand_contacts(self) -> list[str]:
        """Names of the robot links in contact with the object (point contact pairs)."""
        results = self.plant.get_contact_results_output_port().Eval(self.pc)
        obj = self.station.object_body.index()
        names = set()
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            if obj in (a, b):
                other = self.plant.get_body(b if a == obj else a)
                if other.model_instance() in (self.station.robot.allegro, self.station.robot.iiwa):
                    names.add(other.name())
        return sorted(names)

    def start_test(self) -> None:
        self.ref = self.com_in_hand()

    def __call__(self, root_context):
        from pydrake.systems.framework import EventStatus

        t = root_context.get_time()
        if self.ref is None or t <= self.timing.grasp_total or t < self._next - 1e-9:
            return EventStatus.Succeeded()
        self._next = t + self.PERIOD
        k = min(int((t - self.timing.grasp_total) // self.timing.per_direction), 5)
        name = list(DIRECTIONS)[k]
        p = self.com_in_hand()
        d = float(np.linalg.norm(p - self.ref)) if np.all(np.isfinite(p)) else float("inf")
        self.per[name] = max(self.per.get(name, 0.0), d)
        if self.meshcat is not None:
            self._animate(t, k)
        if d >= LEAVE_DISTANCE:
            self.stop_reason = f"the object left the hand under the {name} push (> {100 * LEAVE_DISTANCE:.0f} cm)"
            return EventStatus.ReachedTermination(None, self.stop_reason)
        return EventStatus.Succeeded()

    def _animate(self, t: float, k: int) -> None:
        from pydrake.math import RigidTransform, RotationMatrix

        anim = self.station.visualizer.get_mutable_recording()
        frame = anim.frame(t)
        if frame == self._frame:
            return
        if self._frame < 0:
            anim.SetProperty(0, self.ARROW, "visible", False)
        self._frame = frame
        # The arrow is drawn along +z; turn it onto the push direction, its tail 6 cm out
        # from the centre of mass (outside a bottle's surface, so that it stays visible).
        u = np.asarray(list(DIRECTIONS.values())[k], float)
        R = RotationMatrix.MakeFromOneVector(u, 2)
        anim.SetTransform(frame, self.ARROW, RigidTransform(R, self.com_world() + 0.06 * u))
        anim.SetProperty(frame, self.ARROW, "visible", True)


    def hide_arrow(self, t: float) -> None:
        if self.meshcat is not None and self._frame >= 0:
            anim = self.station.visualizer.get_mutable_recording()
            anim.SetProperty(anim.frame(t) + 1, self.ARROW, "visible", False)


def _add_arrow(meshcat, path: str, length: float) -> None:
    """A red arrow along +z from the origin of ``path`` (hidden until animated)."""
    from pydrake.geometry import Cylinder, MeshcatCone, Rgba
    from pydrake.math import RigidTransform

    from pydrake.math import RollPitchYaw

    red = Rgba(0.9, 0.1, 0.1, 1.0)
    head = 0.3 * length
    meshcat.SetObject(f"{path}/shaft", Cylinder(0.004, length - head), red)
    meshcat.SetTransform(f"{path}/shaft", RigidTransform([0, 0, (length - head) / 2]))
    # MeshcatCone's apex is at its origin and it opens along +z: flip it so the apex leads.
    meshcat.SetObject(f"{path}/head", MeshcatCone(head, 0.012, 0.012), red)
    meshcat.SetTransform(f"{path}/head", RigidTransform(RollPitchYaw(np.pi, 0, 0), [0, 0, length]))
    meshcat.SetProperty(path, "visible", False)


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
