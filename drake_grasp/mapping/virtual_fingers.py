"""Real → virtual fingers and the cohesive index (Kang & Ikeuchi §III.C, §IV.C).

A virtual finger (VF) is a group of real fingers acting alike against the object. The paper
defers the definitions to Kang & Ikeuchi (1993); ours (docs/mapping.md):

* a real finger's **effective normal** is the unit sum of the object normals at its contacts;
* a VF's **cohesive index** is the mean resultant length of its fingers' effective normals,
  ``C = ‖Σ_k n_k‖ / |VF|`` — 1 when the fingers push exactly alike, falling as they spread
  (two fingers at angle φ: ``cos(φ/2)``);
* the thumb is its own VF (the primary finger, §IV.C), and so is the palm; the other touching
  fingers are split into runs of neighbours, the fewest runs whose cohesive indices are all at
  least ``MIN_VF_COHESION`` (ties: the largest product of indices);
* the **grasp cohesive index** is the cohesive index of all touching fingers other than the
  thumb taken as one VF (1 with fewer than two): what Fig. 4 thresholds.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

__all__ = ["MIN_VF_COHESION", "VirtualFinger", "cohesive_index", "group_virtual_fingers"]

MIN_VF_COHESION = 0.85  # cos 31.8°: fingers whose normals spread wider act as different VFs


@dataclasses.dataclass(frozen=True)
class VirtualFinger:
    """A virtual finger: its real fingers (names), cohesive index and unit mean normal (object frame)."""

    name: str
    fingers: tuple[str, ...]
    cohesive_index: float
    normal: tuple[float, float, float]

    def to_json(self) -> dict:
        return {"name": self.name, "fingers": list(self.fingers), "cohesive_index": round(self.cohesive_index, 4),
                "normal": [round(float(x), 4) for x in self.normal]}


def cohesive_index(normals) -> float:
    """Mean resultant length ‖Σ n_k‖ / N of unit normals (N, 3); 1.0 for one normal."""
    n = np.asarray(normals, float).reshape(-1, 3)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    return float(np.linalg.norm(n.sum(axis=0)) / len(n))


def _unit_mean(normals) -> tuple[float, float, float]:
    s = np.asarray(normals, float).sum(axis=0)
    return tuple(float(x) for x in s / max(np.linalg.norm(s), 1e-12))


def _partitions(m: int):
    """Every split of 0..m-1 into runs of neighbours, as lists of index tuples."""
    for cuts in itertools.product((False, True), repeat=max(m - 1, 0)):
        groups, cur = [], [0]
        for i, cut in enumerate(cuts, start=1):
            if cut:
                groups.append(tuple(cur))
                cur = []
            cur.append(i)
        groups.append(tuple(cur))
        yield groups


def group_virtual_fingers(finger_normals: dict, palm_normal=None, *, finger_order=None) -> list[VirtualFinger]:
    """The VFs of a grasp from each touching finger's effective normal (module docstring).

    Args:
        finger_normals: finger name -> unit effective normal (3,), touching fingers only.
        palm_normal: the palm's effective normal, or None when the palm does not touch.
        finger_order: the fingers' order across the hand (neighbours are grouped); default the
            human order thumb, index, middle, ring, little.
    """
    order = finger_order or ("thumb", "index", "middle", "ring", "little")
    vfs = []
    if palm_normal is not None:
        vfs.append(VirtualFinger("palm", ("palm",), 1.0, _unit_mean([palm_normal])))
    if order[0] in finger_normals:
        vfs.append(VirtualFinger("VF1", (order[0],), 1.0, _unit_mean([finger_normals[order[0]]])))
    rest = [f for f in order[1:] if f in finger_normals]
    if rest:
        best = None
        for groups in _partitions(len(rest)):
            c = [cohesive_index([finger_normals[rest[i]] for i in g]) for g in groups]
            key = (not all(x >= MIN_VF_COHESION for x in c), len(groups), -float(np.prod(c)))
            if best is None or key < best[0]:
                best = (key, groups, c)
        for g, c in zip(best[1], best[2]):
            names = tuple(rest[i] for i in g)
            vfs.append(VirtualFinger(f"VF{len([v for v in vfs if v.name != 'palm']) + 1}", names, c,
                                     _unit_mean([finger_normals[f] for f in names])))
    return vfs
