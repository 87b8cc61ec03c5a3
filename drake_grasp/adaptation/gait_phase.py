"""The supervisor's ``gait`` phase (HFTS §V-A), pure functions on a
:class:`~drake_grasp.adaptation.supervisor_state.SupervisorState`.

A gait relocates fingertip f (1 index, 2 middle) to the planner's p̂ (m, hand frame H):
first ``gait_pregrip`` s in which the two other fingertips squeeze ``gait_extra_squeeze``
deeper, then the gait spring toward p̂ (``gait_target``), until the tip is within
``gait_tolerance`` of p̂ ("reached"), the grasp is stable again, ``gait_timeout``, or the
stability score has stayed ``gait_abort_drop`` below its value at the gait's start for
``gait_abort_time`` s ("aborted"); then ℓ is re-measured → ``hold``. While a tip gaits:

* the grasp-centre reference moves with a third of its displacement (the centre spring
  holds the object and would otherwise pull all three tips back against the gait);
* with ``gait_isotropic`` K is max(K) on every axis (the two tips left carry the grasp
  off the index-thumb axis); the pre-gait K comes back when the gait ends;
* a plan for the other fingertip switches the gait to it, one for the same tip redirects it.

``gait_lift`` > 0: the spring's anchor follows :func:`lifted_target` over ``gait_transit``
s, and past the path's peak the tip's first touch after it has let go ends the gait
("placed"). ``gait_proactive`` (finite): one *proactive* gait, asked for from
``monitor_start`` + ``gait_proactive`` for ``gait_proactive_window`` s while the object is
still light; it is ended neither by "stable" nor by the score's fall, and not redirected.
A gait starts only when the two other fingertips can carry the load (:func:`two_fingers_hold`);
a switch of fingertip is not checked (the old tip is lifted: its tactile sum says nothing).
"""

from __future__ import annotations

import numpy as np

from drake_grasp.adaptation.impedance import ImpedanceParams
from drake_grasp.adaptation.stability_model import ADAPT, GAIT, STABLE
from drake_grasp.adaptation.supervisor_config import GAITING, HOLD, PHASES, SupervisorConfig
from drake_grasp.adaptation.supervisor_state import SupervisorState, request_plan, switch_phase

__all__ = ["end_gait", "gait_goal", "gait_step", "grasp_stiffness", "lifted_target", "proactive_window",
           "restore_stiffness", "start_gait", "two_fingers_hold"]


def two_fingers_hold(s: SupervisorState, cfg: SupervisorConfig, imp: ImpedanceParams, finger: int, tips,
                     tip_force) -> bool:
    """Whether the fingertips other than ``finger`` can carry the load alone.

    The load is estimated from the grasp-centre spring, which carries the object: its
    force is 3 k_c (c - o), o the fingertips' centroid (quasi-static; k_c the impedance
    controller's ``centre_stiffness``). The two fingertips hold at most μ (N_a + N_b), N
    from their tactile sums, with μ = ``gait_friction``."""
    if s.centre[0] < 0.5:
        return True  # no centre reference: no load estimate, do not block
    load = 3.0 * imp.centre_stiffness * np.linalg.norm(s.centre[1:] - np.asarray(tips).mean(axis=0))
    others = [i for i in range(3) if i != finger]
    return bool(load <= cfg.gait_friction * float(np.sum(np.asarray(tip_force)[others])))


def lifted_target(tip0, p_hat, origin, lift: float, u: float) -> np.ndarray:
    """The gait spring's anchor on a lifted path (``gait_lift``), m, frame of the inputs.

    Around the fingertips' centroid ``origin`` (inside the object) the path turns from the old
    location's direction to p̂'s (normalised blend) while its distance from ``origin`` blends
    from the old one to p̂'s, plus ``lift · sin(π σ)``; σ = 10u³ − 15u⁴ + 6u⁵ (minimum-jerk
    timing) at progress ``u`` (0 … 1, clipped). So it starts at the old contact, stays about
    ``lift`` outside a round surface through the two points half way (a straight line between
    them would cut 3.4 mm into a 35 mm radius over a 30 mm move) and meets p̂ from outside: the
    tip leaves and meets the surface instead of being pulled along (and into) it, which dragged
    the object. A point at ``origin`` or directions more than ~154° apart (cos < −0.9) give the
    straight line for the whole path; a non-finite input gives p̂ (the plain gait spring)."""
    tip0, p_hat, origin = (np.asarray(v, float) for v in (tip0, p_hat, origin))
    if not (np.all(np.isfinite(tip0)) and np.all(np.isfinite(origin)) and np.isfinite(lift) and np.isfinite(u)):
        return p_hat.copy()  # no path to follow: the plain gait spring toward p̂
    u = float(np.clip(u, 0.0, 1.0))
    sigma = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    d0, d1 = tip0 - origin, p_hat - origin
    r0, r1 = np.linalg.norm(d0), np.linalg.norm(d1)
    if min(r0, r1) < 1e-9 or float(d0 @ d1) < -0.9 * r0 * r1:  # decided once per path: no flip half way
        return tip0 + sigma * (p_hat - tip0)
    blend = (1.0 - sigma) * d0 / r0 + sigma * d1 / r1
    return origin + ((1.0 - sigma) * r0 + sigma * r1 + lift * np.sin(np.pi * sigma)) * blend / np.linalg.norm(blend)


