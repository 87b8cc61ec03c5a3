"""``EncloseKnotPlanner``: the enclose planner as a Drake ``LeafSystem``.

The system only declares ports and state and calls :func:`~.hand_plan.plan_enclose`;
the algorithm is in the pure-numpy modules of this folder.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.enclose.collision import FingerCollisionChecker, plan_avoiding_collisions
from drake_grasp.enclose.hand_plan import PRESHAPE_TYPES, PROFILES, HandPlan, plan_enclose, preshape_name
from drake_grasp.enclose.knots import KnotStatus
from drake_grasp.enclose.replaced import check_replaced, replace_rows, stand_in_start
from drake_grasp.errors import InvalidInputError, UnknownNameError

COLLISION = "collision"  # EnclosePlanStatus.status when the Drake check rejects a plan


class EnclosePlanStatus:
    """What the planner last did: the :class:`HandPlan` (or None before the first plan),
    its status string (a :class:`KnotStatus` value, or ``"collision"``), a message, the
    plan's start time (s) and the inter-finger clearance along it (m)."""

    def __init__(self, plan: HandPlan | None = None, status: str = "none", message: str = "",
                 start_time: float = 0.0, clearance: float = float("inf")):
        self.plan, self.status, self.message = plan, status, message
        self.start_time, self.clearance = start_time, clearance

    @property
    def ok(self) -> bool:
        return self.status == KnotStatus.CONVERGED.value

    def __repr__(self) -> str:
        return f"EnclosePlanStatus({self.status!r}, t0={self.start_time:.3f}, {self.message!r})"


