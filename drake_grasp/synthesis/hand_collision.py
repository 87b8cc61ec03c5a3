"""Hand-versus-object and hand-versus-table checks on the Allegro's collision boxes (numpy).

The hand is the collision boxes of :mod:`drake_grasp.models.allegro` (palm, every finger segment, the thumb's
base bracket, the mount plate as a box around its cylinder) plus a box standing in for
the iiwa wrist behind the mount (0.10 x 0.10 x 0.12 m; the arm links are cylinders of
radius <= 0.06 m there), and the tip spheres of the fingers that take no contact. The
object is its sampled surface and its convex parts (``GraspObject.parts``).

A hand pose collides when

* an object surface sample lies inside a box shrunk by ``tolerance`` (m), or
* a box vertex or centre lies inside a convex part by more than ``tolerance``
  (catches boxes that a sparse surface sample would miss), or
* a free fingertip sphere holds a surface sample.

The contact fingers' tip spheres touch by design, and so do the ends of their distal
boxes (the box corners stand 4.9 mm out of the 12 mm sphere): surface samples within
1.5 r of a contact fingertip centre are ignored for that finger's distal box, and so are
the box's own corners within 1.5 r of it in the convex-part test (before, a corner 1.5–1.9 mm
inside the bottle next to the contact rejected 34 of 37 rivella grasps at T_p = 10 that the
sample test let through; the rule is now the same for both tests). The table
is the plane z = 0 of the object frame (objects stand on it): every box vertex and
sphere must be ``table_clearance`` above it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.models.allegro import ADAPTER, GRASP_FINGERS, JOINT_SLICES, PALM_BOX, SEGMENT_SECTION, THUMB_BRACKET, \
    TIP_RADIUS
from drake_grasp.models.allegro_fk import allegro_fingers, axis_rotations

__all__ = ["BOX_CORNERS", "HandBoxes", "HandCollisionChecker", "hand_boxes"]

BOX_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
"""(8, 3) the corners of the unit box [-1, 1]³: a box's vertices are centre + R (corners · half size)."""
WRIST_BOX = (np.array([0.10, 0.10, 0.12]), np.array([0.0, 0.0, -0.02 - 0.06]))


@dataclasses.dataclass(frozen=True)
class HandBoxes:
    """Boxes in H at one hand configuration: rotations (k, 3, 3), centres (k, 3), half sizes (k, 3),
    the finger each belongs to ('' for palm/mount/wrist), whether it is a distal link, and the
    four tip-sphere centres (index, middle, ring, thumb order of ``names``)."""

    rotations: np.ndarray
    centres: np.ndarray
    half: np.ndarray
    finger: tuple[str, ...]
    distal: np.ndarray
    tips: dict


def hand_boxes(hand_q: np.ndarray) -> HandBoxes:
    """The hand's collision boxes in H for a 16-joint configuration (rad)."""
    hand_q = np.asarray(hand_q, float)
    rots, cens, halves, owner, distal, tips = [], [], [], [], [], {}
    palm_size, palm_centre = PALM_BOX
    a = ADAPTER
    for size, centre in ((palm_size, palm_centre),
                         ((2 * a["radius"], 2 * a["radius"], a["length"]), (0, 0, -a["length"] / 2)),
                         WRIST_BOX):
        rots.append(np.eye(3))
        cens.append(np.asarray(centre, float))
        halves.append(np.asarray(size, float) / 2)
        owner.append("")
        distal.append(False)
    section = np.asarray(SEGMENT_SECTION, float)
    for name, f in allegro_fingers().items():
        q = hand_q[JOINT_SLICES[name]]
        R, p = f.R_base, f.p_base
        for k in range(4):
            R = R @ axis_rotations(f.axes[k], np.array([q[k]]))[0]
            seg = f.offsets[k]
            if name == "thumb" and k == 0:
                size, centre = np.array(THUMB_BRACKET), seg / 2
            else:
                length = float(np.linalg.norm(seg))
                size, centre = np.array([section[0], section[1], length]), np.array([0, 0, length / 2])
            rots.append(R)
            cens.append(p + R @ centre)
            halves.append(size / 2)
            owner.append(name)
            distal.append(k == 3)
            p = p + R @ seg
        tips[name] = p
    return HandBoxes(np.array(rots), np.array(cens), np.array(halves), tuple(owner), np.array(distal), tips)


