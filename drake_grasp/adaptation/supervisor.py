"""The adaptation supervisor: position control to contact, then impedance control,
stability monitoring, force adaptation and finger gaiting (HFTS §IV–V).

Phases (``PHASES``) and their switches:

* ``approach``: the hand holds its preshape while the arm moves in.
* ``close`` (from ``close_start``): position control to contact. Each of thumb, index
  and middle closes toward :data:`~drake_grasp.adaptation.grasp.HAND_CLOSED` and stops
  (its joint targets frozen) as soon as its tactile array feels ``contact_force`` N.
  When all three touch, or ``close_duration`` + 0.2 s has passed, →
* ``hold``: impedance control with K0, rest lengths ℓ = L − squeeze depth and the
  grasp centre held where it was on entering hold (``grasp_centre``, see
  :mod:`~drake_grasp.adaptation.impedance`; shifted by a third of a gaiting fingertip's
  move, never re-taken at the centroid, which sags under the load). The
  stability estimator's decision then drives the switches:
  ``stable`` (for ``stable_time``) → ``hold``; ``adapt`` → ``adapt`` (K moves toward
  E[K | L, S], rate-limited, bounded, and never softer while unstable); ``gait`` → a gaiting request (``gait_request`` output: id, L*); when the
  planner answers → ``gait``: first ``gait_pregrip`` s in which the two remaining
  fingertips squeeze ``gait_extra_squeeze`` deeper (the paper raises their grip before
  the gaiting finger lets go), then the virtual spring toward p̂, until the fingertip is
  within ``gait_tolerance`` of p̂, the grasp is stable again, ``gait_timeout``, or the
  stability score (Eq. 18's log-likelihood; for a v7 model its ratio to Θ_u — the constant
  was set on the log-likelihood and kept, the ratio's 0.15 s changes are ~1.4x wider) has
  stayed ``gait_abort_drop`` below its value when the gait began for
  ``gait_abort_time`` s (abort); then ℓ is re-measured → ``hold``. While a fingertip gaits, the grasp-centre
  reference moves with a third of its displacement: the centre spring holds the object,
  not the centroid, and would otherwise pull all three fingertips back against the gait
  (400 N/m × 3 against 2 cm is 8 N, ten times the gait spring's pull). After a gait,
  ``gait_refractory`` s of force adaptation only before the next. While a fingertip gaits
  (``gait_isotropic``, session 7) K is max(K) on every axis, and the pre-gait K comes back
  when the gait ends or a dropout cancels it: K's shape (the model's, e.g. (1000, 183, 166)
  N/m) is stiff along v_x, index → thumb, and soft across it, so with the index lifted the
  thumb and middle fingertip, which carry the grasp alone, squeezed at ~180 N/m and the
  object slid out during the gait (docs/adaptation.md, "Session 7"). A gaiting decision
  starts a gait only once force adaptation is exhausted (K's largest component at
  ``gait_when_stiffness`` × ``max_stiffness``; HFTS §V: gaiting "when stiffness adaptation
  is not enough"); before that it adapts the force. Without this rule the v3 model's
  flicker between "adapt" and "gait" at the empty rivella (m_d ≈ 4.0–4.5 against a
  radius of 4.3) gaited twice in the first second, and three of five runs never
  recovered (229 g against 1.2 kg with force adaptation alone). Nor does a gait start
  when the two other fingertips could not carry the load alone (:func:`two_fingers_hold`):
  at 1 kg on rivella the pre-grip asked the thumb for 14.7 N, three joints hit their
  0.7 N·m limit and the object fell 0.1 s later.

Decisions count only from ``monitor_start`` (absolute time; the episode sets it to the
end of the lift: on the table the grasp is not loaded as in the training holds) and
``monitor_delay`` s after entering ``hold``.

**Escalation** (``escalate``, our addition): E[K | L, S] is anchored to the current K,
because the tactile normal force is about K × squeeze depth: over a whole filling at K0
it stayed within ±15 % of K0 on five of the six paper objects (docs/adaptation.md).
So when the estimator still reports an unstable grasp ``escalate_after`` s after K has
reached E[K | L, S], K keeps rising in proportion (its shape is the model's), the
largest component at ``stiffness_rate``, until the grasp is stable or that component is
at ``max_stiffness``.

* ``safe_hold``: a fingertip's tactile array is invalid (dropout/NaN). K and ℓ freeze,
  no adaptation, no gaiting, until all arrays are valid for ``recover_time`` s.

Two options, off by default, were measured and not kept (docs/adaptation.md, session 5):
``gait_when_exhausted`` (s): an "adapt" decision counts as a gaiting decision once K is
at ``gait_when_stiffness`` × the bound and the grasp has stayed unstable this long (the
gaits then dropped the object); ``gait_switch_finger=False``: a plan for the other
fingertip does not interrupt a gait (the paper switches). Two more, measured in session 8
(docs/adaptation.md, "Session 8") and not kept: ``gait_abort_unload`` (fraction): a gait
ends at once when a fingertip that is not gaiting feels less than this fraction of its
force at the gait's start (the tip a switch has just put back gets the pre-grip first);
``gait_touch_depth`` (m): a *sliding* gait — the two holding fingertips keep their
commanded ℓ (no re-set, no extra squeeze) and the gaiting tip's ℓ ramps over the pre-grip
to L − this depth and then tracks its measured L, so it slides on the surface with a
light touch (the paper: "slid towards p̂ while keeping the contact").

``gait_last_resort`` (s, session 9; off here; in the weight experiment's settings,
``experiments.WEIGHT_SUPERVISOR``, but inert there since session 11, whose ``gait_reactive=False``
leaves no reactive gait): a gait starts only once the supervisor has been in
``adapt`` this long (a "stable" shorter than ``stable_time`` does not end that phase; a
dropout or a gait's end restarts the count) and K is at the bound at that sample; until then
every gaiting decision adapts the force, and from then on every unstable decision asks for a
gait (the paper gaits "when the former is not sufficient"). The experiment's 2 s rule,
sampled every 0.05 s, usually ends such a run soon after, but not always (a "stable" sample
breaks its count and not this one: rivella seed 42 gaited at 344 g, docs/adaptation.md
"Session 9"). With it the weight experiment checks :func:`two_fingers_hold` at μ = 0.35
(``gait_friction``), a third of the true μ. Measured on 45 seeds: the gaits still cost weight
on average (−7.2 g), no more than the rule above.

``gait_proactive`` (s, session 10; off here. In session 10, with ``gait_reactive=False`` and the
planner's capacity objective, the gaits cost 46 g against force adaptation alone on 20 fresh
seeds; since session 11 the weight experiment uses it (0.3 s) with ``gait_lift``, a stiffer gait
spring and the planner's ``capacity_below``: docs/adaptation.md "Session 11"): one
*proactive* gait, planned while the object is still light. From ``monitor_start`` +
``gait_proactive`` for ``gait_proactive_window`` s the supervisor asks the planner for a
plan (again ``gait_cooldown`` s after a refusal by :func:`two_fingers_hold`); the first
plan that improves starts a gait, a plan that does not ends the window. A proactive gait
is not ended by a "stable" decision (the grasp usually is stable then: the gait is there to
raise what it can carry, with the planner's ``capacity`` objective, not to recover it) nor by
the score's fall, and it is not redirected; it ends on reaching p̂, on ``gait_timeout``, on
a dropout (not retried), without stability estimates for ``gait_abort_time`` s, or with
``gait_abort_unload``. It waits ``gait_refractory`` s after an earlier gait, and a dropout
before it starts discards the plan asked for (a new one is asked after the recovery).
``gait_reactive=False`` turns the estimator's gaiting decisions into force adaptation, as
in the ``force`` condition, so the proactive gait is the only one.

``gait_lift`` (m, session 11; 0 = off, the straight pull toward p̂): the gait spring's anchor
follows a lifted path (:func:`lifted_target`) over ``gait_transit`` s instead of sitting at p̂,
and past the path's peak the gaiting tip's first touch after it has let go (its tactile sum back
≥ ``contact_force``) ends the gait ("placed"; a tip that never let go runs on to p̂ or the timeout). p̂ is fixed in the hand frame, so once the object has moved a tip pulled on
toward it pushes the object further: bottle2 seed 14 slid 11 mm in the hand during a straight
gait that timed out 3.7 mm short of p̂, and fell 0.3 s later at 269 g (force alone: 854 g); with
an 8 mm lift the tip was placed 0.58 s after it left, the object had moved 1.6 mm, and it held
819 g (docs/adaptation.md, "Session 11"). ``gait_place_radius`` (m, session 12; inf = off, also in the
weight experiment): "placed" only within this distance of p̂, farther out the gait goes on. Measured:
the experiment's gaits ended "placed" 9–21 mm short of p̂ (the tip drags along the surface and touches
just past the path's peak); with 6 mm they ended within 6.3 mm but held no more (session 12, gait −
force per gated job: alone −81.3 g on 15 jobs where session 11's settings gave −10.7; with
``GaitSearch(squeeze_cone=45)`` −4.6 g on 37 jobs where they gave +6.1). It needs ``gait_lift``.

A switch of fingertip during a gait is not checked by :func:`two_fingers_hold`: the old
tip has just been lifted, so its tactile sum says nothing about what it carries once it
presses again (it would refuse nearly every switch).

``adaptation`` selects the experiment condition: ``none`` (never leaves ``hold``),
``force`` (a gaiting decision adapts the force instead), ``gait`` (both).
Every switch is appended to the ``switch_log`` output as (t, from, to, reason).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.adaptation.grasp import HAND_CLOSED, HAND_PRESHAPE
from drake_grasp.adaptation.impedance import DEFAULT_STIFFNESS
from drake_grasp.adaptation.stability_model import ADAPT, GAIT, STABLE
from drake_grasp.errors import InvalidInputError

__all__ = ["PHASES", "ADAPTATION_MODES", "Supervisor", "SupervisorConfig", "SupervisorState", "close_to_contact",
           "gait_goal", "grasp_stiffness", "lifted_target", "step", "two_fingers_hold"]

PHASES = ("approach", "close", "hold", "adapt", "gait", "safe_hold")
APPROACH, CLOSE, HOLD, ADAPTING, GAITING, SAFE_HOLD = range(6)
ADAPTATION_MODES = ("none", "force", "gait")
GRASP_JOINTS = {0: slice(12, 16), 1: slice(0, 4), 2: slice(4, 8)}  # thumb, index, middle
HELD_JOINTS = np.array([0, 4, 12, 13])  # index/middle abduction, thumb rotation and abduction


@dataclasses.dataclass
class SupervisorConfig:
    """Constants (SI). Stiffness in N/m; times in s; forces in N; lengths in m."""

    close_start: float = 1.0
    close_duration: float = 0.8
    contact_force: float = 0.3
    stiffness: tuple = tuple(DEFAULT_STIFFNESS)
    squeeze_depth: float = 0.01
    adaptation: str = "gait"
    min_stiffness: float = 20.0
    max_stiffness: float = 600.0  # N/m; bottle1 held most at K_x ≈ 600 (179 g at 240, 279 g at 600, 184 g at 1200)
    stiffness_rate: float = 600.0  # N/m/s, per component
    gait_tolerance: float = 0.004
    gait_timeout: float = 1.5
    gait_cooldown: float = 0.5
    recover_time: float = 0.2
    reanchor: float = 0.003  # m: re-measure ℓ when L - depth drifts this far from it
    monitor_delay: float = 0.3  # s after entering hold before decisions count
    stable_time: float = 0.2  # s of "stable" before adapt -> hold (no flicker)
    monitor_start: float = 0.0  # s (absolute): decisions before it are ignored
    gait_pregrip: float = 0.2  # s of deeper squeeze on the two other fingertips before a gait moves
    gait_extra_squeeze: float = 0.003  # m, added to their squeeze depth during a gait
    gait_abort_drop: float = 10.0  # fall of the stability score (log p, or the ratio) that aborts a gait...
    gait_abort_time: float = 0.15  # s ...when it lasts this long (one finger unloading dips it briefly)
    gait_refractory: float = 1.0  # s after a gait before another may start
    gait_when_stiffness: float = 0.9  # gait only once max(K) >= this x max_stiffness (force first)
    gait_friction: float = 0.5  # μ assumed for "can the other two fingertips carry the load"
    centre_stiffness: float = 400.0  # N/m per fingertip: the impedance controller's k_c (load estimate)
    escalate: bool = True
    escalate_after: float = 0.3  # s unstable at K ≈ E[K | L, S] before K climbs on
    gait_switch_finger: bool = True  # a plan for the other fingertip stops this gait and starts that one (§V-A)
    gait_when_exhausted: float = float("inf")  # s unstable with force exhausted before "adapt" asks for a gait
    gait_isotropic: bool = True  # while a fingertip gaits, K = max(K) on every axis (restored after the gait)
    gait_abort_unload: float = 0.0  # abort a gait once a fingertip that is not gaiting feels < this x its force at the start
    gait_touch_depth: float = float("nan")  # m; finite: "sliding" gait (the others keep their ℓ, the gaiting tip's
    # ℓ ramps over the pre-grip to L - this and then tracks it, so it slides with a light touch)
    gait_last_resort: float = float("inf")  # s; finite: a gait starts only once the supervisor has been in "adapt"
    # (unstable, flickers < stable_time ignored) this long and force adaptation is exhausted; earlier gaiting
    # decisions adapt the force
    gait_proactive: float = float("inf")  # s after monitor_start; finite: one proactive gait (module docstring)
    gait_proactive_window: float = 0.7  # s during which the proactive gait may start
    gait_reactive: bool = True  # False: the estimator's gaiting decisions adapt the force (only the proactive gait)
    gait_lift: float = 0.0  # m; > 0: the gaiting tip follows a lifted path to p̂ (module docstring), 0: straight pull
    gait_transit: float = 0.6  # s the lifted path takes from the old location to p̂
    gait_place_radius: float = float("inf")  # m: a lifted gait ends "placed" only this close to p̂ (inf: anywhere)

    def validate(self) -> "SupervisorConfig":
        if self.adaptation not in ADAPTATION_MODES:
            from drake_grasp.errors import UnknownNameError

            raise UnknownNameError("adaptation mode", self.adaptation, ADAPTATION_MODES)
        K = np.asarray(self.stiffness, float)
        if K.shape != (3,) or not np.all(np.isfinite(K)) or np.any(K <= 0):
            raise InvalidInputError(f"stiffness must be 3 finite numbers > 0 (N/m), got {self.stiffness}")
        for name in ("close_duration", "contact_force", "squeeze_depth", "max_stiffness", "stiffness_rate",
                     "gait_tolerance", "gait_timeout"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise InvalidInputError(f"supervisor {name} must be > 0, got {getattr(self, name)}")
        for name in ("monitor_start", "gait_pregrip", "gait_extra_squeeze", "gait_abort_drop", "gait_abort_time",
                     "gait_refractory", "gait_when_stiffness",
                     "gait_friction", "centre_stiffness",
                     "escalate_after", "gait_abort_unload"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise InvalidInputError(f"supervisor {name} must be >= 0, got {getattr(self, name)}")
        if self.adaptation != "none" and np.max(K) > self.max_stiffness:  # without adaptation K is never bounded
            raise InvalidInputError(f"stiffness {self.stiffness} N/m exceeds max_stiffness {self.max_stiffness} N/m "
                                    "(force adaptation would soften K while the grasp is unstable)")
        if self.gait_abort_unload > 1:
            raise InvalidInputError(f"supervisor gait_abort_unload must be in [0, 1] (a fraction; 0: off), got "
                                    f"{self.gait_abort_unload}")
        if not (self.gait_when_exhausted >= 0):  # inf (never) is valid
            raise InvalidInputError(f"supervisor gait_when_exhausted must be >= 0 (s; inf: never), got "
                                    f"{self.gait_when_exhausted}")
        if not (self.gait_proactive >= 0) or not (np.isfinite(self.gait_proactive_window)
                                                    and self.gait_proactive_window > 0):
            raise InvalidInputError(f"supervisor gait_proactive must be >= 0 (s; inf: off) and gait_proactive_window "
                                    f"> 0 s, got {self.gait_proactive}, {self.gait_proactive_window}")
        if not isinstance(self.gait_reactive, (bool, np.bool_)):
            raise InvalidInputError(f"supervisor gait_reactive must be True or False, got {self.gait_reactive!r}")
        if not (self.gait_last_resort > 0):  # inf (off) is valid
            raise InvalidInputError(f"supervisor gait_last_resort must be > 0 (s; inf: off), got {self.gait_last_resort}")
        if not (np.isfinite(self.gait_lift) and self.gait_lift >= 0) or not (
                np.isfinite(self.gait_transit) and self.gait_transit > 0):
            raise InvalidInputError(f"supervisor gait_lift must be >= 0 m (0: off) and gait_transit > 0 s, got "
                                    f"{self.gait_lift}, {self.gait_transit}")
        if not (self.gait_place_radius > 0):  # inf (anywhere) is valid
            raise InvalidInputError(f"supervisor gait_place_radius must be > 0 m (inf: anywhere), got "
                                    f"{self.gait_place_radius}")
        if np.isfinite(self.gait_place_radius) and not self.gait_lift > 0:
            raise InvalidInputError("supervisor gait_place_radius acts only on a lifted gait (gait_lift > 0): without "
                                    "the lift a gait is never 'placed'")
        if self.gait_lift > 0 and np.isfinite(self.gait_touch_depth):
            raise InvalidInputError("supervisor gait_lift (a lifted gait) and gait_touch_depth (a sliding gait that keeps "
                                    "the contact) exclude each other: set one, gait_lift 0 or gait_touch_depth NaN")
        if not (np.isnan(self.gait_touch_depth) or (np.isfinite(self.gait_touch_depth) and self.gait_touch_depth >= 0)):
            raise InvalidInputError(f"supervisor gait_touch_depth must be NaN (off) or >= 0 m, got "
                                    f"{self.gait_touch_depth}")
        return self


@dataclasses.dataclass
class SupervisorState:
    phase: int = APPROACH
    phase_start: float = 0.0
    q_target: np.ndarray = dataclasses.field(default_factory=lambda: HAND_PRESHAPE.copy())
    frozen: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3, bool))
    stiffness: np.ndarray = dataclasses.field(default_factory=lambda: DEFAULT_STIFFNESS.copy())
    rest_length: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, 0.05))
    gait: np.ndarray = dataclasses.field(default_factory=lambda: np.r_[-1.0, 0.0, 0.0, 0.0])
    centre: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(4))  # on (0/1), c (3, m, H)
    request_id: int = 0
    request_target: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    last_request: float = -np.inf
    valid_since: float = 0.0
    hold_since: float = 0.0
    stable_since: float = np.inf
    gaits: int = 0
    log: list = dataclasses.field(default_factory=list)
    gait_plan: np.ndarray = dataclasses.field(default_factory=lambda: np.r_[-1.0, 0.0, 0.0, 0.0])  # finger, p̂
    gait_tip0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # its tip when it began
    gait_centre0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # centre ref then
    gait_origin0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # the tips' centroid then
    gait_path_from: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # the lifted path's start
    gait_path_t0: float = 0.0  # when the lifted path starts (s)
    gait_left: bool = False  # the gaiting tip has let go of the object (its tactile sum < contact_force)
    gait_ll0: float = 0.0  # log-likelihood then
    gait_end: float = -np.inf
    at_goal_since: float = np.inf  # unstable with K at E[K | L, S] since
    fallen_since: float = np.inf  # gaiting with the likelihood fallen since
    refused_id: int = -1  # the request whose plan was refused (load too high)
    exhausted_since: float = np.inf  # unstable with force adaptation exhausted since
    stiffness_before_gait: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))  # K to restore
    gait_force0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # tactile sums at the gait start
    gait_ell0: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, 0.05))  # commanded ℓ at the gait start
    gait_previous: int = -1  # the fingertip a switch took the gait from (-1: none)
    proactive: int = 0  # the proactive gait: 0 not yet, 1 gaiting, 2 done (or none)
    proactive_request: int = 0  # the request id of the last proactive request


def _switch(s: SupervisorState, t: float, to: int, reason: str) -> None:
    if s.phase != to:
        s.log.append((round(t, 4), PHASES[s.phase], PHASES[to], reason))
        s.phase, s.phase_start = to, t


def _centre(fingertips) -> np.ndarray:
    """The ``grasp_centre`` command holding the fingertips' current centroid (or off)."""
    c = np.asarray(fingertips, float).reshape(3, 3).mean(axis=0)
    return np.r_[1.0, c] if np.all(np.isfinite(c)) and np.any(c != 0) else np.zeros(4)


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
    for f, joints in GRASP_JOINTS.items():
        if not s.frozen[f]:
            if tip_force[f] > cfg.contact_force:
                s.frozen[f] = True
                s.q_target[joints] = hand_q[joints]
            else:
                s.q_target[joints] = q_from[joints] + u * (q_closed[joints] - q_from[joints])
    if s.frozen.all() or t >= t0 + cfg.close_duration + 0.2:
        s.stiffness = np.asarray(cfg.stiffness, float).copy()
        s.rest_length = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
        s.centre = _centre(fingertips)
        s.hold_since = t
        _switch(s, t, HOLD, "contact on all three fingertips" if s.frozen.all() else "close timeout")