def start_gait(s: SupervisorState, cfg: SupervisorConfig, t: float, plan, tips, stability, rest_length) -> None:
    """Begins (or switches to) gaiting fingertip plan[1] toward plan[2:5]: the other two
    squeeze deeper, the gait spring waits ``gait_pregrip`` s (module docstring)."""
    f = int(plan[1])
    previous = int(s.gait_plan[0]) if s.phase == GAITING else -1
    if cfg.gait_isotropic:
        if not np.all(np.isfinite(s.stiffness_before_gait)):  # not on a switch of fingertip: K is already isotropic
            s.stiffness_before_gait = s.stiffness.copy()
        s.stiffness = np.full(3, np.max(s.stiffness_before_gait))
    s.gait_plan[:] = plan[1:5]
    s.gait_tip0 = tips[f].copy()
    s.gait_centre0 = s.centre[1:].copy()
    if previous not in (1, 2):  # on a switch the old tip is lifted: the centroid from the gait's start stays
        s.gait_origin0 = np.asarray(tips, float).mean(axis=0)
    s.gait_path_from, s.gait_path_t0, s.gait_left = tips[f].copy(), t + cfg.gait_pregrip, False
    s.gait_ll0 = float(stability[0])
    s.fallen_since = np.inf
    s.gait[:] = (-1, 0, 0, 0) if cfg.gait_pregrip > 0 else s.gait_plan
    if cfg.gait_pregrip <= 0 and cfg.gait_lift > 0:
        s.gait[1:] = tips[f]  # the lifted path starts at the tip, not with a pull straight at p̂
    ell = np.maximum(np.asarray(rest_length, float) - cfg.squeeze_depth, 0.005)
    others = [i for i in range(3) if i != f]
    ell[others] = np.maximum(ell[others] - cfg.gait_extra_squeeze, 0.005)
    s.rest_length = ell


def gait_goal(s: SupervisorState) -> np.ndarray:
    """(finger, p̂) of the engaged gait (the ``gait_goal`` port); finger -1 when none is engaged."""
    return np.r_[s.gait_plan[0] if s.gait[0] >= 0 else -1.0, s.gait_plan[1:]]


def grasp_stiffness(s: SupervisorState) -> np.ndarray:
    """The grasp's K (the ``grasp_stiffness`` port): the pre-gait K during an isotropic gait."""
    return (s.stiffness_before_gait if np.all(np.isfinite(s.stiffness_before_gait)) else s.stiffness).copy()


def restore_stiffness(s: SupervisorState) -> None:
    """K as it was before the gait (``gait_isotropic``), once the gait ends or is cancelled."""
    if np.all(np.isfinite(s.stiffness_before_gait)):
        s.stiffness = s.stiffness_before_gait.copy()
        s.stiffness_before_gait = np.full(3, np.nan)


def end_gait(s: SupervisorState, cfg: SupervisorConfig, t: float, rest_length, reason: str) -> None:
    """Ends the gait at ``t``: K restored, no gait spring, ℓ re-measured → ``hold``."""
    restore_stiffness(s)
    s.gait[:] = (-1, 0, 0, 0)
    s.gait_plan[:] = (-1, 0, 0, 0)
    s.rest_length = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
    # The centre reference keeps what it followed (a third of the gaiting tip's move), not
    # the centroid now: the centroid sags under the load (m g / (3 k_c), 4 mm at 0.5 kg),
    # and re-taking it there dropped the centre spring's preload and the object with it.
    s.hold_since = t
    s.gait_end = t
    s.at_goal_since = np.inf
    if s.proactive == 1:
        s.proactive = 2
    switch_phase(s, t, HOLD, reason)


def _follow_plan(s: SupervisorState, cfg: SupervisorConfig, t: float, plan, tips, stability, rest_length) -> None:
    """An answer to the current request: switch to the other fingertip or redirect this one."""
    f = int(s.gait_plan[0])
    if int(plan[0]) == s.request_id and int(plan[1]) in (1, 2) and not np.allclose(plan[1:5], s.gait_plan):
        if int(plan[1]) != f:  # stop this gait and start one with the other fingertip
            s.log.append((round(t, 4), "gait", "gait", f"switch finger {f} -> {int(plan[1])}"))
            start_gait(s, cfg, t, plan, tips, stability, rest_length)
            s.phase_start = t
        else:  # redirect the same fingertip
            s.gait_plan[:] = plan[1:5]
            if s.gait[0] >= 0:
                if cfg.gait_lift > 0:  # a new lifted path from where the anchor is now
                    s.gait_path_from, s.gait_path_t0 = s.gait[1:].copy(), t
                s.gait[:] = s.gait_plan


