"""Whole-hand enclose plans for the Allegro: a preshape type, the measured hand
configuration and the master's desired contact in, a 16-joint trajectory out.

This is the core the ``EncloseKnotPlanner`` system (:mod:`.system`) calls; it is pure
numpy. The index finger is always the master (finger 1 of the papers).

=============  ===========================  ==========================================
preshape       slaves                       coupling (``v_i = P_i J_d w_m``)
=============  ===========================  ==========================================
pinch          thumb                        fingertip velocity mirrored across the
                                            pinch line, ``P = I - 2 e e^T``;
                                            hand curls zero, flux of both fingers
fingertip      middle (alpha = 0),          :func:`~.preshape3d.fingertip_grasp`,
               thumb (beta = pi)            capping surface normal to the palm (delta = pi/2)
cylindrical    middle, ring                 parallel velocities (``P = I``)
hook           middle, ring                 slave tips follow master joint N-1
=============  ===========================  ==========================================

Fingers that take no part keep their measured configuration. The master's knots come
from :func:`~.master_slave.plan_grasp`; the minimum-momentum profile times the master's
knot path by ``(1 - t/T)^p`` and, at every sample, places each slave on its coupled
target (:mod:`.batch`: the redundant joint from the slave's interpolated knots, the other
three in closed form, all samples at once), so the coupling holds at every sample of the
output (not only at the knots). The baselines ``linear`` (constant joint velocity) and
``minimum_jerk`` go from the same start to the same final configuration of every
finger in the same duration ``T``.

Hand joint order: index 0-3, middle 4-7, ring 8-11, thumb 12-15 (rad).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.allegro_kinematics import FINGER_NAMES, allegro_finger
from drake_grasp.enclose.batch import points, slave_samples, slave_samples_many, slave_samples_reference
from drake_grasp.enclose.knots import KnotResult, KnotStatus
from drake_grasp.enclose.master_slave import GraspPlan, plan_grasp
from drake_grasp.enclose.preshape import Coupling, Preshape
from drake_grasp.enclose.preshape3d import cylindrical_grasp, fingertip_grasp, hook_grasp
from drake_grasp.enclose.trajectory import (
    JointTrajectory,
    linear_joint_trajectory,
    min_momentum_trajectory,
    minimum_jerk_trajectory,
)
from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.models.allegro import JOINT_SLICES as FINGER_SLICES

PRESHAPE_TYPES = ("pinch", "fingertip", "cylindrical", "hook")  # integer code = index
PROFILES = ("min_momentum", "linear", "minimum_jerk")
MASTER = "index"
SLAVES = {"pinch": ("thumb",), "fingertip": ("middle", "thumb"),
          "cylindrical": ("middle", "ring"), "hook": ("middle", "ring")}

_I3 = np.eye(3)
_Z3 = np.zeros((3, 3))


def preshape_name(kind) -> str:
    """The preshape name for a name or its integer code (index in :data:`PRESHAPE_TYPES`)."""
    if isinstance(kind, (int, np.integer)) and not isinstance(kind, bool):
        if 0 <= int(kind) < len(PRESHAPE_TYPES):
            return PRESHAPE_TYPES[int(kind)]
        raise InvalidInputError(f"preshape code must be 0..{len(PRESHAPE_TYPES) - 1} "
                                f"({', '.join(PRESHAPE_TYPES)}), got {kind}")
    if kind not in PRESHAPE_TYPES:
        raise UnknownNameError("preshape", str(kind), PRESHAPE_TYPES)
    return kind


def allegro_pinch(slave, q_slave0, q_master0, master=None) -> Preshape:
    """Two-finger pinch: the slave's fingertip velocity is the master's mirrored in the plane
    normal to the pinch line ``e`` (master tip to slave tip at the start),
    ``P = I - 2 e e^T`` — the 3D form of the planar pinch mirror ``diag(-1, 1)``: the tips
    close on each other along ``e`` and move together across it.

    As the planar pinch (:func:`~.preshape2d.pinch`): flux of both fingers, hand curls
    zero, shear of the master only. (The point reflection ``P = -I`` is not usable: its
    flux ``+3/dt`` cancels the master's ``-3/dt`` exactly, and ``J_x`` drops to rank 2, 60x
    smaller than ``dG/dq`` — the first knot then jumped ~11 mm sideways and the master
    arrived along the surface.) Without ``master`` (or for coincident tips) ``P = -I``.
    """
    q_slave0, q_master0 = np.asarray(q_slave0, float), np.asarray(q_master0, float)
    P = -_I3
    if master is not None:
        e = slave.point(q_slave0) - master.point(q_master0)
        if np.linalg.norm(e) > 1e-6:
            e = e / np.linalg.norm(e)
            P = _I3 - 2.0 * np.outer(e, e)
    return Preshape("pinch", (1.0, 1.0), (0.0, 0.0), (0.0, 0.0), (_I3, _Z3),
                    (Coupling(slave, q_slave0, P, None),), q_master0)


def make_preshape(kind, hand_q) -> Preshape:
    """The :class:`Preshape` of type ``kind`` starting at hand configuration ``hand_q`` (16, rad)."""
    kind = preshape_name(kind)
    q = _check_hand_q(hand_q)
    qm = q[FINGER_SLICES[MASTER]]
    slaves = [(allegro_finger(n), q[FINGER_SLICES[n]]) for n in SLAVES[kind]]
    if kind == "pinch":
        (f, qs), = slaves
        return allegro_pinch(f, qs, qm, allegro_finger(MASTER))
    if kind == "fingertip":
        return fingertip_grasp(slaves, qm, 0.0, np.pi, 0.0, np.pi / 2)
    if kind == "cylindrical":
        return cylindrical_grasp(slaves, qm)
    return hook_grasp(allegro_finger(MASTER), slaves, qm)


def _check_hand_q(hand_q) -> np.ndarray:
    q = np.asarray(hand_q, dtype=float)
    if q.shape != (16,) or not np.isfinite(q).all():
        raise InvalidInputError(f"hand configuration must be 16 finite joint angles (rad), got {hand_q!r}")
    return q


@dataclass(frozen=True)
class HandPlan:
    """One enclose plan of the whole hand.

    Attributes:
        status: the master/slave plan's status (``converged`` when usable).
        message: why, for any other status.
        preshape, profile: what was planned.
        fingers: the moving fingers, master first.
        grasp: the knot plan (:class:`GraspPlan`), every moving finger's knots.
        trajectory: 16-joint trajectory from the start configuration (rad, s from 0).
        constraint_error: largest slave coupling miss over the trajectory's samples (m);
            for the baselines, over their samples too (they do not keep the coupling).
        plan_time_s: wall time of the knot plan (:func:`plan_grasp`) alone (s).
        total_time_s: wall time including timing and slave sampling (s).
        slave_offsets: the slave target offsets applied (slave order, m), or None.
        plan_cpu_s: CPU time of this process over the knot plan (s): ``plan_time_s``
            without the time the scheduler gave to other processes.
    """

    status: KnotStatus
    message: str
    preshape: str
    profile: str
    fingers: tuple[str, ...]
    grasp: GraspPlan
    trajectory: JointTrajectory
    constraint_error: float
    plan_time_s: float
    total_time_s: float
    slave_offsets: tuple | None = None
    plan_cpu_s: float = float("nan")

    @property
    def converged(self) -> bool:
        return self.status is KnotStatus.CONVERGED

    @property
    def final(self) -> np.ndarray:
        return self.trajectory.positions[-1]


class _Prefix:
    """A view of the master finger on stacked joint vectors (master joints first); with
    ``batched`` it also evaluates many at once (:func:`~.batch.points`)."""

    def __init__(self, finger, batched: bool = True):
        self.finger, self.n = finger, finger.n
        if batched:
            self.points = lambda Q: points(self.finger, Q[:, :self.n])

    def point(self, q):
        return self.finger.point(q[:self.n])


def _coupling_origins(master, preshape: Preshape) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(x_i(q_i0), p_d(q_m0))`` per coupling, computed once per preshape (the chains cache
    only their last configuration, so recomputing these at every sample thrashed them)."""
    cache = preshape.__dict__.setdefault("_coupling_origins", {})
    key = id(master)
    if key not in cache:
        cache[key] = [(c.finger.point(c.q0), master.point(preshape.q_master0, c.driver)) for c in preshape.couplings]
    return cache[key]


