"""Local functional mapping (Kang & Ikeuchi §IV.C, Fig. 7): virtual fingers → Allegro fingers.

The Allegro's fingers are labelled a priori, as in the paper: the thumb is the primary finger,
index, middle and ring the secondary fingers, and the palm the passive "finger". The palm VF
maps to the palm and the thumb's VF to the thumb. The touching human secondary fingers, in
their order across the hand, take the Allegro secondary fingers in order; with four human
secondary fingers and three Allegro ones, the little finger's contact goes to the ring finger,
so its VF keeps one Allegro finger fewer (Table I: a five-fingered prismatic grasp's
{F3, F4, F5} becomes {F3, F4} on the four-fingered Utah/MIT hand).
"""

from __future__ import annotations

__all__ = ["ALLEGRO_ROLES", "allegro_assignment"]

ALLEGRO_ROLES = {"thumb": "primary", "index": "secondary", "middle": "secondary", "ring": "secondary",
                 "palm": "palm"}
SECONDARY = ("index", "middle", "ring")


def allegro_assignment(virtual_fingers) -> list[dict]:
    """Per VF: its name, cohesive index, human fingers and Allegro fingers (a Table I row)."""
    human = [f for vf in virtual_fingers for f in vf.fingers if f not in ("palm", "thumb")]
    robot = {f: SECONDARY[min(i, len(SECONDARY) - 1)] for i, f in enumerate(human)}
    rows = []
    for vf in virtual_fingers:
        allegro = []
        for f in vf.fingers:
            a = f if f in ("palm", "thumb") else robot[f]
            if a not in allegro:
                allegro.append(a)
        rows.append({"vf": vf.name, "cohesive_index": round(vf.cohesive_index, 4), "human": list(vf.fingers),
                     "allegro": allegro})
    return rows