def step(s: SupervisorState, cfg: SupervisorConfig, t: float, *, hand_q, tip_force, tactile_valid, rest_length,
         stability, estimate, plan, fingertips, dt: float) -> SupervisorState:
    """One supervisor sample (pure: returns a new state). Inputs as the system's ports;
    ``tip_force`` (3, N) is the tactile sum per fingertip, ``estimate`` (6) is
    (E[K | L, S] (N/m), L* (m)) from the estimator."""
    s = copy.deepcopy(s)
    if s.phase == APPROACH:
        if t >= cfg.close_start:
            _switch(s, t, CLOSE, "close_start")
        return s
    if s.phase == CLOSE:
        close_to_contact(s, cfg, t, t0=cfg.close_start, q_from=HAND_PRESHAPE, q_closed=HAND_CLOSED, hand_q=hand_q,
                         tip_force=tip_force, rest_length=rest_length, fingertips=fingertips)
        return s

    # Impedance phases: the flexion joints of the three grasping fingers follow their
    # measured positions (the in-plant PD only damps them); the abduction joints and the
    # thumb's base keep their contact values (J^T F leaves them unconstrained, and they
    # would drift), except on a gaiting finger; the ring finger keeps its preshape.
    gaiting = int(s.gait[0]) if s.phase == GAITING else -1
    for f, joints in GRASP_JOINTS.items():
        follow = np.arange(joints.start, joints.stop)
        if f != gaiting:
            follow = follow[~np.isin(follow, HELD_JOINTS)]
        s.q_target[follow] = hand_q[follow]
    valid = bool(np.all(np.asarray(tactile_valid) > 0.5))
    if not valid:
        s.valid_since = np.inf
        if s.phase != SAFE_HOLD:
            if s.phase == GAITING:
                s.rest_length = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
                _restore_stiffness(s)
                s.gait_end = t  # the refractory time after a gait holds for a cancelled one too
            if s.proactive == 1:
                s.proactive = 2  # a cancelled proactive gait is not retried
            elif s.proactive == 0:
                s.proactive_request = 0  # a plan asked for before the dropout is stale: ask again afterwards
            s.gait[:] = (-1, 0, 0, 0)
            s.gait_plan[:] = (-1, 0, 0, 0)
            s.exhausted_since = np.inf  # unstable time before the dropout does not count afterwards
            _switch(s, t, SAFE_HOLD, "tactile invalid")
        return s
    # The object is rigid, so L only drifts when the grasp itself changes (rolling, creep);
    # re-anchoring ℓ keeps the squeeze at about K * depth instead of letting it fade.
    if s.phase != GAITING:
        target = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
        if np.max(np.abs(target - s.rest_length)) > cfg.reanchor:
            s.rest_length = target
    if s.phase == SAFE_HOLD:
        if not np.isfinite(s.valid_since):
            s.valid_since = t
        if t - s.valid_since < cfg.recover_time:
            return s
        s.hold_since = t
        if s.centre[0] < 0.5:  # kept otherwise: re-taking it at the sagged centroid drops the load
            s.centre = _centre(fingertips)
        _switch(s, t, HOLD, "tactile valid again")
    if cfg.adaptation == "none" or t - s.hold_since < cfg.monitor_delay or t < cfg.monitor_start:
        return s

    decision = int(stability[3])
    if decision not in (STABLE, ADAPT, GAIT):  # no estimate this sample: keep what we do...
        if s.phase == GAITING:  # ...but a gait still ends on time, and without estimates
            s.fallen_since = min(s.fallen_since, t)
            tips = np.asarray(fingertips, float).reshape(3, 3)
            if t - s.fallen_since >= cfg.gait_abort_time:
                _end_gait(s, cfg, t, tips, rest_length, "aborted: no stability estimate")
            elif t - s.phase_start > cfg.gait_timeout + cfg.gait_pregrip:
                _end_gait(s, cfg, t, tips, rest_length, "timeout")
        return s
    if decision == GAIT and (cfg.adaptation == "force" or not cfg.gait_reactive):
        decision = ADAPT
    tips = np.asarray(fingertips, float).reshape(3, 3)
    if s.phase == GAITING:
        return _gait_step(s, cfg, t, decision=decision, stability=stability, estimate=estimate, plan=plan,
                          tips=tips, rest_length=rest_length, tip_force=tip_force)
    if s.proactive == 0 and np.isfinite(cfg.gait_proactive) and cfg.adaptation == "gait" \
            and t >= cfg.monitor_start + cfg.gait_proactive:
        if _proactive(s, cfg, t, plan=plan, tips=tips, stability=stability, estimate=estimate,
                      rest_length=rest_length, tip_force=tip_force):
            return s

    force_exhausted = np.max(s.stiffness) >= cfg.gait_when_stiffness * cfg.max_stiffness - 1e-9
    reactive = cfg.adaptation == "gait" and cfg.gait_reactive
    if decision == ADAPT and reactive and force_exhausted:
        # HFTS §V: gait "when stiffness adaptation is not enough" (an upper bound on the
        # force); within 2σ the regression has nothing more to give once K is at the bound.
        s.exhausted_since = min(s.exhausted_since, t)
        if t - s.exhausted_since >= cfg.gait_when_exhausted:
            decision = GAIT
    elif decision != GAIT:
        s.exhausted_since = np.inf
    if np.isfinite(cfg.gait_last_resort) and reactive:
        # "unstable without a break": in the adapt phase, which a "stable" shorter than
        # stable_time does not end (the 2 s rule's samples, 0.05 s apart, miss such flickers)
        ready = force_exhausted and s.phase == ADAPTING and t - s.phase_start >= cfg.gait_last_resort
        if decision != STABLE:
            decision = GAIT if ready else ADAPT
    if decision == STABLE:
        s.stable_since = min(s.stable_since, t)
        s.at_goal_since = np.inf
        if s.phase == ADAPTING and t - s.stable_since >= cfg.stable_time:
            _switch(s, t, HOLD, "stable")
        return s
    s.stable_since = np.inf
    # Unstable: force adaptation, and (gait mode) a gaiting request beyond 2σ. Our rule:
    # an unstable grasp never gets a softer K (far from every component the regression
    # extrapolates, and we saw it drive K to its floor and drop the jug).
    K_goal = np.clip(np.maximum(np.asarray(estimate[:3], float), s.stiffness), cfg.min_stiffness,
                     cfg.max_stiffness)
    if np.all(K_goal - s.stiffness <= cfg.stiffness_rate * dt):  # K has reached E[K | L, S]
        s.at_goal_since = min(s.at_goal_since, t)
        if cfg.escalate and t - s.at_goal_since >= cfg.escalate_after:
            # in proportion (K's shape is the model's), the largest component at stiffness_rate
            # and no further than the bound: scaling on and clipping each component at the
            # bound (as before session 5) drove spray to K = (1000, 1000, 1000) N/m
            # (docs/adaptation.md, "Session 5").
            top = np.max(s.stiffness)
            K_goal = s.stiffness * min(1.0 + cfg.stiffness_rate * dt / top, max(cfg.max_stiffness / top, 1.0))
    else:
        s.at_goal_since = np.inf
    dK = np.clip(K_goal - s.stiffness, -cfg.stiffness_rate * dt, cfg.stiffness_rate * dt)
    s.stiffness = s.stiffness + dK
    if s.phase != ADAPTING:
        _switch(s, t, ADAPTING, "unstable: adapt force" if decision == ADAPT else "unstable: request gait")
    force_exhausted = np.max(s.stiffness) >= cfg.gait_when_stiffness * cfg.max_stiffness - 1e-9
    if decision == GAIT and t - s.gait_end >= cfg.gait_refractory and force_exhausted:
        answered = int(plan[0]) == s.request_id and s.request_id > 0 and s.request_id != s.refused_id
        if answered and int(plan[1]) in (1, 2) and not two_fingers_hold(s, cfg, int(plan[1]), tips, tip_force):
            s.refused_id = s.request_id  # no gait from this plan; ask again after the cooldown
            s.log.append((round(t, 4), "adapt", "adapt", "gait refused: load too high for two fingertips"))
        elif answered and int(plan[1]) in (1, 2) and t - s.last_request < 1.0 and s.last_request > s.gait_end:
            _start_gait(s, cfg, t, plan, tips, stability, rest_length, tip_force)
            s.gaits += 1
            _switch(s, t, GAITING, "gait " + ("index" if int(plan[1]) == 1 else "middle"))
        elif t - s.last_request > cfg.gait_cooldown:
            _request(s, t, estimate)
    return s


