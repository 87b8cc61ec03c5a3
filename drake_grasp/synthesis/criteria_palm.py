"""Palm poses X_OH for the criteria planner, which plans at a fixed palm pose (assumption 4).

* :func:`default_palm_poses`: the palm facing the object's vertical axis from ``azimuths``
  directions (palm normal x_H horizontal), rolled about x_H by ``rolls``; each placed as the HFTS
  arm map places its orientations (:class:`~drake_grasp.synthesis.arm_reach.ArmReach`): the
  reachability table's median fingertip centroid (in H) on the object's centre of mass, moved
  towards the palm for an object longer along the approach than wide (:func:`grasp_centre`), then
  backed off along -x_H in ``backoff`` steps until the palm, mount, wrist and the straight ring
  finger are clear of the object and the table.
* :func:`arm_palm_poses`: the same placement for orientations of an arm map that the iiwa reaches
  at the object's placement, within ``max_angle`` of a preferred approach direction (as HFTS's
  ``approach_direction``), the palm normal at most ``max_up`` upwards; up to ``count`` spread
  ones (farthest-point order from the one nearest the approach direction).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.synthesis.hand_collision import hand_boxes

__all__ = ["PalmPose", "arm_palm_poses", "default_palm_poses", "grasp_centre", "place_palm"]

_OPEN = np.zeros(16)  # straight fingers: the palm test only uses palm, mount, wrist and ring boxes


@dataclasses.dataclass(frozen=True)
class PalmPose:
    """A palm pose in the object frame: rotation (3, 3) and position (3,) m."""

    R_OH: np.ndarray
    p_OH: np.ndarray


def _palm_clear(checker, R_OH: np.ndarray, p_OH: np.ndarray) -> bool:
    boxes = hand_boxes(_OPEN)
    keep = [i for i, owner in enumerate(boxes.finger) if owner in ("", "ring")]
    pts_H = (checker.surface - p_OH) @ R_OH
    for b in keep:
        local = (pts_H - boxes.centres[b]) @ boxes.rotations[b]
        if np.any((boxes.half[b] - np.abs(local)).min(axis=1) > checker.tolerance):
            return False
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    verts = boxes.centres[keep][:, None] + np.einsum("kij,kcj->kci", boxes.rotations[keep],
                                                     signs[None] * boxes.half[keep][:, None])
    return float((verts.reshape(-1, 3) @ R_OH.T + p_OH)[:, 2].min()) >= checker.table_clearance


def place_palm(R_OH, centre, palm_offset_H, checker, *, backoff: float = 0.005, max_backoff: float = 0.12):
    """The palm pose of orientation R_OH (module doc), or None if no stand-off is clear."""
    R_OH = np.asarray(R_OH, float)
    p = np.asarray(centre, float) - R_OH @ np.asarray(palm_offset_H, float)
    for step in range(int(round(max_backoff / backoff)) + 1):
        q = p - step * backoff * R_OH[:, 0]
        if _palm_clear(checker, R_OH, q):
            return PalmPose(R_OH, q)
    return None


def grasp_centre(grasp_object, R_OH) -> np.ndarray:
    """Where the fingertips' median centroid goes for palm orientation R_OH (O frame, m).

    The centre of mass, moved towards the palm by max(0, h − w): h the object's extent from the
    centre of mass towards the palm (along −x_H), w its smaller half-width across the palm (y_H,
    z_H). The centroid is then the centre of a ball as wide as the object touching its near face,
    so an object long along the approach (a cylinder from above) is grasped near its end rather
    than around its middle, where the fingers would have to pass through the near face; an object
    no longer than wide keeps the centre of mass.
    """
    R_OH = np.asarray(R_OH, float)
    c = np.asarray(grasp_object.com, float)
    d = np.asarray(grasp_object.mesh.vertices, float) - c
    near = float((d @ -R_OH[:, 0]).max())
    width = 0.5 * min(float(np.ptp(d @ R_OH[:, 1])), float(np.ptp(d @ R_OH[:, 2])))
    return c - max(0.0, near - width) * R_OH[:, 0]


def _palm_offset(table) -> np.ndarray:
    return np.median(table.centres.mean(axis=1), axis=0)


def default_palm_poses(grasp_object, table, checker, *, azimuths: int = 8, rolls=(-90.0, 0.0, 90.0)) -> list:
    """Palm poses around the object (module doc), ordered by roll then azimuth."""
    out = []
    offset = _palm_offset(table)
    for roll in np.radians(rolls):
        for phi in 2 * np.pi * np.arange(azimuths) / azimuths:
            x = -np.array([np.cos(phi), np.sin(phi), 0.0])
            up = np.array([0.0, 0.0, 1.0])
            z = np.cos(roll) * up + np.sin(roll) * np.cross(x, up)
            R = np.stack([x, np.cross(z, x), z], axis=1)
            pose = place_palm(R, grasp_centre(grasp_object, R), offset, checker)
            if pose is not None:
                out.append(pose)
    return out


def arm_palm_poses(grasp_object, table, checker, reach, *, approach_direction=None, max_angle: float = 1.4,
                   max_up: float = 0.5, count: int = 16) -> list:
    """Palm poses of the arm map ``reach`` (:class:`~drake_grasp.synthesis.arm_reach.ArmReach`), module doc."""
    R = np.asarray(reach.map_rotations, float)
    if not len(R):
        return []
    x = R[:, :, 0]
    keep = x[:, 2] <= max_up
    if approach_direction is not None:
        a = np.asarray(approach_direction, float)
        keep &= x @ (a / np.linalg.norm(a)) >= np.cos(max_angle)
    R = R[keep]
    if not len(R):
        return []
    first = 0 if approach_direction is None else int(np.argmax(R[:, :, 0] @ np.asarray(approach_direction, float)))
    chosen, dist = [first], np.linalg.norm((R - R[first]).reshape(len(R), -1), axis=1)
    offset = _palm_offset(table)
    out = []
    while len(out) < count and len(chosen) <= len(R):
        pose = place_palm(R[chosen[-1]], grasp_centre(grasp_object, R[chosen[-1]]), offset, checker)
        if pose is not None:
            out.append(pose)
        if len(chosen) == len(R):
            break
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm((R - R[nxt]).reshape(len(R), -1), axis=1))
    return out
