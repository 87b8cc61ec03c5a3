"""Generated demonstrations: reach, close, lift and move, release, retreat, made with the human
hand model on catalogue objects, one per grasp recipe, with keypoint noise and dropouts.

Each demonstration (20 frames/s): the hand starts open 0.22 m back from the grasp (palm
direction) and 8 cm higher, turned by up to 15°; it reaches the grasp pose with a
minimum-jerk profile while preshaping, stays still while the fingers close, lifts and carries
the object (minimum-jerk, 10–15 cm arc, 10–20 cm across), stays still while the fingers open,
and retreats. Durations, placement, yaw, hand length (0.175–0.205 m) and the distractor object
are drawn from the seed; a hand length whose grasp misses the recipe's contact set (a segment
meant to touch is more than 1 mm off, one meant not to is within 8 mm, a fingertip grasp's
proximal segments within 5 mm) is drawn again. Keypoints get white Gaussian noise (``noise`` m per coordinate) and
dropouts (2–3 gaps of 2–5 frames with every keypoint NaN, and 0.3 % single keypoints NaN).
The labels are the grasp class of the recipe and the three breakpoints: end of the reach
(pre-grasp → grasp), end of the closing (grasp → manipulation), end of the carry
(manipulation → release).

``python -m drake_grasp.mapping.generate_demos --out DIR [--seed S] [--noise M]`` writes one
``.npz`` per recipe; the shipped set in ``drake_grasp/mapping/demos`` is ``--seed 0``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from drake_grasp.errors import PlanningError
from drake_grasp.mapping.demo_io import save_demo
from drake_grasp.mapping.grasp_recipes import RECIPES, preshape
from drake_grasp.mapping.hand_model import FINGER_NAMES, forward_keypoints
from drake_grasp.mapping.human_grasps import contact_distances
from drake_grasp.mapping.surface import ObjectSurface

__all__ = ["make_demo", "make_demos"]

FPS = 20.0
DISTRACTORS = ("box", "cylinder", "milk", "bottle2")
OPEN = preshape((20.0, 0.0, 0.0, 0.0), **{f: (0.0, 0.0, 0.0, 0.0) for f in ("index", "middle", "ring", "little")})


def _min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _pose(R, p):
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, p
    return X


def _timeline(rng):
    lead, reach, close, carry, release, retreat, tail = (0.2, rng.uniform(1.2, 1.6), rng.uniform(0.5, 0.8),
                                                        rng.uniform(1.4, 1.9), rng.uniform(0.5, 0.8),
                                                        rng.uniform(0.9, 1.2), 0.2)
    edges = np.cumsum([0.0, lead, reach, close, carry, release, retreat, tail])
    return edges  # phase k runs from edges[k] to edges[k + 1]


def _trajectory(t, edges, X_grasp, g_grasp, rng):
    """Wrist poses (T, 4, 4) and glove angles (T, 20) along the timeline."""
    R_g, p_g = X_grasp[:3, :3], X_grasp[:3, 3]
    x_palm = R_g[:, 0]
    turn = Rotation.from_rotvec(rng.normal(size=3) * np.deg2rad(8.0))
    R_start = (turn * Rotation.from_matrix(R_g)).as_matrix()
    p_start = p_g - 0.22 * x_palm + [0.0, 0.0, 0.08]
    heading = rng.uniform(0, 2 * np.pi)
    across = rng.uniform(0.10, 0.20) * np.array([np.cos(heading), np.sin(heading), 0.0])
    arc = rng.uniform(0.10, 0.15)
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([R_start, R_g]))
    pre = OPEN + 0.35 * (g_grasp - OPEN)
    X, G = np.empty((len(t), 4, 4)), np.empty((len(t), 20))
    for i, ti in enumerate(t):
        phase = min(int(np.searchsorted(edges, ti, side="right")) - 1, 6)
        s = _min_jerk((ti - edges[phase]) / (edges[phase + 1] - edges[phase]))
        if phase <= 1:  # lead (still, open), reach
            s = s if phase == 1 else 0.0
            X[i], G[i] = _pose(slerp(s).as_matrix(), p_start + s * (p_g - p_start)), OPEN + s * (pre - OPEN)
        elif phase == 2:  # close
            X[i], G[i] = X_grasp, pre + s * (g_grasp - pre)
        elif phase == 3:  # lift and carry
            X[i], G[i] = _pose(R_g, p_g + s * across + [0, 0, arc * np.sin(np.pi * s)]), g_grasp
        elif phase == 4:  # release
            X[i], G[i] = _pose(R_g, p_g + across), g_grasp + s * (pre - g_grasp)
        else:  # retreat, tail
            s = s if phase == 5 else 1.0
            X[i] = _pose(R_g, p_g + across - s * 0.2 * x_palm + [0, 0, 0.1 * s])
            G[i] = pre + s * (OPEN - pre)
    return X, G


def _corrupt(kp, noise, rng):
    kp = kp + rng.normal(scale=noise, size=kp.shape)
    T = len(kp)
    for _ in range(int(rng.integers(2, 4))):
        start, n = int(rng.integers(5, T - 10)), int(rng.integers(2, 6))
        kp[start:start + n] = np.nan
    mask = rng.random(kp.shape[:2]) < 0.003
    kp[mask] = np.nan
    return kp


TIPS_ONLY = ("pinch", "tripod", "disc", "prismatic")
CLEAR = 0.008  # m: a segment meant not to touch is at least this far from the surface
TOUCH = 0.001  # m


def contact_set_error(recipe, sd: np.ndarray, touching: set) -> str:
    """Why the capsule distances ``sd`` (contact spans, capsule_names order) do not realise the
    recipe's contact set, or "" when they do."""
    volar = "palm" in touching
    palm = min(sd[15:].min(), sd[0])  # the palm spheres and the thumb metacarpal (thenar)
    if (palm < TOUCH) != volar or (not volar and palm < CLEAR):
        return f"palm at {1000 * palm:.1f} mm"
    for f, name in enumerate(FINGER_NAMES):
        seg = sd[3 * f + (1 if f == 0 else 0):3 * f + 3]
        if (name in touching) != (seg.min() < TOUCH) or (name not in touching and seg.min() < CLEAR):
            return f"{name} at {1000 * seg.min():.1f} mm"
        if recipe.grasp_class in TIPS_ONLY and name in touching and seg[:-1].min() < 0.005:
            return f"{name}'s proximal segments at {1000 * seg[:-1].min():.1f} mm in a fingertip grasp"
    return ""


