"""The enclose phase on the fingertip grasp: where the fingertips meet the object, and the
minimum-momentum plan that brings them there.

The grasp (:mod:`drake_grasp.adaptation.grasp`) closes index and middle from +z of H
and the thumb from −z. Of the enclose planner's preshapes (:mod:`drake_grasp.enclose`)
only ``cylindrical`` (slaves with velocities parallel to the master's) converges from the
grasp's preshape: ``fingertip`` and ``pinch`` couple the thumb to the index
(``beta = pi`` or the mirror), and at this palm pose the coupled thumb target is 2–8 cm
out of its reach on all six objects (``plan_enclose`` reports "thumb cannot follow its
coupling"). So the master (index) and its parallel slave (middle) follow the
cylindrical plan; the planner's ring (started like the middle, so its parallel path
exists) is discarded and the ring keeps its preshape, as in the grasp; the thumb moves
joint-linearly to its own contact configuration *timed by the master's path fraction*,
so that it arrives with the master at the same vanishing speed ((1 − t/T)^p).

Geometry (:func:`fingertip_contacts`) uses the object's mesh posed in H, from the grasp
pose planned before the simulation; the tip spheres' first touch along the grasp's
closing path (preshape → closed, joint-linear), pushed ``squeeze`` further in.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.enclose.allegro_kinematics import TIP_RADIUS, allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES
from drake_grasp.enclose.system import EncloseKnotPlanner
from drake_grasp.errors import PlanningError

PRESHAPE_KIND = "cylindrical"
SQUEEZE = 0.001  # m past the first touch (as the enclose experiment's)


@dc.dataclass(frozen=True)
class FingertipContacts:
    """Contacts of the fingertip grasp in the hand frame H (m, rad).

    Attributes:
        master: index tip-sphere centre at contact, ``squeeze`` inside (the planner's
            ``master_contact``).
        touch: per finger (index, middle, thumb) the closing fraction of its first touch.
        thumb_q: the thumb's joint angles (4, rad) at its contact, ``squeeze`` past touch.
    """

    master: np.ndarray
    touch: dict
    thumb_q: np.ndarray


def _signed_gap(mesh, points) -> np.ndarray:
    """Tip-sphere gap to the surface (m; negative inside), for tip centres ``points``."""
    import trimesh

    return -trimesh.proximity.signed_distance(mesh, np.atleast_2d(points)) - TIP_RADIUS


def fingertip_contacts(grasp_object, X_HO, q_open, q_closed, *, squeeze: float = SQUEEZE,
                       steps: int = 400) -> FingertipContacts:
    """The first touch of index, middle and thumb along ``q_open`` → ``q_closed``.

    Args:
        grasp_object: the object (its ``mesh`` in the object frame, m).
        X_HO: the object's pose in the hand frame at the grasp (RigidTransform).
        q_open, q_closed: the grasp's preshape and closing targets (16, rad).

    Raises:
        PlanningError: a fingertip closes without touching the object.
    """
    mesh = grasp_object.mesh.copy()
    mesh.apply_transform(X_HO.GetAsMatrix4())
    s = np.linspace(0.0, 1.0, steps + 1)
    touch, points = {}, {}
    for name in ("index", "middle", "thumb"):
        finger, sl = allegro_finger(name), FINGER_SLICES[name]
        qs = q_open[sl] + s[:, None] * (q_closed[sl] - q_open[sl])
        gap = _signed_gap(mesh, np.array([finger.point(q) for q in qs]))
        if gap[0] <= 0:
            raise PlanningError(f"the {name} tip starts inside {grasp_object.name} at the grasp pose")
        if not np.any(gap <= 0):
            raise PlanningError(f"the {name} tip closes without touching {grasp_object.name} "
                                f"(closest {1e3 * gap.min():.1f} mm)")
        k = int(np.argmax(gap <= 0))
        # linear interpolation of the gap between the last sample outside and the first inside
        u = s[k - 1] + (s[k] - s[k - 1]) * gap[k - 1] / (gap[k - 1] - gap[k])
        touch[name] = float(u)
        points[name] = finger.point(q_open[sl] + u * (q_closed[sl] - q_open[sl]))
    import trimesh

    closest, _, _ = trimesh.proximity.closest_point(mesh, points["index"][None])
    n = points["index"] - closest[0]
    n /= np.linalg.norm(n)
    master = points["index"] - squeeze * n
    thumb, sl = allegro_finger("thumb"), FINGER_SLICES["thumb"]
    # squeeze the thumb by the same depth along its closing path
    step = np.linalg.norm(thumb.point(q_open[sl] + (touch["thumb"] + 1e-3) * (q_closed[sl] - q_open[sl]))
                          - points["thumb"]) / 1e-3
    u_thumb = min(1.0, touch["thumb"] + squeeze / max(step, 1e-6))
    return FingertipContacts(master, touch, q_open[sl] + u_thumb * (q_closed[sl] - q_open[sl]))


def master_path_fraction(plan) -> np.ndarray:
    """Per trajectory sample, the fraction of the master's tip path covered (0 → 1)."""
    finger, sl = allegro_finger("index"), FINGER_SLICES["index"]
    tips = np.array([finger.point(q[sl]) for q in plan.trajectory.positions])
    length = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(tips, axis=0), axis=1))]
    return length / length[-1] if length[-1] > 0 else np.ones(len(length))