def coupling_targets(master, preshape: Preshape, qm) -> list[np.ndarray]:
    """Each slave's fingertip target at master joints ``qm`` (m, hand frame)."""
    return [x0 + c.P @ (master.point(qm, c.driver) - p0)
            for c, (x0, p0) in zip(preshape.couplings, _coupling_origins(master, preshape))]


def coupling_targets_batch(master, preshape: Preshape, Qm) -> list[np.ndarray]:
    """:func:`coupling_targets` at every row of ``Qm`` (``S x n``): one ``S x 3`` per slave."""
    drivers = {}
    out = []
    for c, (x0, p0) in zip(preshape.couplings, _coupling_origins(master, preshape)):
        if c.driver not in drivers:
            drivers[c.driver] = points(master, Qm, c.driver)
        out.append(x0 + (drivers[c.driver] - p0) @ np.asarray(c.P).T)
    return out


EXACT_TAIL = 0.02  # the master's last 2 % of the approach by exact Newton steps (plan_knots)
OFFSET_RAMP = 0.5  # fraction of the master's path over which a slave offset is blended in


def offset_weight(s) -> np.ndarray:
    """Blend of a slave offset at master path fraction ``s``: smoothstep over ``OFFSET_RAMP``."""
    u = np.clip(np.asarray(s, float) / OFFSET_RAMP, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def plan_enclose(kind, hand_q, contact, *, duration: float = 0.5, profile: str = "min_momentum",
                 samples: int = 100, arrival_order: float = 3.0, tol: float = 1e-6,
                 max_iter: int = 200, slave_offsets: dict | None = None,
                 exact_tail: float = EXACT_TAIL, batched: bool = True) -> HandPlan:
    """Plan the enclose motion of preshape ``kind`` from ``hand_q`` to the master contact.

    Args:
        kind: a name in :data:`PRESHAPE_TYPES` or its integer code.
        hand_q: the measured hand configuration (16, rad).
        contact: the master (index) fingertip-sphere centre at contact (m, hand frame H).
        duration: ``T`` (s).
        profile: ``min_momentum`` (the knot path, ``(1 - t/T)^p``), ``linear`` or
            ``minimum_jerk`` (joint-space baselines to the same final configuration).
        samples: trajectory samples after ``t = 0``.
        slave_offsets: ``{slave name: offset}`` (m, hand frame) added to that slave's
            coupled fingertip target, blended in by :func:`offset_weight` of the master's
            path fraction (zero at the start, full from ``OFFSET_RAMP`` on) — how
            :func:`~.collision.plan_avoiding_collisions` steers a slave clear of another
            finger. The coupling then holds up to the offset; ``constraint_error`` is
            measured against the offset targets.
        exact_tail: the fraction of the master's start distance below which exact
            Newton steps replace the Preshape Jacobian (:func:`~.knots.plan_knots`; the
            tip path changes by micrometres, the knots halve; ``docs/enclose.md`` §10).
        batched: evaluate the trajectory samples all at once (:mod:`.batch`); False runs
            the same definition sample by sample (the reference the tests compare with).

    Returns:
        A :class:`HandPlan`. A plan that does not converge holds the start configuration
        (its trajectory is constant), so it is safe to send to the hand.
    """
    t_start, c_start = time.perf_counter(), time.process_time()
    kind = preshape_name(kind)
    if profile not in PROFILES:
        raise UnknownNameError("enclose profile", profile, PROFILES)
    q0 = _check_hand_q(hand_q)
    contact = np.asarray(contact, dtype=float)
    if contact.shape != (3,) or not np.isfinite(contact).all():
        raise InvalidInputError(f"master contact must be a finite 3-vector (m, hand frame), got {contact!r}")
    if not (np.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be a positive time (s), got {duration!r}")
    lo, hi = _hand_limits()
    q0 = np.minimum(np.maximum(q0, lo), hi)  # a measured state may sit a hair outside its limits
    master = allegro_finger(MASTER)
    preshape = make_preshape(kind, q0)
    fingers = (MASTER,) + SLAVES[kind]
    offsets = _check_offsets(kind, slave_offsets)
    grasp = plan_grasp(master, contact, preshape, tol=tol, max_iter=max_iter, exact_tail=exact_tail)
    plan_time, plan_cpu = time.perf_counter() - t_start, time.process_time() - c_start
    if not grasp.converged:
        hold = JointTrajectory(np.array([0.0, duration]), np.array([q0, q0]))
        return HandPlan(grasp.status, grasp.message or grasp.master.message, kind, profile, fingers, grasp,
                        hold, grasp.constraint_error, plan_time, time.perf_counter() - t_start, offsets, plan_cpu)
    qf, finals = _final_configurations(master, preshape, grasp, q0, fingers, offsets, batched)
    if profile == "min_momentum":
        traj, err = _min_momentum_path(master, preshape, grasp, q0, fingers, finals, offsets, duration=duration,
                                       samples=samples, arrival_order=arrival_order, batched=batched)
    else:
        make = linear_joint_trajectory if profile == "linear" else minimum_jerk_trajectory
        traj = make(q0, qf, duration, samples + 1)
        err = path_constraint_error(preshape, traj.positions, offsets, batched=batched)
    return HandPlan(grasp.status, "", kind, profile, fingers, grasp, traj, err, plan_time,
                    time.perf_counter() - t_start, offsets, plan_cpu)


def _final_configurations(master, preshape, grasp, q0, fingers, offsets, batched):
    """The hand's final configuration (16, rad) and each slave's (4, rad), at its offset
    target when ``offsets`` are given (as every sample)."""
    qf = q0.copy()
    for name, knots in zip(fingers, grasp.knots):
        qf[FINGER_SLICES[name]] = knots[-1]
    solve = slave_samples if batched else slave_samples_reference
    finals = [grasp.knots[i + 1][-1] for i in range(len(preshape.couplings))]
    if offsets:
        targets = coupling_targets(master, preshape, grasp.knots[0][-1])
        for i, (name, c) in enumerate(zip(fingers[1:], preshape.couplings)):
            finals[i] = solve(c.finger, finals[i][None, :], (targets[i] + offsets[i])[None, :])[0][0]
            qf[FINGER_SLICES[name]] = finals[i]
    return qf, finals


def _min_momentum_path(master, preshape, grasp, q0, fingers, finals, offsets, *, duration, samples,
                       arrival_order, batched):
    """The minimum-momentum profile (module docstring): the master's timed knot path, each
    slave on its coupled target at every sample. Returns the trajectory and the largest
    coupling miss (m)."""
    stacked = np.hstack(grasp.knots)
    res = KnotResult(grasp.status, stacked, grasp.master.errors, grasp.master.momenta, grasp.master.tips)
    # every finger's knots joint-linearly interpolated at the samples: the master's
    # path, and each slave's redundant joint (docs/enclose.md §3)
    timed = min_momentum_trajectory(res, duration, finger=_Prefix(master, batched), samples=samples,
                                    arrival_order=arrival_order)
    n, inner = master.n, slice(1, len(timed.times) - 1)
    qm_path = timed.positions[:, :n]
    positions = np.repeat(q0[None, :], len(timed.times), axis=0)
    positions[:, FINGER_SLICES[MASTER]] = qm_path
    err = 0.0  # the coupling holds at every sample up to the IK's miss
    if len(timed.times) > 2:
        Qm = qm_path[inner]
        targets = (coupling_targets_batch(master, preshape, Qm) if batched else
                   [np.array(ts) for ts in zip(*(coupling_targets(master, preshape, q) for q in Qm))])
        weights = offset_weight(_path_fraction(master, qm_path, batched))[inner, None] if offsets else None
        items = [(c.finger, timed.positions[inner, n * (i + 1):n * (i + 2)],
                  targets[i] + weights * offsets[i] if offsets else targets[i])
                 for i, c in enumerate(preshape.couplings)]
        solved = slave_samples_many(items) if batched else [slave_samples_reference(*it) for it in items]
        for name, (Q, miss) in zip(fingers[1:], solved):
            positions[inner, FINGER_SLICES[name]] = Q
            err = max(err, float(miss.max()))
    for name, qf_i in zip(fingers[1:], finals):
        positions[-1, FINGER_SLICES[name]] = qf_i
    traj = JointTrajectory(timed.times, positions)
    # the start misses nothing (each slave at its q0, the target x_i(q_i0)); the final
    # sample is each slave's final configuration
    for i, (c, target) in enumerate(zip(preshape.couplings, coupling_targets(master, preshape, qm_path[-1]))):
        if offsets:
            target = target + offsets[i]  # offset_weight(1) = 1
        err = max(err, float(np.linalg.norm(c.finger.point(finals[i]) - target)))
    return traj, err


@functools.cache
def _hand_limits() -> tuple[np.ndarray, np.ndarray]:
    return (np.concatenate([allegro_finger(n).lower for n in FINGER_NAMES]),
            np.concatenate([allegro_finger(n).upper for n in FINGER_NAMES]))


def _path_fraction(master, qm_path, batched: bool = True) -> np.ndarray:
    tips = points(master, qm_path) if batched else np.array([master.point(q) for q in qm_path])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tips, axis=0), axis=1))])
    return s / s[-1] if s[-1] > 0 else np.ones_like(s)