def _grasp(recipe, rng, hand_length, attempts: int = 20):
    """(hand length, glove, X_OH, touching) of the recipe, redrawing the hand length until the
    built grasp has the recipe's contact set."""
    from drake_grasp.objects import get_object

    surface = ObjectSurface(get_object(recipe.object))
    why = ""
    for _ in range(attempts):
        L = float(hand_length if hand_length is not None else rng.uniform(0.175, 0.205))
        try:
            g, X_OH, touching = recipe.build(surface, L)
        except PlanningError as e:
            why = str(e)
            continue
        why = contact_set_error(recipe, contact_distances(surface, g, X_OH, length=L), touching)
        if not why:
            return L, g, X_OH, touching
    raise PlanningError(f"recipe {recipe.name}: no hand length gave its contact set ({why})")


def make_demo(recipe, seed: int, *, noise: float = 0.005, hand_length: float | None = None) -> dict:
    """The raw fields of one demonstration (``drake_grasp.mapping.demo_io`` format) of ``recipe``."""
    rng = np.random.default_rng([seed, RECIPES.index(recipe)])
    L, g_grasp, X_OH, touching = _grasp(recipe, rng, hand_length)
    yaw = rng.uniform(-np.pi, np.pi)
    X_WO = _pose(Rotation.from_euler("z", yaw).as_matrix(), [rng.uniform(0.5, 0.65), rng.uniform(-0.1, 0.1), 0.0])
    edges = _timeline(rng)
    t = np.arange(0.0, edges[-1], 1.0 / FPS)
    X, G = _trajectory(t, edges, X_WO @ X_OH, g_grasp, rng)
    keypoints = _corrupt(forward_keypoints(G, X, length=L), noise, rng)
    side = rng.uniform(-np.pi, np.pi)
    X_WD = _pose(np.eye(3), X_WO[:3, 3] + 0.28 * np.array([np.cos(side), np.sin(side), 0.0]))
    return {
        "t": t, "keypoints": keypoints, "object": recipe.object, "object_pose": X_WO, "hand": "right",
        "distractors": [{"object": DISTRACTORS[int(rng.integers(len(DISTRACTORS)))], "pose": X_WD.tolist()}],
        "labels": {"grasp_class": recipe.grasp_class, "recipe": recipe.name, "touching": sorted(touching),
                   "breakpoints_s": [float(edges[2]), float(edges[3]), float(edges[4])],
                   "hand_length_m": L, "noise_m": noise, "seed": seed},
    }


def make_demos(seed: int = 0, *, noise: float = 0.005, progress: bool = False) -> list[dict]:
    """One demonstration per recipe."""
    from tqdm import tqdm

    return [make_demo(r, seed, noise=noise) for r in tqdm(RECIPES, disable=not progress, desc="demos")]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m drake_grasp.mapping.generate_demos", description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", type=float, default=0.005, help="keypoint noise, m per coordinate (default 0.005)")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for fields in make_demos(args.seed, noise=args.noise, progress=True):
        save_demo(args.out / f"{fields['labels']['recipe']}.npz", fields)
    return 0


if __name__ == "__main__":
    sys.exit(main())
