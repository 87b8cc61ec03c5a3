"""The adaptation supervisor's phase machine (HFTS §IV–V), one pure sample at a time.

Phases (:data:`~drake_grasp.adaptation.supervisor_config.PHASES`) and their switches:

* ``approach``: the hand holds its preshape while the arm moves in.
* ``close`` (from ``close_start``, or :func:`close_step` from a measured hand): position
  control to contact. Each of thumb, index and middle closes toward its targets and stops
  (its joints frozen) once its tactile array feels ``contact_force`` N. When all three
  touch, or ``close_duration`` + 0.2 s has passed, →
* ``hold``: impedance control with K0, rest lengths ℓ = L − squeeze depth and the grasp
  centre held where it was on entering hold. The estimator's decision then drives the
  switches: ``stable`` (for ``stable_time``) → ``hold``; ``adapt`` → ``adapt`` (K moves
  toward E[K | L, S], rate-limited, bounded by the impedance controller's
  ``max_stiffness``, never softer while unstable); ``gait`` → a plan request, and once
  force adaptation is exhausted (max K ≥ ``gait_when_stiffness`` × the bound; HFTS §V:
  gaiting "when stiffness adaptation is not enough") and the planner answers → ``gait``
  (:mod:`~drake_grasp.adaptation.gait_phase`), after ``gait_refractory`` s since the last.
* ``safe_hold``: a fingertip's tactile array is invalid (dropout/NaN). K and ℓ freeze,
  no adaptation, no gaiting, until all arrays are valid for ``recover_time`` s.

**Escalation** (``escalate``, our addition): E[K | L, S] is anchored to the current K (the
tactile normal force is about K × squeeze depth), so when the estimator still reports an
unstable grasp ``escalate_after`` s after K has reached E[K | L, S], K keeps rising in
proportion, the largest component at ``stiffness_rate``, up to the bound.

Decisions count only from ``monitor_start`` (absolute time) and ``monitor_delay`` s after
entering ``hold``. Every switch is appended to the log as (t, from, to, reason).
"""

from __future__ import annotations

import copy

import numpy as np

from drake_grasp.adaptation.gait_phase import (end_gait, gait_step, proactive_window, restore_stiffness, start_gait,
                                               two_fingers_hold)
from drake_grasp.adaptation.grasp import HAND_CLOSED, HAND_PRESHAPE
from drake_grasp.adaptation.impedance import ImpedanceParams
from drake_grasp.adaptation.stability_model import ADAPT, GAIT, STABLE
from drake_grasp.adaptation.supervisor_config import (ADAPTING, APPROACH, CLOSE, GAITING, HOLD, SAFE_HOLD,
                                                      SupervisorConfig)
from drake_grasp.adaptation.supervisor_state import SupervisorState, centre_command, request_plan, switch_phase
from drake_grasp.models.allegro import GRASP_JOINT_SLICES

__all__ = ["close_step", "close_to_contact", "step"]

HELD_JOINTS = np.array([0, 4, 12, 13])  # index/middle abduction, thumb rotation and abduction
DEFAULT_IMPEDANCE = ImpedanceParams()


def close_to_contact(s: SupervisorState, cfg: SupervisorConfig, t: float, *, t0: float, q_from, q_closed, hand_q,
                     tip_force, rest_length, fingertips) -> None:
    """Position control to contact, one sample (updates ``s`` in place): unfrozen fingers
    move from ``q_from`` toward ``q_closed`` (16, rad) on a minimum-jerk profile over
    ``cfg.close_duration`` from ``t0``; a finger whose tactile sum exceeds
    ``cfg.contact_force`` keeps its measured joints. With all three touching, or
    ``close_duration + 0.2`` s after ``t0``, the hold begins (K0, ℓ = L − squeeze depth,
    the grasp centre at the fingertips' centroid)."""
    u = np.clip((t - t0) / cfg.close_duration, 0.0, 1.0)
    u = 10 * u**3 - 15 * u**4 + 6 * u**5
    q_from, q_closed = np.asarray(q_from, float), np.asarray(q_closed, float)
    for f, joints in enumerate(GRASP_JOINT_SLICES):
        if not s.frozen[f]:
            if tip_force[f] > cfg.contact_force:
                s.frozen[f] = True
                s.q_target[joints] = hand_q[joints]
            else:
                s.q_target[joints] = q_from[joints] + u * (q_closed[joints] - q_from[joints])
    if s.frozen.all() or t >= t0 + cfg.close_duration + 0.2:
        s.stiffness = np.asarray(cfg.stiffness, float).copy()
        s.rest_length = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
        s.centre = centre_command(fingertips)
        s.hold_since = t
        switch_phase(s, t, HOLD, "contact on all three fingertips" if s.frozen.all() else "close timeout")


