"""Grasp recipes of the generated demonstrations: one per grasp class of Kang & Ikeuchi
Figs. 2–4, each a catalogue object, a hand placement and a closing rule for the human model.

A recipe returns the grasp glove angles, the hand pose X_OH in the object frame and the
fingers meant to touch. Volar grasps and the hook/composite grasps are closed by
successive flexion (:func:`~drake_grasp.mapping.human_grasps.wrap_fingers`), the hook by pulling a
hooked hand onto the handle; fingertip and
lateral grasps are fitted to chosen surface points
(:func:`~drake_grasp.mapping.human_grasps.fit_contacts`). Angles in the tables are degrees.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from drake_grasp.mapping.hand_model import FINGER_NAMES
from drake_grasp.mapping.human_grasps import fit_contacts, oppose_thumb, pose_from_axes, pull_until_contact, wrap_fingers

__all__ = ["RECIPES", "Recipe", "preshape"]

TIP = {name: 3 * i + 2 for i, name in enumerate(FINGER_NAMES)}  # distal capsule of each finger
CURLED = (0.0, 85.0, 100.0, 60.0)  # a finger folded out of the way (deg)


def preshape(thumb=(45.0, 0.0, 0.0, 0.0), **fingers) -> np.ndarray:
    """Glove angles (20,) rad from degrees: ``thumb`` and per-finger (abd, MCP, PIP, DIP)."""
    g = np.zeros(20)
    g[0:4] = np.deg2rad(thumb)
    for i, name in enumerate(FINGER_NAMES[1:], start=1):
        g[4 * i:4 * i + 4] = np.deg2rad(fingers.get(name, (0.0, 5.0, 5.0, 5.0)))
    return g


@dataclasses.dataclass(frozen=True)
class Recipe:
    """A grasp class on one object: ``build(surface, length) -> (glove, X_OH, touching fingers)``."""

    name: str
    grasp_class: str
    object: str
    build: Callable


def _volar(surface, L, *, palm_c, x_O, z_O, spread=(0.0, 0.0, 0.0, 0.0)):
    """Fingers wrapped by successive flexion, then the thumb abducted onto the surface
    (:func:`oppose_thumb`: a flat palm model cannot abduct the thumb by wrapping without
    entering a large object)."""
    g = preshape((0.0, 0.0, 0.0, 0.0), **{f: (s, 0.0, 0.0, 0.0) for f, s in zip(FINGER_NAMES[1:], spread)})
    X = pose_from_axes(x_O, z_O, (0.0, 0.01, 0.30 * L), palm_c)
    g = wrap_fingers(surface, g, X, FINGER_NAMES[1:], length=L)
    return oppose_thumb(surface, g, X, length=L), X, set(FINGER_NAMES) | {"palm"}


def _oblique(beta_deg):
    """Finger direction in O making the object's vertical axis cross the palm at ``beta_deg``
    from y_H toward the fingers (the diagonal of a real power grasp)."""
    b = np.deg2rad(beta_deg)
    return (0.0, -np.cos(b), np.sin(b))


def _cylindrical(surface, L):
    return _volar(surface, L, palm_c=(-0.045, 0.0, 0.095), x_O=(1, 0, 0),
                  z_O=(0, -1, 0))


def _cylindrical_adducted(surface, L):
    g = preshape((5.0, 0.0, 10.0, 10.0), **{f: (0.0, 0.0, 0.0, 0.0) for f in FINGER_NAMES[1:]})
    X = pose_from_axes((1, 0, 0), (0, -1, 0), (0.0, 0.01, 0.30 * L), (-0.045, 0.0, 0.10))
    g = wrap_fingers(surface, g, X, FINGER_NAMES[1:] + ("thumb",), length=L, thumb_abduction=False)
    return g, X, set(FINGER_NAMES) | {"palm"}


def _spherical(surface, L):
    return _volar(surface, L, palm_c=(0.0, 0.0, 0.092), x_O=(0, 0, -1), z_O=(1, 0, 0),
                  spread=(-12.0, 0.0, 8.0, 16.0))


def _fingertips(surface, L, contacts, *, x_O, z_O, start_c, curled=()):
    """Fit the named fingertips to (point, normal) contacts; the ``curled`` fingers folded."""
    g = preshape((50.0, 10.0, 10.0, 10.0), **{f: CURLED for f in curled},
                 **{f: (0.0, 30.0, 30.0, 20.0) for f in contacts if f != "thumb"})
    X = pose_from_axes(x_O, z_O, (0.0, 0.0, 0.43 * L), start_c)
    targets = [(TIP[f], 1.0, c, n) for f, (c, n) in contacts.items()]
    g, X, _ = fit_contacts(surface, g, X, targets, length=L)
    return g, X, set(contacts)


def _side(c, n):
    return np.asarray(c, float), np.asarray(n, float)


def _pinch(surface, L):
    contacts = {"index": _side((0.03, 0.0, 0.10), (1, 0, 0)), "thumb": _side((-0.03, 0.01, 0.10), (-1, 0, 0))}
    return _fingertips(surface, L, contacts, x_O=(0, 0, -1), z_O=(1, 0, 0), start_c=(0.0, 0.0, 0.18),
                       curled=("middle", "ring", "little"))


def _prismatic(surface, L):
    contacts = {"thumb": _side((-0.03, 0.0, 0.10), (-1, 0, 0))}
    for f, y, z in zip(FINGER_NAMES[1:4], (0.022, 0.004, -0.014), (0.095, 0.095, 0.10)):
        contacts[f] = _side((0.03, y, z), (1, 0, 0))
    return _fingertips(surface, L, contacts, x_O=(0, 0, -1), z_O=(1, 0, 0), start_c=(0.0, 0.0, 0.18),
                       curled=("little",))


def _around(centre, radius, angles_deg, z, contacts_z_tilt=0.0):
    out = []
    for a in np.deg2rad(angles_deg):
        n = np.array([np.cos(a), np.sin(a), contacts_z_tilt])
        n /= np.linalg.norm(n)
        out.append(_side(np.asarray(centre, float) + radius * n + [0, 0, z], n))
    return out


def _tripod(surface, L):
    pts = _around((0.0, 0.0, 0.0), 0.015, (180.0, 60.0, -60.0), 0.195)
    contacts = dict(zip(("thumb", "index", "middle"), pts))
    return _fingertips(surface, L, contacts, x_O=(0, 0, -1), z_O=(1, 0, 0), start_c=(0.0, 0.0, 0.28),
                       curled=("ring", "little"))


def _disc(surface, L):
    pts = _around((0.0, 0.0, 0.04), 0.04, (180.0, 70.0, 20.0, -30.0, -80.0), 0.0, contacts_z_tilt=0.45)
    contacts = dict(zip(FINGER_NAMES, pts))
    return _fingertips(surface, L, contacts, x_O=(0, 0, -1), z_O=(1, 0, 0), start_c=(0.0, 0.0, 0.16))


def _lateral(surface, L):
    g = preshape((40.0, 10.0, 10.0, 10.0), index=(0.0, 60.0, 80.0, 40.0),
                 **{f: CURLED for f in ("middle", "ring", "little")})
    X = pose_from_axes((0, -1, 0), (0, 0, -1), (0.0, 0.0, 0.43 * L), (0.01, 0.03, 0.27))
    targets = [(TIP["thumb"], 1.0, np.array([-0.002, 0.0, 0.225]), np.array([-1.0, 0, 0])),
               (TIP["index"] - 1, 0.5, np.array([0.002, 0.0, 0.225]), np.array([1.0, 0, 0]))]
    g, X, _ = fit_contacts(surface, g, X, targets, length=L, free_fingers=("thumb", "index"))
    return g, X, {"thumb", "index"}


def _hook(surface, L):
    """A hooked hand pulled onto the jug handle, then its fingers wrapped onto the bar."""
    hooked = (0.0, 0.0, 80.0, 30.0)
    fingers = ("index", "middle", "ring")
    g = preshape((0.0, 0.0, 0.0, 0.0), **{f: hooked for f in fingers}, little=CURLED)
    X = pose_from_axes((0, -1, 0), (-1, 0, 0), (0.0, 0.0, 0.43 * L), (0.112, 0.025, 0.10))
    X = pull_until_contact(surface, g, X, (1, 0, 0), fingers, length=L)
    return wrap_fingers(surface, g, X, fingers, length=L), X, set(fingers)


def _composite(surface, L):
    g = preshape((0.0, 0.0, 0.0, 0.0), ring=(0.0, 0.0, 0.0, 0.0), little=(0.0, 0.0, 0.0, 0.0))
    X = pose_from_axes((1, 0, 0), _oblique(35.0), (0.0, 0.01, 0.30 * L), (-0.068, 0.0, 0.07))
    g = wrap_fingers(surface, g, X, ("index", "middle", "thumb"), length=L)
    return g, X, {"thumb", "index", "middle"}


RECIPES = (
    Recipe("cylindrical_cylinder", "cylindrical_power", "cylinder", _cylindrical),
    Recipe("cylindrical_adducted_bottle1", "cylindrical_power_adducted", "bottle1", _cylindrical_adducted),
    Recipe("spherical_sphere", "spherical_power", "sphere", _spherical),
    Recipe("pinch_box", "pinch", "box", _pinch),
    Recipe("tripod_bottle1", "tripod", "bottle1", _tripod),
    Recipe("disc_sphere", "disc", "sphere", _disc),
    Recipe("prismatic_box", "prismatic", "box", _prismatic),
    Recipe("lateral_milk", "lateral_pinch", "milk", _lateral),
    Recipe("hook_jug", "hook", "jug", _hook),
    Recipe("composite_cylinder", "composite", "cylinder", _composite),
)
"""One recipe per grasp class (names: :data:`drake_grasp.mapping.taxonomy.GRASP_CLASSES`)."""
