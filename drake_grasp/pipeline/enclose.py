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
so that it arrives with the master at the same vanishing speed ((1 − t/T)^p). The
builder makes these the planner's options (``held_fingers``, ``timed_fingers``,
``fallbacks``; :mod:`drake_grasp.enclose.replaced`).

Geometry (:func:`fingertip_contacts`) uses the object's mesh posed in H, from the grasp
pose planned before the simulation; the tip spheres' first touch along the grasp's
closing path (preshape → closed, joint-linear), pushed ``squeeze`` further in.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.enclose.allegro_kinematics import TIP_RADIUS, allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES
from drake_grasp.errors import PlanningError

PRESHAPE_KIND = "cylindrical"
SQUEEZE = 0.001  # m past the first touch (as the enclose experiment's)
FALLBACKS = ("hook", "pinch", "fingertip")  # preshapes tried when the cylindrical plan fails
HELD_FINGERS = ("ring",)  # the ring keeps its preshape, as in the grasp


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
