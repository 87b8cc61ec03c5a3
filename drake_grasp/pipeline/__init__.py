"""The chained pipeline: reach, approach, enclose, grip, lift and hold in ONE Drake diagram.

Every phase's LeafSystem (reach perception and field, diff IK, enclose planner, tactile
sensor, impedance controller, supervisor, GMM estimator, gaiting planner) is wired to the
one station ``MultibodyPlant``; :class:`~.sequencer.PhaseSequencer` holds the phase in
its abstract state and logs every switch (a large palm turn is made first in joint space,
:mod:`~.turn`); :func:`~.builder.build_pipeline_diagram`
builds it and :func:`~.run.run_pipeline` runs it in one Simulator (docs/pipeline.md).
"""

from drake_grasp.pipeline.builder import PipelineDiagram, build_pipeline_diagram
from drake_grasp.pipeline.grasps import GRASPS, GraspChoice, choose_grasp, fingertip_choice, hfts_choice
from drake_grasp.pipeline.commands import HandCommandSelector, PalmCommand, PhaseAtLeast, PhaseWindow, palm_command
from drake_grasp.pipeline.enclose import FingertipContacts, fingertip_contacts
from drake_grasp.pipeline.grip import close_step, grip_supervisor
from drake_grasp.pipeline.run import PipelineResult, run_pipeline
from drake_grasp.pipeline.scenario import PipelineScenario, PipelineTiming, load_pipeline_scenario
from drake_grasp.pipeline.sequencer import PHASES, PhaseSequencer, SequencerConfig, SequencerState, sequencer_step
from drake_grasp.pipeline.turn import JointMove, plan_joint_move, plan_turn

__all__ = [
    "PHASES", "FingertipContacts", "HandCommandSelector", "JointMove", "plan_joint_move", "plan_turn", "PalmCommand", "PhaseAtLeast", "PhaseWindow", "PhaseSequencer",
    "PipelineDiagram", "PipelineResult", "PipelineScenario",
    "PipelineTiming", "SequencerConfig", "SequencerState", "build_pipeline_diagram", "close_step", "grip_supervisor",
    "fingertip_contacts", "GRASPS", "GraspChoice", "choose_grasp", "fingertip_choice", "hfts_choice", "load_pipeline_scenario", "palm_command", "run_pipeline", "sequencer_step",
]
