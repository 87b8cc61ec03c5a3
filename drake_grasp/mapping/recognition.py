"""Grasp recognition (Kang & Ikeuchi §III): the contact web, virtual fingers, the cohesive index
and the grasp class of Figs. 2–4, collected in the grasp abstraction hierarchy (Fig. 5).

The hand is held still relative to the object through the manipulation phase, so the hand's
keypoints are expressed in the object frame O frame by frame (with the per-frame object pose
if the demonstration has one; otherwise the object is taken to move with the hand from the end
of the grasp phase); the hand is rigid then, so the frames are registered and averaged
(:func:`grasp_configuration`) and tracking noise averages out over the phase. The contact web is the set of capsule contact spans
(:func:`~drake_grasp.mapping.capsules.pad_capsules`) within ``CONTACT_TOL`` of the surface,
each with the nearest surface point and its normal; the thumb metacarpal lies in the thenar
eminence and counts as palm. Classification (taxonomy module for the classes):

* volar iff the palm touches; then thumb abduction below ``ADDUCTED_DEG`` → cylindrical power
  with the thumb adducted; else grasp cohesive index ≥ ``CYLINDRICAL_COHESION`` → cylindrical
  power, below → spherical power;
* non-volar with only distal segments touching: two fingers → pinch; grasp cohesive index ≥
  ``PRISMATIC_COHESION`` → prismatic; three fingers → tripod; more → disc;
* non-volar otherwise: no thumb → hook; thumb and index only → lateral pinch; else composite.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.mapping.capsules import CAPSULE_FINGER, CAPSULE_SEGMENT, capsule_names, hand_capsules, pad_capsules
from drake_grasp.mapping.functional import allegro_assignment
from drake_grasp.mapping.hand_ik import glove_from_keypoints
from drake_grasp.mapping.hand_model import FINGER_NAMES, estimate_hand_length
from drake_grasp.mapping.taxonomy import taxonomy_path
from drake_grasp.mapping.virtual_fingers import VirtualFinger, cohesive_index, group_virtual_fingers

__all__ = ["Contact", "GraspDescription", "classify", "contact_web", "grasp_configuration", "recognise"]

CONTACT_TOL = 0.0035  # m
ADDUCTED_DEG = 25.0
CYLINDRICAL_COHESION = 0.91
PRISMATIC_COHESION = 0.9


@dataclasses.dataclass(frozen=True)
class Contact:
    """One edge end of the contact web: a hand segment on the object (object frame O, m)."""

    finger: str  # thumb … little, or palm
    segment: int  # 0 proximal … 2 distal; -1 palm
    point: np.ndarray
    normal: np.ndarray  # outward object normal
    distance: float  # signed capsule–surface distance, m

    def to_json(self) -> dict:
        return {"finger": self.finger, "segment": self.segment, "point_m": np.round(self.point, 4).tolist(),
                "normal": np.round(self.normal, 4).tolist(), "distance_mm": round(1000 * self.distance, 2)}


@dataclasses.dataclass
class GraspDescription:
    """The grasp abstraction hierarchy (Fig. 5), top to bottom: class and its taxonomy path,
    virtual fingers with the cohesive indices, the contact web, then the hand posture (glove
    angles, rad) and pose X_OH in the object frame."""

    grasp_class: str
    taxonomy: tuple[str, ...]
    virtual_fingers: list[VirtualFinger]
    grasp_cohesive_index: float
    thumb_abduction_deg: float
    contacts: list[Contact]
    glove: np.ndarray
    X_OH: np.ndarray
    keypoints_O: np.ndarray  # (21, 3) the grasp configuration, object frame

    @property
    def volar(self) -> bool:
        return self.taxonomy[0] == "volar"

    def to_json(self) -> dict:
        return {"grasp_class": self.grasp_class, "taxonomy": list(self.taxonomy),
                "virtual_fingers": [v.to_json() for v in self.virtual_fingers],
                "cohesive_index": round(self.grasp_cohesive_index, 4),
                "allegro_mapping": allegro_assignment(self.virtual_fingers),
                "thumb_abduction_deg": round(self.thumb_abduction_deg, 1),
                "contacts": [c.to_json() for c in self.contacts]}


PALM_POINTS = (0, 1, 5, 9, 13, 17)  # rigid while the fingers move


def _smoothed(demo) -> np.ndarray:
    """Keypoints smoothed in time for the hand length (raw noise lengthens bones by ~σ²/ℓ)."""
    from scipy.signal import savgol_filter

    from drake_grasp.mapping.segmentation import smoothing_window

    return savgol_filter(demo.keypoints, smoothing_window(demo.t), 2, axis=0)


def _kabsch(P: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, p minimising Σ‖R P_i + p − Q_i‖² over point sets (N, 3)."""
    cp, cq = P.mean(axis=0), Q.mean(axis=0)
    U, _, Vt = np.linalg.svd((P - cp).T @ (Q - cq))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cq - R @ cp