class HandCollisionChecker:
    """Collision and table checks of hand poses against one object.

    Args:
        surface_points: (n, 3) object surface samples, object frame (m).
        parts: convex parts (``trimesh.Trimesh``) of the object, same frame.
        tolerance: allowed penetration (m).
        table_clearance: required height of the hand above the table plane z = 0 (m).
    """

    def __init__(self, surface_points: np.ndarray, parts=(), *, tolerance: float = 0.001,
                 table_clearance: float = 0.005):
        self.surface = np.asarray(surface_points, float)
        self._surface_T = np.ascontiguousarray(self.surface.T)
        self.tolerance = float(tolerance)
        self.table_clearance = float(table_clearance)
        self._planes = []
        for part in parts:
            normals = np.asarray(part.face_normals, float)
            offsets = np.einsum("ij,ij->i", normals, np.asarray(part.triangles_center, float))
            self._planes.append((normals, offsets))
        self._box_lo, self._box_hi = np.full(3, np.inf), np.full(3, -np.inf)
        for part in parts:
            self._box_lo = np.minimum(self._box_lo, np.asarray(part.vertices).min(axis=0) - tolerance)
            self._box_hi = np.maximum(self._box_hi, np.asarray(part.vertices).max(axis=0) + tolerance)
        # per part: its bounding box grown by the tolerance (a probe outside it is outside the part)
        self._part_lo = np.array([np.asarray(part.vertices).min(axis=0) - tolerance for part in parts]).reshape(-1, 3)
        self._part_hi = np.array([np.asarray(part.vertices).max(axis=0) + tolerance for part in parts]).reshape(-1, 3)

    def check(self, R_OH: np.ndarray, p_OH: np.ndarray, hand_q: np.ndarray,
              contact_fingers=GRASP_FINGERS, *, boxes: HandBoxes | None = None) -> dict:
        """Whether the hand at X_OH = (R_OH, p_OH) with ``hand_q`` is clear of object and table.

        ``p_OH`` may also be (P, 3) palm positions (one orientation, e.g. the poses of a straight
        approach): then "clear" means clear at every one, tested in one pass.

        All boxes are tested against all surface samples in one vectorised pass.
        ``boxes`` (``hand_boxes(hand_q)``) may be passed to reuse them across poses.

        Returns:
            dict with ``object_clear``, ``table_clear`` (bools), ``penetration`` (m, the
            deepest surface sample inside a box beyond the tolerance, 0 if none) and
            ``lowest`` (m, the lowest hand point above the table).
        """
        boxes = hand_boxes(hand_q) if boxes is None else boxes
        tips = np.array(list(boxes.tips.values()))
        verts_H = boxes.centres[:, None, :] + np.einsum("kij,kcj->kci", boxes.rotations,
                                                        BOX_CORNERS[None] * boxes.half[:, None, :])
        # Coordinates first, samples last: numpy's inner loops then run over the samples
        # (an inner axis of length 3 made this ~30x slower).
        positions = np.atleast_2d(np.asarray(p_OH, float))  # (P, 3)
        pts_H = np.concatenate([R_OH.T @ (self._surface_T - p[:, None]) for p in positions], axis=1)  # (3, P n) in H
        # Only samples in the bounding box of all boxes and tip spheres can be inside one
        # (same result, ~half the samples at a grasp pose).
        lo = np.minimum(verts_H.min(axis=(0, 1)), tips.min(axis=0) - TIP_RADIUS)[:, None]
        hi = np.maximum(verts_H.max(axis=(0, 1)), tips.max(axis=0) + TIP_RADIUS)[:, None]
        pts_H = pts_H[:, np.all((pts_H >= lo) & (pts_H <= hi), axis=0)]
        tip_names = list(boxes.tips)
        diff = pts_H[None] - tips[:, :, None]
        tip_dist = np.sqrt(diff[:, 0] ** 2 + diff[:, 1] ** 2 + diff[:, 2] ** 2)  # (4, n)
        local = np.swapaxes(boxes.rotations, 1, 2) @ (pts_H[None] - boxes.centres[:, :, None])  # (k, 3, n)
        d = boxes.half[:, :, None] - np.abs(local)
        depth = np.minimum(np.minimum(d[:, 0], d[:, 1]), d[:, 2])  # (k, n), > 0 inside
        inside = depth > self.tolerance
        for i in np.flatnonzero(boxes.distal):
            if boxes.finger[i] in contact_fingers:
                inside[i] &= tip_dist[tip_names.index(boxes.finger[i])] >= 1.5 * TIP_RADIUS
        worst = float(depth[inside].max()) if np.any(inside) else 0.0
        free = [k for k, name in enumerate(tip_names) if name not in contact_fingers]
        if free:
            sphere_depth = TIP_RADIUS - tip_dist[free]
            if np.any(sphere_depth > self.tolerance):
                worst = max(worst, float(sphere_depth.max()))
        # Box vertices and centres inside a convex part; as for the samples, the end of a
        # contact finger's distal box (its points within 1.5 r of the tip centre) may touch.
        probe_H = np.concatenate([verts_H.reshape(-1, 3), boxes.centres])  # 8 corners per box, then the centres
        keep = np.ones(len(probe_H), bool)
        for i in np.flatnonzero(boxes.distal):
            if boxes.finger[i] in contact_fingers:
                rows = np.r_[8 * i:8 * i + 8, 8 * len(boxes.half) + i]
                keep[rows] = np.linalg.norm(probe_H[rows] - boxes.tips[boxes.finger[i]], axis=1) >= 1.5 * TIP_RADIUS
        probe_H = probe_H[keep]
        probe_O = (probe_H @ R_OH.T + positions[:, None, :]).reshape(-1, 3)
        near = np.all((probe_O > self._box_lo) & (probe_O < self._box_hi), axis=1)  # within the parts' bounds
        if self._planes and np.any(near):
            # Per part, a probe's depth is -max over its faces of the signed distance; only the
            # probes within the part's bounding box can be inside it.
            probes = probe_O[near]
            member = np.all((probes[:, None] > self._part_lo) & (probes[:, None] < self._part_hi), axis=2)
            deepest = 0.0
            for k in np.flatnonzero(member.any(axis=0)):
                normals, offsets = self._planes[k]
                signed = probes[member[:, k]] @ normals.T - offsets  # (probes, faces)
                deepest = max(deepest, -float(signed.max(axis=1).min()))
            if deepest > self.tolerance:
                worst = max(worst, deepest)
        # the lowest box corner or tip sphere point above the table, over the positions
        low_H = np.concatenate([verts_H.reshape(-1, 3) @ R_OH[2], tips @ R_OH[2] - TIP_RADIUS])
        lowest = float(low_H.min() + positions[:, 2].min())
        return {"object_clear": worst == 0.0, "table_clear": lowest >= self.table_clearance,
                "penetration": worst, "lowest": lowest}