def close_step(s: SupervisorState, cfg: SupervisorConfig, t: float, *, t0: float, q_from, hand_q, tip_force,
               rest_length, fingertips, q_closed=HAND_CLOSED) -> SupervisorState:
    """One sample of position control to contact from ``q_from`` (measured at ``t0``), pure.

    Unfrozen fingers move toward ``q_closed`` (default the scripted grasp's ``HAND_CLOSED``;
    an HFTS grasp's closing targets) along a minimum-jerk profile over
    ``cfg.close_duration``; the hold begins as in :func:`close_to_contact`. From
    ``approach`` the first sample switches to ``close`` (the pipeline's grip)."""
    s = copy.deepcopy(s)
    if s.phase == APPROACH:
        s.q_target = np.asarray(hand_q, float).copy()
        switch_phase(s, t, CLOSE, "grip: close to contact from the enclosed hand")
    close_to_contact(s, cfg, t, t0=t0, q_from=q_from, q_closed=q_closed, hand_q=hand_q, tip_force=tip_force,
                     rest_length=rest_length, fingertips=fingertips)
    return s


def _follow_measured_joints(s: SupervisorState, hand_q) -> None:
    """The flexion joints of the three grasping fingers follow their measured positions (the
    in-plant PD only damps them); the abduction joints and the thumb's base keep their
    contact values (J^T F leaves them unconstrained, and they would drift), except on a
    gaiting finger; the ring finger keeps its preshape."""
    gaiting = int(s.gait[0]) if s.phase == GAITING else -1
    for f, joints in enumerate(GRASP_JOINT_SLICES):
        follow = np.arange(joints.start, joints.stop)
        if f != gaiting:
            follow = follow[~np.isin(follow, HELD_JOINTS)]
        s.q_target[follow] = hand_q[follow]


def _enter_safe_hold(s: SupervisorState, cfg: SupervisorConfig, t: float, rest_length) -> None:
    """A tactile array is invalid: cancel any gait and freeze K and ℓ (``safe_hold``)."""
    s.valid_since = np.inf
    if s.phase == SAFE_HOLD:
        return
    if s.phase == GAITING:
        s.rest_length = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
        restore_stiffness(s)
        s.gait_end = t  # the refractory time after a gait holds for a cancelled one too
    if s.proactive == 1:
        s.proactive = 2  # a cancelled proactive gait is not retried
    elif s.proactive == 0:
        s.proactive_request = 0  # a plan asked for before the dropout is stale: ask again afterwards
    s.gait[:] = (-1, 0, 0, 0)
    s.gait_plan[:] = (-1, 0, 0, 0)
    switch_phase(s, t, SAFE_HOLD, "tactile invalid")


def _recovered(s: SupervisorState, cfg: SupervisorConfig, t: float, fingertips) -> bool:
    """In ``safe_hold``: back to ``hold`` once the arrays have been valid ``recover_time`` s."""
    if not np.isfinite(s.valid_since):
        s.valid_since = t
    if t - s.valid_since < cfg.recover_time:
        return False
    s.hold_since = t
    if s.centre[0] < 0.5:  # kept otherwise: re-taking it at the sagged centroid drops the load
        s.centre = centre_command(fingertips)
    switch_phase(s, t, HOLD, "tactile valid again")
    return True


def _without_estimate(s: SupervisorState, cfg: SupervisorConfig, t: float, fingertips, rest_length) -> None:
    """No estimate this sample: keep what we do, but a gait still ends on time, and without estimates."""
    if s.phase == GAITING:
        s.fallen_since = min(s.fallen_since, t)
        if t - s.fallen_since >= cfg.gait_abort_time:
            end_gait(s, cfg, t, rest_length, "aborted: no stability estimate")
        elif t - s.phase_start > cfg.gait_timeout + cfg.gait_pregrip:
            end_gait(s, cfg, t, rest_length, "timeout")


