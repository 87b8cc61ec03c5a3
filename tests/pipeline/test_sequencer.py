"""The phase sequencer's switching logic: the pure step, and the system with FixValue."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from drake_grasp.errors import InvalidInputError
from drake_grasp.pipeline import PHASES, PhaseSequencer, PipelineTiming, SequencerConfig, SequencerState, sequencer_step
from drake_grasp.pipeline.sequencer import APPROACH, DONE, ENCLOSE, FAILED, GRIP, HOLD, LIFT, REACH

TIMING = PipelineTiming()
CFG = SequencerConfig(timing=TIMING)
AT_PRE = (0.002, 0.01)  # m, rad: inside the arrival tolerances
FAR = (0.2, 0.5)


def run(s, t0, t1, **inputs):
    inputs = {"palm_error": FAR, "supervisor_phase": 0, "object_rise": 0.0} | inputs
    for t in np.arange(t0, t1 + 1e-9, 0.01):
        s = sequencer_step(s, CFG, round(float(t), 4), **inputs)
    return s


def test_every_phase_in_order_with_reasons():
    s = run(SequencerState(), 0.0, 0.5)
    assert s.phase == REACH
    s = run(s, 0.5, 0.5 + TIMING.arrive_dwell + 0.01, palm_error=AT_PRE)
    assert s.phase == APPROACH and "pre-grasp reached" in s.log[-1][3]
    s = run(s, 1.0, 1.0 + TIMING.approach + TIMING.approach_settle, palm_error=AT_PRE)
    assert s.phase == ENCLOSE
    s = run(s, 3.0, 3.0 + TIMING.enclose + TIMING.enclose_settle)
    assert s.phase == GRIP
    s = run(s, 4.0, 4.3, supervisor_phase=1)  # the supervisor still closing
    assert s.phase == GRIP
    s = run(s, 4.3, 4.3 + TIMING.grip_settle + 0.01, supervisor_phase=2)
    assert s.phase == LIFT and np.isfinite(s.lift_start)
    s = run(s, 5.0, 5.0 + TIMING.lift, supervisor_phase=2, object_rise=0.05)
    assert s.phase == HOLD and s.hold_start > s.lift_start
    s = run(s, 6.1, 6.1 + TIMING.hold, supervisor_phase=3, object_rise=0.1)
    assert s.phase == DONE
    assert [e[2] for e in s.log] == ["approach", "enclose", "grip", "lift", "hold", "done"]
    assert all(a[0] < b[0] for a, b in zip(s.log, s.log[1:]))


def test_arrival_needs_the_dwell_without_a_break():
    s = run(SequencerState(), 0.0, 0.1, palm_error=AT_PRE)
    s = run(s, 0.11, 0.12, palm_error=FAR)  # left the tolerance: the dwell starts again
    s = run(s, 0.13, 0.13 + TIMING.arrive_dwell - 0.02, palm_error=AT_PRE)
    assert s.phase == REACH
    s = run(s, 0.32, 0.36, palm_error=AT_PRE)
    assert s.phase == APPROACH


def test_approach_must_end_at_the_grasp_pose():
    start = SequencerState(phase=APPROACH, phase_start=0.0)
    wait = TIMING.approach + TIMING.approach_settle
    s = run(start, 0.0, wait + 0.5, grasp_error=0.03)  # held back: waits
    assert s.phase == APPROACH
    s = run(s, wait + 0.51, wait + 1.0, grasp_error=0.03)
    assert s.phase == FAILED and "from the grasp pose" in s.log[-1][3]
    s = run(start, 0.0, wait, grasp_error=0.004)
    assert s.phase == ENCLOSE


def test_reach_timeout_is_a_failure():
    s = run(SequencerState(), 0.0, TIMING.reach_timeout)
    assert s.phase == FAILED and s.log[-1][3].startswith("unreachable")


def test_sinking_object_during_the_hold_is_a_drop():
    s = SequencerState(phase=HOLD, phase_start=5.0)
    s = run(s, 5.0, 5.2, supervisor_phase=2, object_rise=0.09)
    assert s.phase == HOLD
    s = run(s, 5.21, 5.22, supervisor_phase=2, object_rise=0.01)
    assert s.phase == FAILED and s.log[-1][3].startswith("dropped")


def test_grip_fails_when_the_supervisor_never_holds():
    s = run(SequencerState(phase=GRIP, phase_start=0.0), 0.0, TIMING.close + 1.01, supervisor_phase=1)
    assert s.phase == FAILED


def test_step_is_pure():
    s = SequencerState()
    sequencer_step(s, CFG, 10.0, palm_error=FAR, supervisor_phase=0, object_rise=0.0)
    assert s.phase == REACH and s.log == []


def _system():
    X_pre = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.5, 0.0, 0.2])
    seq = PhaseSequencer(X_pre, [0.1, 0.0, 0.1], SequencerConfig(timing=PipelineTiming(reach_timeout=1.0)))
    ctx = seq.CreateDefaultContext()
    seq.GetInputPort("supervisor_phase").FixValue(ctx, np.zeros(3))
    seq.GetInputPort("object_state").FixValue(ctx, np.r_[1.0, np.zeros(5), 0.0001, np.zeros(6)])
    return seq, ctx, X_pre


def test_system_switches_and_logs_on_its_ports():
    seq, ctx, X_pre = _system()
    seq.GetInputPort("palm_pose_measured").FixValue(ctx, X_pre)
    sim = Simulator(seq, ctx)
    sim.AdvanceTo(0.1)
    assert seq.GetOutputPort("phase").Eval(ctx)[0] == REACH
    sim.AdvanceTo(0.3)
    phase = seq.GetOutputPort("phase").Eval(ctx)
    assert PHASES[int(phase[0])] == "approach" and phase[1] == pytest.approx(0.2)
    log = seq.GetOutputPort("phase_log").Eval(ctx)
    assert [(e[1], e[2]) for e in log] == [("reach", "approach")]


def test_system_times_out_far_from_the_pregrasp():
    seq, ctx, X_pre = _system()
    seq.GetInputPort("palm_pose_measured").FixValue(ctx, RigidTransform([0.5, 0.3, 0.2]))
    Simulator(seq, ctx).AdvanceTo(1.2)
    assert seq.GetOutputPort("phase").Eval(ctx)[0] == FAILED
    assert "unreachable" in seq.GetOutputPort("phase_log").Eval(ctx)[-1][3]


def test_system_refuses_nan_pose():
    seq, ctx, _ = _system()
    bad = RigidTransform()
    bad.set_translation([np.nan, 0, 0])
    seq.GetInputPort("palm_pose_measured").FixValue(ctx, bad)
    with pytest.raises((InvalidInputError, RuntimeError), match="NaN"):
        Simulator(seq, ctx).AdvanceTo(0.05)


@pytest.mark.parametrize("change", [{"turn_duration": float("nan")}, {"turn_duration": -1.0},
                                    {"turn_settle": float("inf")}, {"turn_settle": -0.1}])
def test_a_bad_turn_time_is_refused_not_a_phase_that_never_ends(change):
    X_pre = RigidTransform([0.5, 0.0, 0.2])
    with pytest.raises(InvalidInputError, match="turn_"):
        PhaseSequencer(X_pre, [0.1, 0.0, 0.1], SequencerConfig(timing=TIMING, **change))