def _check_offsets(kind, slave_offsets) -> tuple[np.ndarray, ...] | None:
    """Offsets in slave order (``SLAVES[kind]``), or None if there are none."""
    if not slave_offsets:
        return None
    unknown = set(slave_offsets) - set(SLAVES[kind])
    if unknown:
        raise UnknownNameError(f"{kind} slave", sorted(unknown)[0], SLAVES[kind])
    out = []
    for name in SLAVES[kind]:
        d = np.asarray(slave_offsets.get(name, np.zeros(3)), dtype=float)
        if d.shape != (3,) or not np.isfinite(d).all():
            raise InvalidInputError(f"slave offset of the {name} must be a finite 3-vector (m), got {d!r}")
        out.append(d)
    return tuple(out)


def path_constraint_error(preshape: Preshape, hand_qs, offsets=None, *, batched: bool = True) -> float:
    """Largest slave coupling miss (m) over hand configurations ``hand_qs`` (K x 16),
    against the targets shifted by ``offsets`` (slave order, blended as in :func:`plan_enclose`).
    ``batched=False``: configuration by configuration (the reference)."""
    master = allegro_finger(MASTER)
    names = {id(allegro_finger(n)): n for n in FINGER_NAMES}
    hand_qs = np.asarray(hand_qs, float)
    weights = offset_weight(_path_fraction(master, hand_qs[:, FINGER_SLICES[MASTER]], batched)) if offsets else None
    if batched:
        targets = coupling_targets_batch(master, preshape, hand_qs[:, FINGER_SLICES[MASTER]])
        worst = 0.0
        for i, (c, X) in enumerate(zip(preshape.couplings, targets)):
            if offsets:
                X = X + weights[:, None] * offsets[i]
            tips = points(c.finger, hand_qs[:, FINGER_SLICES[names[id(c.finger)]]])
            worst = max(worst, float(np.linalg.norm(tips - X, axis=1).max()))
        return worst
    worst = 0.0
    for k, q in enumerate(hand_qs):
        targets = coupling_targets(master, preshape, q[FINGER_SLICES[MASTER]])
        for i, (c, target) in enumerate(zip(preshape.couplings, targets)):
            if offsets:
                target = target + weights[k] * offsets[i]
            tip = c.finger.point(q[FINGER_SLICES[names[id(c.finger)]]])
            worst = max(worst, float(np.linalg.norm(tip - target)))
    return worst