def _request(s: SupervisorState, t: float, estimate) -> int:
    """Asks the planner for a plan toward the estimator's L* (``estimate[3:6]``); returns its id."""
    s.request_id += 1
    s.request_target = np.asarray(estimate[3:6], float)
    s.last_request = t
    return s.request_id


def _proactive(s: SupervisorState, cfg: SupervisorConfig, t: float, *, plan, tips, stability, estimate, rest_length,
               tip_force) -> bool:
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
        if two_fingers_hold(s, cfg, int(plan[1]), tips, tip_force):
            _start_gait(s, cfg, t, plan, tips, stability, rest_length, tip_force)
            s.gaits += 1
            s.proactive = 1
            _switch(s, t, GAITING, "gait " + ("index" if int(plan[1]) == 1 else "middle") + " (proactive)")
            return True
        s.refused_id = s.proactive_request
        s.log.append((round(t, 4), PHASES[s.phase], PHASES[s.phase], "proactive gait refused: load too high for two "
                                                                      "fingertips"))
    elif answered:  # the planner found nothing better
        s.proactive = 2
        s.log.append((round(t, 4), PHASES[s.phase], PHASES[s.phase], "no proactive gait: no plan improves"))
        return False
    if s.proactive_request == 0 or (s.refused_id == s.proactive_request and t - s.last_request > cfg.gait_cooldown):
        s.proactive_request = _request(s, t, estimate)
    return False