def gait_step(s: SupervisorState, cfg: SupervisorConfig, t: float, *, decision, stability, estimate, plan, tips,
              rest_length, tip_force) -> SupervisorState:
    """One sample in ``gait`` (updates ``s`` in place and returns it; module docstring)."""
    proactive = s.proactive == 1
    if proactive:  # not ended by "stable", no new requests, no redirection (module docstring)
        decision = ADAPT
        plan = np.r_[-1.0, plan[1:]]
    _follow_plan(s, cfg, t, plan, tips, stability, rest_length)
    f = int(s.gait_plan[0])
    engaged = s.gait[0] >= 0
    if not engaged and t - s.phase_start >= cfg.gait_pregrip:
        s.gait[:] = s.gait_plan
        engaged = True
    placed = False
    if engaged and cfg.gait_lift > 0:
        progress = (t - s.gait_path_t0) / cfg.gait_transit
        s.gait[1:] = lifted_target(s.gait_path_from, s.gait_plan[1:], s.gait_origin0, cfg.gait_lift, progress)
        touching = float(np.asarray(tip_force, float)[f]) >= cfg.contact_force
        s.gait_left = s.gait_left or not touching
        # Past the path's peak, the tip's first touch after letting go ends the gait where it meets the
        # object: p̂ is fixed in H, so once the object has moved a tip pulled on toward p̂ pushes it
        # further. A tip that never let go is not "placed" (it runs to p̂ or the timeout).
        placed = progress >= 0.5 and s.gait_left and touching
    if s.centre[0] > 0.5:
        s.centre[1:] = s.gait_centre0 + (tips[f] - s.gait_tip0) / 3.0
    reached = engaged and np.linalg.norm(tips[f] - s.gait_plan[1:]) < cfg.gait_tolerance
    timeout = t - s.phase_start > cfg.gait_timeout + cfg.gait_pregrip
    if not proactive and float(stability[0]) < s.gait_ll0 - cfg.gait_abort_drop:
        s.fallen_since = min(s.fallen_since, t)
        if t - s.fallen_since >= cfg.gait_abort_time:
            end_gait(s, cfg, t, rest_length, "aborted: stability fell")
            return s
    else:
        s.fallen_since = np.inf
    if reached or placed or timeout or decision == STABLE:
        end_gait(s, cfg, t, rest_length, "reached" if reached else "placed" if placed else
                 ("timeout" if timeout else "stable"))
        return s
    if decision == GAIT and t - s.last_request > cfg.gait_cooldown:
        request_plan(s, t, estimate)  # a new request while gaiting: redirect or switch when answered
    return s


def proactive_window(s: SupervisorState, cfg: SupervisorConfig, imp: ImpedanceParams, t: float, *, plan, tips,
                     stability, estimate, rest_length, tip_force) -> bool:
    """The proactive gait's window (module docstring); True when a gait has started."""
    if t - s.gait_end < cfg.gait_refractory:
        return False
    answered = s.proactive_request > 0 and int(plan[0]) == s.proactive_request and s.refused_id != s.proactive_request
    if t >= cfg.monitor_start + cfg.gait_proactive + cfg.gait_proactive_window:
        s.proactive = 2
        if s.proactive_request > 0:
            s.refused_id = s.proactive_request  # its plan, answered or not, starts no gait afterwards
        s.log.append((round(t, 4), PHASES[s.phase], PHASES[s.phase], "no proactive gait: window over"))
        return False
    if answered and int(plan[1]) in (1, 2):
        if two_fingers_hold(s, cfg, imp, int(plan[1]), tips, tip_force):
            start_gait(s, cfg, t, plan, tips, stability, rest_length)
            s.gaits += 1
            s.proactive = 1
            switch_phase(s, t, GAITING, "gait " + ("index" if int(plan[1]) == 1 else "middle") + " (proactive)")
            return True
        s.refused_id = s.proactive_request
        s.log.append((round(t, 4), PHASES[s.phase], PHASES[s.phase], "proactive gait refused: load too high for two "
                                                                      "fingertips"))
    elif answered:  # the planner found nothing better
        s.proactive = 2
        s.log.append((round(t, 4), PHASES[s.phase], PHASES[s.phase], "no proactive gait: no plan improves"))
        return False
    if s.proactive_request == 0 or (s.refused_id == s.proactive_request and t - s.last_request > cfg.gait_cooldown):
        s.proactive_request = request_plan(s, t, estimate)
    return False
