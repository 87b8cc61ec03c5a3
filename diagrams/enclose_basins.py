"""Basins of the minimum-momentum Newton knot iteration over the planar finger's joint space.

The papers study the convergence of the grasping iteration "in various regions of the
state space" with Julia sets. For a grid of start angles (q1, q2) this script runs the
knot iteration of ``drake_grasp.enclose`` (optionally with a 2D Preshape Jacobian) toward
one contact point, and colours each start by the contact configuration it reaches —
the two inverse-kinematics branches (q2 > 0, q2 < 0) — or by the failure status, shaded
by the number of knots. Writes ``enclose_basins.png`` to ``--out``.

    python diagrams/enclose_basins.py --out out/enclose --resolution 150 --seed 0
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from drake_grasp.enclose import (KnotStatus, MomentumModel, hook, pinch, plan_knots, planar_hand,
                                 preshape_jacobian)

CLASSES = ["q2 > 0 branch", "q2 < 0 branch", "singular", "max_iter", "unreachable"]


def basins(resolution: int, contact_q: np.ndarray, preshape: str, max_iter: int):
    finger, slave = planar_hand()
    model = MomentumModel("planar")
    contact = finger.point(contact_q)
    axis = np.linspace(-np.pi, np.pi, resolution)
    label = np.zeros((resolution, resolution), dtype=int)
    iters = np.zeros((resolution, resolution), dtype=int)
    for i, q2 in enumerate(axis):
        for j, q1 in enumerate(axis):
            q0 = np.array([q1, q2])
            jac = None
            if preshape != "none":
                ps = (pinch if preshape == "pinch" else hook)(slave, q0, q0)
                jac = (lambda q, ps=ps: preshape_jacobian(finger, q, contact, model, ps))
            res = plan_knots(finger, q0, contact, model, jacobian=jac, max_iter=max_iter)
            iters[i, j] = res.iterations
            if res.status is KnotStatus.CONVERGED:
                q2f = (res.knots[-1][1] + np.pi) % (2 * np.pi) - np.pi
                label[i, j] = 0 if q2f > 0 else 1
            else:
                label[i, j] = {KnotStatus.SINGULAR: 2, KnotStatus.MAX_ITER: 3, KnotStatus.UNREACHABLE: 4}[res.status]
    return axis, label, iters, contact


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/enclose"), help="output folder")
    ap.add_argument("--resolution", type=int, default=150, help="grid points per joint axis (>= 8)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random contact configuration")
    ap.add_argument("--preshape", choices=["none", "pinch", "hook"], default="none",
                    help="iterate with this 2D Preshape Jacobian instead of dG/dq")
    ap.add_argument("--max-iter", type=int, default=150)
    args = ap.parse_args(argv)
    if args.resolution < 8:
        ap.error("--resolution must be at least 8")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    rng = np.random.default_rng(args.seed)
    contact_q = np.array([rng.uniform(0.8, 2.3), rng.uniform(0.4, 2.0)])
    t0 = time.perf_counter()
    axis, label, iters, contact = basins(args.resolution, contact_q, args.preshape, args.max_iter)
    elapsed = time.perf_counter() - t0
    n = label.size
    fractions = {c: float(np.mean(label == k)) for k, c in enumerate(CLASSES)}
    conv = label <= 1
    print(f"{n} starts in {elapsed:.1f} s ({1e3 * elapsed / n:.2f} ms per plan); contact {contact.round(3)} "
          f"(q = {contact_q.round(3)})")
    print("  " + ", ".join(f"{c}: {100 * f:.1f}%" for c, f in fractions.items()))
    if conv.any():
        print(f"  knots to converge: median {np.median(iters[conv]):.0f}, max {iters[conv].max()}")

    colours = ListedColormap(["#1f77b4", "#ff7f0e", "#111111", "#d62728", "#7f7f7f"])
    fig, ax = plt.subplots(1, 2, figsize=(12, 5.4), constrained_layout=True)
    ext = [axis[0], axis[-1], axis[0], axis[-1]]
    ax[0].imshow(label, origin="lower", extent=ext, cmap=colours, vmin=-0.5, vmax=4.5, interpolation="nearest")
    shade = np.where(conv, iters, np.nan)
    im = ax[1].imshow(shade, origin="lower", extent=ext, cmap="viridis", interpolation="nearest")
    fig.colorbar(im, ax=ax[1], label="knots to converge (1 µm)")
    for a in ax:
        a.set_xlabel("start q1 (rad)")
        a.set_ylabel("start q2 (rad)")
        a.plot(*contact_q, "w*", ms=14, mec="k")
        qalt = np.array([contact_q[0] + contact_q[1], -contact_q[1]])  # the other IK branch
        qalt[0] = (qalt[0] + np.pi) % (2 * np.pi) - np.pi
        a.plot(*qalt, "wX", ms=11, mec="k")
    jac_name = "dG/dq" if args.preshape == "none" else f"{args.preshape} Preshape Jacobian"
    ax[0].set_title(f"basins ({jac_name}); contact configurations: ★ and ✕")
    ax[1].set_title("iterations (converged starts)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours(k)) for k in range(len(CLASSES))]
    ax[0].legend(handles, [f"{c} ({100 * fractions[c]:.0f}%)" for c in CLASSES], loc="lower left", fontsize=8,
                 framealpha=0.85)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "enclose_basins.png"
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