def two_fingers_hold(s: SupervisorState, cfg: SupervisorConfig, finger: int, tips, tip_force) -> bool:
    """Whether the fingertips other than ``finger`` can carry the load alone.

    The load is estimated from the grasp-centre spring, which carries the object: its
    force is 3 k_c (c - o), o the fingertips' centroid (quasi-static). The two fingertips
    hold at most μ (N_a + N_b), N from their tactile sums, with μ = ``gait_friction``."""
    if s.centre[0] < 0.5:
        return True  # no centre reference: no load estimate, do not block
    load = 3.0 * cfg.centre_stiffness * np.linalg.norm(s.centre[1:] - np.asarray(tips).mean(axis=0))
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


def _start_gait(s: SupervisorState, cfg: SupervisorConfig, t: float, plan, tips, stability, rest_length,
                tip_force) -> None:
    """Begins (or switches to) gaiting fingertip plan[1] toward plan[2:5]: the other two
    squeeze deeper, the gait spring waits ``gait_pregrip`` s (see the module docstring)."""
    f = int(plan[1])
    previous = int(s.gait_plan[0]) if s.phase == GAITING else -1
    if np.isfinite(cfg.gait_touch_depth) and previous in (1, 2):  # a switch: the old tip back to its command
        s.rest_length[previous] = s.gait_ell0[previous]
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
    if previous < 0:  # on a switch the old tip is lifted: its force before the gait stays its reference
        s.gait_force0 = np.asarray(tip_force, float).copy()
    s.gait_previous = previous
    s.fallen_since = np.inf
    s.gait[:] = (-1, 0, 0, 0) if cfg.gait_pregrip > 0 else s.gait_plan
    if cfg.gait_pregrip <= 0 and cfg.gait_lift > 0:
        s.gait[1:] = tips[f]  # the lifted path starts at the tip, not with a pull straight at p̂
    if np.isfinite(cfg.gait_touch_depth):  # sliding gait: ℓ ramps in _gait_step
        s.gait_ell0 = s.rest_length.copy()
        return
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


