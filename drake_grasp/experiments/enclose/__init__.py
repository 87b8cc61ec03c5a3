"""The enclose experiment: momentum of the master fingertip at first contact, in the station.

The hand is held still at the side-grasp pose
(:func:`~drake_grasp.experiments.station_check.grasp_frame`: palm beside the object,
fingers across its vertical axis, which runs along the hand frame's ``y``). For a
preshape, :func:`enclose_setup` chooses the master (index) contact, the master's start
and each slave's start from the coupling backwards, all in the hand frame H and in the
settled station (:mod:`.setups` says how). :func:`run_enclose` then drives the station
with an :class:`~drake_grasp.enclose.system.EncloseKnotPlanner` (profile
``min_momentum``, ``linear`` or ``minimum_jerk``, same duration, same start and final
configuration), steps 1 ms at a time and, at the first step where the master's distal
link touches the object, records the fingertip momentum ``m_tip |v_tip|`` (kg m/s), the
contact impulse over the next 20 ms (N s), the master's tracking error and diagnostics of
the first contact (:mod:`.run` defines each).

Definitions and results: ``docs/enclose.md`` §11.

Modules: :mod:`.params` (the experiment's numbers), :mod:`.geometry` (surface samples,
hand-object signed distances, the settled state), :mod:`.frames` (palm poses), :mod:`.aim`
(the contact at the first touch, the arrival direction), :mod:`.setups`
(:func:`enclose_setup`), :mod:`.run` (:func:`run_enclose`), :mod:`.table` (:func:`run_table`,
:func:`summarize`, :func:`format_table`, :func:`planning_times`).
"""

from drake_grasp.experiments.enclose.aim import aim_at_surface, arrival_cosine
from drake_grasp.experiments.enclose.frames import PALM_POSES, palm_frame, palm_frames, pinch_frame
from drake_grasp.experiments.enclose.geometry import HandObjectDistance, settled_state
from drake_grasp.experiments.enclose.params import (
    ARRIVAL_LENGTH,
    COLLISION_MARGIN,
    DISTAL_LINK,
    HEAD_ON,
    IMPULSE_WINDOW,
    MIN_DEPTH,
    OPEN_HAND,
    PINCH_TIP,
    SETTLE_TIME,
    SLAVE_CLEARANCE,
    SLAVE_STANDOFF,
    SLAVE_STANDOFFS,
    SQUEEZE,
    START_CLEARANCE,
)
from drake_grasp.experiments.enclose.run import EncloseTrial, build_enclose_diagram, run_enclose
from drake_grasp.experiments.enclose.setups import EncloseSetup, enclose_setup
from drake_grasp.experiments.enclose.table import format_table, planning_times, run_table, summarize

__all__ = [
    "ARRIVAL_LENGTH", "COLLISION_MARGIN", "DISTAL_LINK", "HEAD_ON", "IMPULSE_WINDOW", "MIN_DEPTH", "OPEN_HAND",
    "PALM_POSES", "PINCH_TIP", "SETTLE_TIME", "SLAVE_CLEARANCE", "SLAVE_STANDOFF", "SLAVE_STANDOFFS", "SQUEEZE",
    "START_CLEARANCE", "EncloseSetup", "EncloseTrial", "HandObjectDistance", "aim_at_surface", "arrival_cosine",
    "build_enclose_diagram", "enclose_setup", "format_table", "palm_frame", "palm_frames", "pinch_frame", "planning_times",
    "run_enclose", "run_table", "settled_state", "summarize",
]
