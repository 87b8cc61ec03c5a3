"""The enclose experiment: momentum of the master fingertip at first contact, in the station.

The hand is held still at the demo's side-grasp pose (:func:`~.demo.grasp_frame`: palm
beside the object, fingers across its vertical axis, which runs along the hand frame's
``y``). For a preshape the setup (:func:`enclose_setup`) chooses, all in the hand frame H
and in the *settled* station (:func:`settled_state`):

* **the master (index) contact**: first the fingertip-sphere centre touching the object's
  surface at the angle ``phi`` about the object's axis (in H's x-z plane) whose contact
  configuration leaves the master's other links clearest of the object; then
  :func:`aim_at_surface` moves it to ``SQUEEZE`` past the first point at which the planned
  path's master geometry meets the object (Drake signed distance), so the touch comes at
  the end of the path;
* **the master start**: the contact configuration opened toward the demo's open hand
  until the fingertip is ``approach`` from its contact;
* **each slave's start**, from the coupling backwards: the slave's own target stops a
  standoff outside the object (middle, ring: the same ``phi``; thumb: round the object
  from ``phi + pi``) when the master arrives, ``x_i0 = x_if - P_i (p_d(q_mf) - p_d(q_m0))``;
  fingers that take no part are moved clear of the object;
* accepted only if nothing but the master comes near the object along the planned path,
  every geometry starts clear of it and no two fingers collide (:func:`enclose_setup`).

The run (:func:`run_enclose`) starts from the settled state, drives the station with an
:class:`EncloseKnotPlanner` (profile ``min_momentum``, ``linear`` or ``minimum_jerk``, same
duration, same start and final configuration), steps 1 ms at a time and, at the first
step where ``contact_results`` shows the master's distal link (``link_3``) touching the
object, records:

* ``momentum`` = ``m_tip |v_tip|`` (kg m/s): ``v_tip`` the velocity of the index
  fingertip-sphere centre relative to the hand at the step before, from the plant state;
  ``m_tip`` the mass of the distal link ``link_3`` (0.0264 kg; not the finger's effective
  mass, which depends on the configuration — the ratios between profiles do not);
* ``impulse`` (N s): the integral of the magnitude of the net contact force between
  ``link_3`` and the object over the first 20 ms after the touch;
* the master joints' tracking error (desired minus measured) up to the touch;
* diagnostics: the first hand-object contact (time, bodies), the object's displacement
  and the palm's drift up to the touch, the planned master path left at the touch.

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