class PipelineEnclosePlanner(EncloseKnotPlanner):
    """:class:`~drake_grasp.enclose.system.EncloseKnotPlanner` for the fingertip grasp,
    planning once, when its ``enabled`` input first goes high.

    Plans the ``cylindrical`` preshape with the ring started like the middle, then
    replaces the ring's rows with its measured start and those of each finger in
    ``timed`` (the thumb; for an HFTS grasp also the middle) with a joint-linear path to
    its target timed by :func:`master_path_fraction` (module docstring).

    Ports: those of EncloseKnotPlanner, then input ``enabled`` (1): > 0.5 from the
    enclose phase on. Before it, no plan is made and the output holds ``preshape_q``:
    the sequencer's switch reaches the planner one sample after it reaches the hand
    selector, and the base planner's initial output (zeros) would snap the hand.

    Args:
        timed: ``{finger name: its contact configuration (4, rad)}``, or the thumb's
            configuration alone (4,).
        preshape_q: the hand held before the plan (16, rad).
        fallbacks: preshapes tried, in order, when the input's does not converge.
    """

    def __init__(self, timed, preshape_q, *, fallbacks=("hook", "pinch", "fingertip"), **kwargs):
        kwargs.setdefault("check_collisions", False)  # the ring's stand-in path would be checked, not the hand's
        super().__init__(**kwargs)
        if not isinstance(timed, dict):
            timed = {"thumb": timed}
        self._timed = {name: np.asarray(q, float) for name, q in timed.items()}
        self._preshape_q = np.asarray(preshape_q, float)
        self._fallbacks = tuple(fallbacks)
        self._enabled = self.DeclareVectorInputPort("enabled", 1)

    def _update(self, context, state):
        if self._enabled.Eval(context)[0] > 0.5:
            super()._update(context, state)
        elif context.get_abstract_state(0).get_value()[1] is None:  # not planned yet: hold the preshape
            state.get_mutable_abstract_state(0).set_value(self._hold(self._preshape_q, context.get_time(), "", None))

    def plan(self, kind, contact, hand_q, t0: float = 0.0):
        """The plan of :class:`~drake_grasp.enclose.system.EncloseKnotPlanner`, with the
        ring and the timed fingers replaced (class docstring). Only the master's path is
        kept from the planner, so if its slaves cannot follow their coupling for ``kind``
        the other preshapes of ``fallbacks`` are tried in turn (the status message names
        the one used)."""
        from pydrake.trajectories import PiecewisePolynomial

        hand_q = np.asarray(hand_q, float)
        start = hand_q.copy()
        # stand-in starts for planner slaves whose rows are replaced: the ring (and a timed
        # middle) start like the finger next to them, so that their parallel paths exist
        if "middle" in self._timed:
            start[FINGER_SLICES["middle"]] = hand_q[FINGER_SLICES["index"]]
        start[FINGER_SLICES["ring"]] = start[FINGER_SLICES["middle"]]
        tried = []
        for k in dict.fromkeys([kind, *self._fallbacks]):
            _, _, status, _ = super().plan(k, contact, start, t0)
            if status.ok:
                break
            tried.append(f"{k}: {status.message}")
        if not status.ok:
            # hold the measured hand (not the ring's stand-in): the supervisor then closes it
            status.message = "; ".join(tried)
            return kind, contact, status, self._constant(hand_q, t0)
        if tried:
            status.message = f"planned as {k} ({'; '.join(tried)})"
        plan = status.plan
        q = plan.trajectory.positions.copy()
        q[:, FINGER_SLICES["ring"]] = hand_q[FINGER_SLICES["ring"]]
        phi = master_path_fraction(plan)[:, None]
        for name, target in self._timed.items():
            sl = FINGER_SLICES[name]
            q[:, sl] = hand_q[sl] + phi * (target - hand_q[sl])
        traj = PiecewisePolynomial.FirstOrderHold(t0 + plan.trajectory.times, q.T)
        return kind, contact, status, traj