class EncloseKnotPlanner(LeafSystem):
    """Plans the enclose motion when its inputs change and plays it to the hand.

    Input ports (in declaration order):
        ``preshape`` (abstract ``str``): one of ``pinch``, ``fingertip``, ``cylindrical``,
            ``hook`` (or its integer code 0-3 as a Python ``int``).
        ``master_contact`` (3, m): the master (index) fingertip-sphere centre at contact,
            in the hand frame H (``hand_root``), e.g. from grasp synthesis.
        ``hand_state`` (32): measured Allegro joint positions (rad) and velocities
            (rad/s); its positions are the start of every new plan.

    Output ports (in declaration order):
        ``hand_trajectory`` (abstract ``PiecewisePolynomial``, 16 rows, rad): the planned
            joint trajectory in simulation time (breaks from the plan's start time;
            first-order hold of the samples). Before the first plan, a constant at
            ``initial_q`` (zeros by default).
        ``hand_state_desired`` (32): the trajectory's position (rad) and its derivative
            (rad/s) at the current time; the final position at rest after the end. Feed
            it to the station's ``hand_state_desired``.
        ``plan_status`` (abstract :class:`EnclosePlanStatus`).

    State: one abstract state holding ``(preshape, contact, EnclosePlanStatus,
    PiecewisePolynomial)``, changed only by unrestricted updates — at initialization and
    every ``period`` s, where a new plan is made if the preshape changed or the contact
    moved by more than ``replan_tol`` (with ``plan_once``, only the first time). A plan that does not converge, or whose path
    brings two fingers closer than ``collision_margin`` (Drake signed distance, checked
    when ``check_collisions``), is rejected: the hand holds its configuration at that
    moment and ``plan_status`` says why. Before rejecting, a slave that comes too close to
    another finger is steered away (:func:`~.collision.plan_avoiding_collisions`, up to
    12 mm); ``plan_status.message`` then says which slave was offset and by how much.

    Optional input port (declared after the outputs above, only with ``enable_port``):
        ``enabled`` (1): > 0.5 lets the planner plan; while it is not, no plan is made
            (before the first one ``hand_state_desired`` holds ``initial_q``: a hand
            selector may switch to this system a sample before its enable arrives).

    Args:
        duration: ``T`` of each plan (s).
        profile: ``min_momentum`` (default), or the baselines ``linear`` / ``minimum_jerk``.
        period: how often the inputs are checked (s).
        fallbacks: preshapes tried, in order, when the input's does not converge; the
            input's kind is still reported (so the planner does not replan), the status
            message names the preshape used and why the others failed.
        held_fingers: fingers (``middle``, ``ring``, ``thumb``) whose planned rows are
            replaced by their measured start (:mod:`.replaced`).
        timed_fingers: ``{finger: configuration (4, rad)}``: fingers moved
            joint-linearly to that configuration, timed by the master's path fraction.
            With held or timed fingers a rejected plan holds the measured hand.
        enable_port: declare the ``enabled`` input.
        initial_q: the hand configuration output before the first plan (16, rad;
            default zeros).
        plan_once: plan only once; later changes of the inputs are ignored.
    """

    def __init__(self, *, duration: float = 0.5, profile: str = "min_momentum", period: float = 0.01,
                 replan_tol: float = 1e-4, check_collisions: bool = True, collision_margin: float = 0.0,
                 samples: int = 100, fallbacks=(), held_fingers=(), timed_fingers=None,
                 enable_port: bool = False, initial_q=None, plan_once: bool = False):
        super().__init__()
        if profile not in PROFILES:
            raise UnknownNameError("enclose profile", profile, PROFILES)
        if not (np.isfinite(duration) and duration > 0 and np.isfinite(period) and period > 0):
            raise InvalidInputError(f"duration and period must be positive times (s), got {duration}, {period}")
        self._duration, self._profile, self._samples = float(duration), profile, int(samples)
        self._replan_tol, self._margin = float(replan_tol), float(collision_margin)
        self._checker = FingerCollisionChecker() if check_collisions else None
        for k in fallbacks:
            preshape_name(k)
        self._fallbacks = tuple(fallbacks)
        self._held, self._timed = check_replaced(held_fingers, timed_fingers)
        self._initial_q = np.zeros(16) if initial_q is None else np.asarray(initial_q, float)
        if self._initial_q.shape != (16,) or not np.isfinite(self._initial_q).all():
            raise InvalidInputError(f"initial_q must be 16 finite joint angles (rad), got shape {self._initial_q.shape}")
        self._plan_once = bool(plan_once)

        self._preshape = self.DeclareAbstractInputPort("preshape", AbstractValue.Make(PRESHAPE_TYPES[2]))
        self._contact = self.DeclareVectorInputPort("master_contact", 3)
        self._hand_state = self.DeclareVectorInputPort("hand_state", 32)

        self._state = self.DeclareAbstractState(AbstractValue.Make(self._hold(self._initial_q, 0.0, "", None)))
        self.DeclareAbstractOutputPort("hand_trajectory",
                                       lambda: AbstractValue.Make(self._constant(self._initial_q, 0.0)),
                                       self._calc_trajectory,
                                       prerequisites_of_calc={self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort("hand_state_desired", 32, self._calc_desired,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._state),
                                                            self.time_ticket()})
        self.DeclareAbstractOutputPort("plan_status", lambda: AbstractValue.Make(EnclosePlanStatus()),
                                       self._calc_status,
                                       prerequisites_of_calc={self.abstract_state_ticket(self._state)})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self._enabled = self.DeclareVectorInputPort("enabled", 1) if enable_port else None

    @staticmethod
    def _constant(q, t0):
        from pydrake.trajectories import PiecewisePolynomial

        return PiecewisePolynomial.FirstOrderHold([t0, t0 + 1.0], np.column_stack([q, q]))

    def _hold(self, q, t0, kind, contact, status: EnclosePlanStatus | None = None):
        return (kind, contact, status or EnclosePlanStatus(start_time=t0), self._constant(q, t0))

    def _inputs(self, context):
        kind = self._preshape.Eval(context)
        try:
            kind = preshape_name(kind)
        except (InvalidInputError, TypeError) as exc:
            raise InvalidInputError(f"EncloseKnotPlanner input 'preshape': {exc}") from None
        contact = np.asarray(self._contact.Eval(context), float)
        if not np.isfinite(contact).all():
            raise InvalidInputError(f"EncloseKnotPlanner input 'master_contact' holds NaN or inf: {contact}")
        x = np.asarray(self._hand_state.Eval(context), float)
        if not np.isfinite(x).all():
            raise InvalidInputError("EncloseKnotPlanner input 'hand_state' holds NaN or inf")
        return kind, contact, x[:16]

    def _update(self, context, state):
        planned = context.get_abstract_state(0).get_value()[1] is not None
        if self._enabled is not None and not self._enabled.Eval(context)[0] > 0.5:
            if not planned:  # hold the initial configuration until enabled
                state.get_mutable_abstract_state(0).set_value(self._hold(self._initial_q, context.get_time(), "", None))
            return
        if self._plan_once and planned:
            return
        kind, contact, q = self._inputs(context)
        old_kind, old_contact, _, _ = context.get_abstract_state(0).get_value()
        if kind == old_kind and old_contact is not None and np.linalg.norm(contact - old_contact) <= self._replan_tol:
            return
        t0 = context.get_time()
        state.get_mutable_abstract_state(0).set_value(self.plan(kind, contact, q, t0))

    def plan(self, kind, contact, hand_q, t0: float = 0.0):
        """One plan from ``hand_q`` at time ``t0``: ``(kind, contact, status, trajectory)``,
        with the fallbacks and the held and timed fingers of the constructor's options."""
        if not (self._fallbacks or self._held or self._timed):
            return self._plan_one(kind, contact, hand_q, t0)
        from pydrake.trajectories import PiecewisePolynomial

        hand_q = np.asarray(hand_q, float)
        start = stand_in_start(hand_q, {*self._held, *self._timed})
        tried = []
        for k in dict.fromkeys([kind, *self._fallbacks]):
            _, _, status, _ = self._plan_one(k, contact, start, t0)
            if status.ok:
                break
            tried.append(f"{k}: {status.message}")
        if not status.ok:
            # hold the measured hand (not a stand-in start)
            status.message = "; ".join(tried)
            return kind, contact, status, self._constant(hand_q, t0)
        if tried:
            status.message = f"planned as {k} ({'; '.join(tried)})"
        q = replace_rows(status.plan, hand_q, self._held, self._timed)
        traj = PiecewisePolynomial.FirstOrderHold(t0 + status.plan.trajectory.times, q.T)
        return kind, contact, status, traj

    def _plan_one(self, kind, contact, hand_q, t0: float):
        """One plan of ``kind`` from ``hand_q`` (no fallbacks, no replaced rows)."""
        from pydrake.trajectories import PiecewisePolynomial

        note = ""
        if self._checker is None:
            plan = plan_enclose(kind, hand_q, contact, duration=self._duration, profile=self._profile,
                                samples=self._samples)
            clearance = float("inf")
        else:
            stride = max(1, self._samples // 25)
            plan, c, note = plan_avoiding_collisions(kind, hand_q, contact, self._checker, margin=self._margin,
                                                     stride=stride, duration=self._duration,
                                                     profile=self._profile, samples=self._samples)
            clearance = c.distance
        if not plan.converged:
            return self._hold(hand_q, t0, kind, contact,
                              EnclosePlanStatus(plan, plan.status.value, plan.message, t0))
        if self._checker is not None and c.collides(self._margin):
            msg = (f"fingers {c.pair[0]} and {c.pair[1]} come {1e3 * c.distance:.1f} mm close "
                   f"(margin {1e3 * self._margin:.1f} mm) at {100 * c.index * stride / self._samples:.0f}% of the path"
                   + (f" after avoidance ({note})" if note else ""))
            return self._hold(hand_q, t0, kind, contact, EnclosePlanStatus(plan, COLLISION, msg, t0, clearance))
        traj = PiecewisePolynomial.FirstOrderHold(t0 + plan.trajectory.times, plan.trajectory.positions.T)
        return kind, contact, EnclosePlanStatus(plan, plan.status.value, note, t0, clearance), traj

    def _calc_trajectory(self, context, output):
        output.set_value(context.get_abstract_state(0).get_value()[3])

    def _calc_desired(self, context, output: BasicVector):
        traj = context.get_abstract_state(0).get_value()[3]
        t = context.get_time()
        if t >= traj.end_time():
            output.SetFromVector(np.concatenate([traj.value(traj.end_time()).ravel(), np.zeros(16)]))
            return
        t = max(t, traj.start_time())
        output.SetFromVector(np.concatenate([traj.value(t).ravel(), traj.EvalDerivative(t, 1).ravel()]))

    def _calc_status(self, context, output):
        output.set_value(context.get_abstract_state(0).get_value()[2])