def step(s: SupervisorState, cfg: SupervisorConfig, t: float, *, hand_q, tip_force, tactile_valid, rest_length,
         stability, estimate, plan, fingertips, dt: float,
         impedance: ImpedanceParams = DEFAULT_IMPEDANCE) -> SupervisorState:
    """One supervisor sample (pure: returns a new state). Inputs as the system's ports;
    ``tip_force`` (3, N) is the tactile sum per fingertip, ``estimate`` (6) is
    (E[K | L, S] (N/m), L* (m)) from the estimator; ``impedance`` gives the controller's
    ``max_stiffness`` (K's bound) and ``centre_stiffness`` (the load estimate)."""
    s = copy.deepcopy(s)
    if s.phase == APPROACH:
        if t >= cfg.close_start:
            switch_phase(s, t, CLOSE, "close_start")
        return s
    if s.phase == CLOSE:
        close_to_contact(s, cfg, t, t0=cfg.close_start, q_from=HAND_PRESHAPE, q_closed=HAND_CLOSED, hand_q=hand_q,
                         tip_force=tip_force, rest_length=rest_length, fingertips=fingertips)
        return s
    _follow_measured_joints(s, hand_q)
    if not bool(np.all(np.asarray(tactile_valid) > 0.5)):
        _enter_safe_hold(s, cfg, t, rest_length)
        return s
    # The object is rigid, so L only drifts when the grasp itself changes (rolling, creep);
    # re-anchoring ℓ keeps the squeeze at about K * depth instead of letting it fade.
    if s.phase != GAITING:
        target = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
        if np.max(np.abs(target - s.rest_length)) > cfg.reanchor:
            s.rest_length = target
    if s.phase == SAFE_HOLD and not _recovered(s, cfg, t, fingertips):
        return s
    if cfg.adaptation == "none" or t - s.hold_since < cfg.monitor_delay or t < cfg.monitor_start:
        return s
    decision = int(stability[3])
    if decision not in (STABLE, ADAPT, GAIT):
        _without_estimate(s, cfg, t, fingertips, rest_length)
        return s
    if decision == GAIT and (cfg.adaptation == "force" or not cfg.gait_reactive):
        decision = ADAPT
    tips = np.asarray(fingertips, float).reshape(3, 3)
    if s.phase == GAITING:
        return gait_step(s, cfg, t, decision=decision, stability=stability, estimate=estimate, plan=plan,
                         tips=tips, rest_length=rest_length, tip_force=tip_force)
    if s.proactive == 0 and np.isfinite(cfg.gait_proactive) and cfg.adaptation == "gait" \
            and t >= cfg.monitor_start + cfg.gait_proactive:
        if proactive_window(s, cfg, impedance, t, plan=plan, tips=tips, stability=stability, estimate=estimate,
                            rest_length=rest_length, tip_force=tip_force):
            return s
    if decision == STABLE:
        s.stable_since = min(s.stable_since, t)
        s.at_goal_since = np.inf
        if s.phase == ADAPTING and t - s.stable_since >= cfg.stable_time:
            switch_phase(s, t, HOLD, "stable")
        return s
    s.stable_since = np.inf
    _adapt_force(s, cfg, impedance, t, dt, estimate)
    if s.phase != ADAPTING:
        switch_phase(s, t, ADAPTING, "unstable: adapt force" if decision == ADAPT else "unstable: request gait")
    if decision == GAIT:
        _request_or_start_gait(s, cfg, impedance, t, plan=plan, tips=tips, stability=stability, estimate=estimate,
                               rest_length=rest_length, tip_force=tip_force)
    return s


def _force_exhausted(s: SupervisorState, cfg: SupervisorConfig, imp: ImpedanceParams) -> bool:
    return bool(np.max(s.stiffness) >= cfg.gait_when_stiffness * imp.max_stiffness - 1e-9)


def _adapt_force(s: SupervisorState, cfg: SupervisorConfig, imp: ImpedanceParams, t: float, dt: float,
                 estimate) -> None:
    """Unstable: K toward E[K | L, S] at ``stiffness_rate``, bounded, never softer (far from
    every component the regression extrapolates: it drove K to its floor and dropped the jug);
    escalation past E[K | L, S] (module docstring)."""
    K_goal = np.clip(np.maximum(np.asarray(estimate[:3], float), s.stiffness), cfg.min_stiffness,
                     imp.max_stiffness)
    if np.all(K_goal - s.stiffness <= cfg.stiffness_rate * dt):  # K has reached E[K | L, S]
        s.at_goal_since = min(s.at_goal_since, t)
        if cfg.escalate and t - s.at_goal_since >= cfg.escalate_after:
            # in proportion (K's shape is the model's), the largest component at stiffness_rate and
            # no further than the bound: clipping each component at the bound drove spray to
            # K = (1000, 1000, 1000) N/m.
            top = np.max(s.stiffness)
            K_goal = s.stiffness * min(1.0 + cfg.stiffness_rate * dt / top, max(imp.max_stiffness / top, 1.0))
    else:
        s.at_goal_since = np.inf
    dK = np.clip(K_goal - s.stiffness, -cfg.stiffness_rate * dt, cfg.stiffness_rate * dt)
    s.stiffness = s.stiffness + dK


def _request_or_start_gait(s: SupervisorState, cfg: SupervisorConfig, imp: ImpedanceParams, t: float, *, plan, tips,
                           stability, estimate, rest_length, tip_force) -> None:
    """A gaiting decision with force adaptation exhausted: start the answered plan (if the two
    other fingertips can carry the load), or ask again after ``gait_cooldown``."""
    if not (t - s.gait_end >= cfg.gait_refractory and _force_exhausted(s, cfg, imp)):
        return
    answered = int(plan[0]) == s.request_id and s.request_id > 0 and s.request_id != s.refused_id
    if answered and int(plan[1]) in (1, 2) and not two_fingers_hold(s, cfg, imp, int(plan[1]), tips, tip_force):
        s.refused_id = s.request_id  # no gait from this plan; ask again after the cooldown
        s.log.append((round(t, 4), "adapt", "adapt", "gait refused: load too high for two fingertips"))
    elif answered and int(plan[1]) in (1, 2) and t - s.last_request < 1.0 and s.last_request > s.gait_end:
        start_gait(s, cfg, t, plan, tips, stability, rest_length)
        s.gaits += 1
        switch_phase(s, t, GAITING, "gait " + ("index" if int(plan[1]) == 1 else "middle"))
    elif t - s.last_request > cfg.gait_cooldown:
        request_plan(s, t, estimate)