def _restore_stiffness(s: SupervisorState) -> None:
    """K as it was before the gait (``gait_isotropic``), once the gait ends or is cancelled."""
    if np.all(np.isfinite(s.stiffness_before_gait)):
        s.stiffness = s.stiffness_before_gait.copy()
        s.stiffness_before_gait = np.full(3, np.nan)


def _end_gait(s: SupervisorState, cfg: SupervisorConfig, t: float, tips, rest_length, reason: str) -> None:
    _restore_stiffness(s)
    s.gait[:] = (-1, 0, 0, 0)
    s.gait_plan[:] = (-1, 0, 0, 0)
    s.rest_length = np.maximum(np.asarray(rest_length) - cfg.squeeze_depth, 0.005)
    # The centre reference keeps what it followed (a third of the gaiting tip's move), not
    # the centroid now: the centroid sags under the load (m g / (3 k_c), 4 mm at 0.5 kg),
    # and re-taking it there dropped the centre spring's preload and the object with it.
    s.hold_since = t
    s.gait_end = t
    s.at_goal_since = np.inf
    s.exhausted_since = np.inf
    if s.proactive == 1:
        s.proactive = 2
    _switch(s, t, HOLD, reason)


def _gait_step(s: SupervisorState, cfg: SupervisorConfig, t: float, *, decision, stability, estimate, plan, tips,
               rest_length, tip_force) -> SupervisorState:
    proactive = s.proactive == 1
    if proactive:  # not ended by "stable", no new requests, no redirection (module docstring)
        decision = ADAPT
        plan = np.r_[-1.0, plan[1:]]
    f = int(s.gait_plan[0])
    if int(plan[0]) == s.request_id and int(plan[1]) in (1, 2) and not np.allclose(plan[1:5], s.gait_plan) and (
            cfg.gait_switch_finger or int(plan[1]) == f):
        if int(plan[1]) != f:  # stop this gait and start one with the other fingertip
            s.log.append((round(t, 4), "gait", "gait", f"switch finger {f} -> {int(plan[1])}"))
            _start_gait(s, cfg, t, plan, tips, stability, rest_length, tip_force)
            s.phase_start = t
        else:  # redirect the same fingertip
            s.gait_plan[:] = plan[1:5]
            if s.gait[0] >= 0:
                if cfg.gait_lift > 0:  # a new lifted path from where the anchor is now
                    s.gait_path_from, s.gait_path_t0 = s.gait[1:].copy(), t
                s.gait[:] = s.gait_plan
        f = int(s.gait_plan[0])
    engaged = s.gait[0] >= 0
    if np.isfinite(cfg.gait_touch_depth):
        touch = max(float(rest_length[f]) - cfg.gait_touch_depth, 0.005)
        u = min((t - s.phase_start) / cfg.gait_pregrip, 1.0) if cfg.gait_pregrip > 0 else 1.0
        s.rest_length[f] = s.gait_ell0[f] + u * (touch - s.gait_ell0[f])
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
        # further (bottle2 seed 14). A tip that never let go is not "placed" (it runs to p̂ or the timeout).
        near = not np.isfinite(cfg.gait_place_radius) or np.linalg.norm(tips[f] - s.gait_plan[1:]) <= \
            cfg.gait_place_radius
        placed = progress >= 0.5 and s.gait_left and touching and near
    if s.centre[0] > 0.5:
        s.centre[1:] = s.gait_centre0 + (tips[f] - s.gait_tip0) / 3.0
    reached = engaged and np.linalg.norm(tips[f] - s.gait_plan[1:]) < cfg.gait_tolerance
    timeout = t - s.phase_start > cfg.gait_timeout + cfg.gait_pregrip
    # The tip a switch just put back down gets the pre-grip to press again before it is watched.
    others = [i for i in range(3) if i != f and not (i == s.gait_previous and t - s.phase_start < cfg.gait_pregrip)]
    if cfg.gait_abort_unload > 0 and np.any(np.asarray(tip_force, float)[others]
                                            < cfg.gait_abort_unload * s.gait_force0[others]):
        _end_gait(s, cfg, t, tips, rest_length, "aborted: a holding fingertip unloads")
        return s
    if not proactive and float(stability[0]) < s.gait_ll0 - cfg.gait_abort_drop:
        s.fallen_since = min(s.fallen_since, t)
        if t - s.fallen_since >= cfg.gait_abort_time:
            _end_gait(s, cfg, t, tips, rest_length, "aborted: stability fell")
            return s
    else:
        s.fallen_since = np.inf
    if reached or placed or timeout or decision == STABLE:
        _end_gait(s, cfg, t, tips, rest_length, "reached" if reached else "placed" if placed else
                  ("timeout" if timeout else "stable"))
        return s
    if decision == GAIT and t - s.last_request > cfg.gait_cooldown:
        _request(s, t, estimate)  # a new request while gaiting: redirect or switch when answered
    return s