def _rigid_mean(kp: np.ndarray, iterations: int = 3) -> np.ndarray:
    """(21, 3) mean of frames (T, 21, 3) of a rigidly moving hand, each registered onto the
    running mean (Procrustes with all 21 points), expressed where frame 0 is."""
    mean = kp[0]
    for _ in range(iterations):
        aligned = [p @ R.T + t for p in kp for R, t in [_kabsch(p, mean)]]
        mean = np.mean(aligned, axis=0)
    return mean


def grasp_configuration(demo, segments, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grasp in O: glove angles (20,), X_OH (4, 4) and keypoints (21, 3).

    Through the manipulation phase the grasping hand is rigid: every frame is registered onto
    the others by its 21 keypoints and averaged (noise falls as 1/√T); the average is placed
    at the grasp by its palm points' fit to their median over the grasp phase (the palm is
    still while the fingers close). The glove angles are the hand model's fit
    (:func:`~drake_grasp.mapping.hand_ik.glove_from_keypoints`); the keypoints returned are
    the averaged ones (the fit would add the hand-length estimate's error). With a per-frame
    object pose the frames are first expressed in O.
    """
    b1, b2, b3 = segments.frames
    frames = np.arange(b2, b3) if b3 - b2 >= 3 else np.arange(max(b1, b2 - 3), b2)
    kp = demo.keypoints
    if demo.object_pose_given_per_frame:
        X = demo.object_pose[frames]
        kp_O = _rigid_mean(np.einsum("tji,tkj->tki", X[:, :3, :3], kp[frames] - X[:, None, :3, 3]))
    else:
        config = _rigid_mean(kp[frames])
        palm = np.median(kp[b1:b2][:, PALM_POINTS], axis=0) if b2 - b1 >= 2 else kp[b2, PALM_POINTS]
        R, p = _kabsch(config[list(PALM_POINTS)], palm)
        X_OW = np.linalg.inv(demo.object_pose[0])
        kp_O = (config @ R.T + p) @ X_OW[:3, :3].T + X_OW[:3, 3]
    glove, X, _ = glove_from_keypoints(kp_O[None], length=length, hand=demo.hand)
    return glove[0], X[0], kp_O


def contact_web(surface, keypoints_O: np.ndarray) -> list[Contact]:
    """Contacts of the hand at keypoints (21, 3) in O with the object surface."""
    a, b, r = hand_capsules(keypoints_O)
    a, b = pad_capsules(a, b)
    sd, idx = surface.capsule_distance(a, b, r)
    names = capsule_names()
    out = []
    for c in np.flatnonzero(sd < CONTACT_TOL):
        thenar = names[c] == "thumb_0"
        finger = "palm" if CAPSULE_FINGER[c] == 5 or thenar else FINGER_NAMES[CAPSULE_FINGER[c]]
        out.append(Contact(finger, -1 if finger == "palm" else int(CAPSULE_SEGMENT[c]), surface.points[idx[c]].copy(),
                           surface.normals[idx[c]].copy(), float(sd[c])))
    return out


def classify(contacts: list[Contact], thumb_abduction_deg: float) -> tuple[str, list[VirtualFinger], float]:
    """(grasp class, virtual fingers, grasp cohesive index) of a contact web (module docstring)."""
    normals = {}
    for c in contacts:
        normals.setdefault(c.finger, []).append(c.normal)
    effective = {f: np.asarray(v).sum(axis=0) / max(np.linalg.norm(np.asarray(v).sum(axis=0)), 1e-12)
                 for f, v in normals.items()}
    palm = effective.pop("palm", None)
    vfs = group_virtual_fingers(effective, palm)
    others = [effective[f] for f in FINGER_NAMES[1:] if f in effective]
    c_grasp = cohesive_index(others) if len(others) >= 2 else 1.0
    touching = [f for f in FINGER_NAMES if f in effective]
    if palm is not None:
        if thumb_abduction_deg < ADDUCTED_DEG:
            cls = "cylindrical_power_adducted"
        else:
            cls = "cylindrical_power" if c_grasp >= CYLINDRICAL_COHESION else "spherical_power"
    elif all(c.segment == 2 for c in contacts) and "thumb" in effective:
        n = len(touching)
        cls = ("pinch" if n == 2 else "prismatic" if c_grasp >= PRISMATIC_COHESION
               else "tripod" if n == 3 else "disc")
    elif "thumb" not in effective:
        cls = "hook"
    else:
        cls = "lateral_pinch" if touching == ["thumb", "index"] else "composite"
    return cls, vfs, c_grasp


def recognise(demo, segments, surface) -> GraspDescription:
    """The grasp of a segmented demonstration on the object ``surface`` (its ObjectSurface)."""
    length = demo.hand_length or estimate_hand_length(_smoothed(demo))
    glove, X_OH, kp_O = grasp_configuration(demo, segments, length)
    contacts = contact_web(surface, kp_O)
    abduction = float(np.degrees(glove[0]))
    cls, vfs, c = classify(contacts, abduction)
    return GraspDescription(cls, taxonomy_path(cls), vfs, c, abduction, contacts, glove, X_OH, kp_O)