class Supervisor(LeafSystem):
    """The phase machine of the module docstring, sampled at ``period`` (s).

    Ports:
        input ``hand_state`` (32): measured Allegro state (rad, rad/s).
        input ``tactile`` (57, N) and ``tactile_valid`` (3).
        input ``rest_length_measured`` (3, m) and ``fingertip_positions`` (9, m, H).
        input ``stability`` (4) and ``stiffness_adapted`` (3, N/m), ``rest_length_target``
            (3, m) from the estimator.
        input ``gait_plan`` (8): request id, fingertip (1 index, 2 middle, -1 none), p̂
            (3, m, H), objective, plan time (ms), nodes explored.
        output ``hand_state_desired`` (32): joint targets and zero velocities.
        output ``gait_goal`` (4): the gaiting fingertip (-1 while none is engaged) and its p̂
            (3, m, H): ``gait_target`` without the lifted path's moving anchor (``gait_lift``),
            for the gaiting statistics.
        output ``stiffness`` (3, N/m), ``rest_length`` (3, m), ``gait_target`` (4),
            ``impedance_enabled`` (1), ``grasp_centre`` (4: on, c (3, m, H)): the impedance
            controller's commands.
        output ``grasp_stiffness`` (3, N/m): the grasp's K for the stability estimator and the
            records: ``stiffness``, except during an isotropic gait (``gait_isotropic``), when
            it is the K from before the gait (the isotropic K is a temporary command the
            model never saw in training: fed to the estimator it moved log K ~4σ off the data
            and the score ~50 below the threshold at every gait's start, aborting the gait).
        output ``gait_request`` (4): request id, L* (3, m).
        output ``phase`` (3): phase index (``PHASES``), number of switch-log entries (phase
            switches and the in-phase notes "gait refused", "switch finger"), gaits started.
        output ``switch_log`` (abstract list of (t, from, to, reason)).
    """

    def __init__(self, config: SupervisorConfig | None = None, *, period: float = 0.01):
        super().__init__()
        self.config = (config or SupervisorConfig()).validate()
        self._period = float(period)
        self._in = {name: self.DeclareVectorInputPort(name, n) for name, n in (
            ("hand_state", 32), ("tactile", 57), ("tactile_valid", 3), ("rest_length_measured", 3),
            ("fingertip_positions", 9), ("stability", 4), ("stiffness_adapted", 3), ("rest_length_target", 3),
            ("gait_plan", 8))}
        self._state = self.DeclareAbstractState(AbstractValue.Make(SupervisorState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)
        ticket = {self.abstract_state_ticket(self._state)}
        self.DeclareVectorOutputPort("hand_state_desired", BasicVector(32), self._desired, ticket)
        self.DeclareVectorOutputPort("stiffness", BasicVector(3), lambda c, o: o.SetFromVector(
            self._s(c).stiffness), ticket)
        self.DeclareVectorOutputPort("grasp_stiffness", BasicVector(3), lambda c, o: o.SetFromVector(
            grasp_stiffness(self._s(c))), ticket)
        self.DeclareVectorOutputPort("rest_length", BasicVector(3), lambda c, o: o.SetFromVector(
            self._s(c).rest_length), ticket)
        self.DeclareVectorOutputPort("gait_target", BasicVector(4), lambda c, o: o.SetFromVector(
            self._s(c).gait), ticket)
        self.DeclareVectorOutputPort("gait_goal", BasicVector(4), lambda c, o: o.SetFromVector(
            gait_goal(self._s(c))), ticket)
        self.DeclareVectorOutputPort("impedance_enabled", BasicVector(1), lambda c, o: o.SetFromVector(
            [1.0 if self._s(c).phase >= HOLD else 0.0]), ticket)
        self.DeclareVectorOutputPort("grasp_centre", BasicVector(4), lambda c, o: o.SetFromVector(
            self._s(c).centre), ticket)
        self.DeclareVectorOutputPort("gait_request", BasicVector(4), lambda c, o: o.SetFromVector(
            np.r_[self._s(c).request_id, self._s(c).request_target]), ticket)
        self.DeclareVectorOutputPort("phase", BasicVector(3), lambda c, o: o.SetFromVector(
            [self._s(c).phase, len(self._s(c).log), self._s(c).gaits]), ticket)
        self.DeclareAbstractOutputPort("switch_log", lambda: AbstractValue.Make([]), lambda c, o: o.set_value(
            list(self._s(c).log)), ticket)

    def _s(self, context) -> SupervisorState:
        return context.get_abstract_state(int(self._state)).get_value()

    def _desired(self, context, output):
        output.SetFromVector(np.r_[self._s(context).q_target, np.zeros(16)])

    def _update(self, context, state):
        e = {name: port.Eval(context) for name, port in self._in.items()}
        tactile = e["tactile"].reshape(3, 19)
        target = np.r_[e["stiffness_adapted"], e["rest_length_target"]]
        new = step(self._s(context), self.config, context.get_time(), hand_q=e["hand_state"][:16],
                   tip_force=tactile.sum(axis=1), tactile_valid=e["tactile_valid"],
                   rest_length=e["rest_length_measured"], stability=e["stability"], estimate=target,
                   plan=e["gait_plan"], fingertips=e["fingertip_positions"], dt=self._period)
        state.get_mutable_abstract_state(int(self._state)).set_value(new)
