"""The reach paper's 2D attractor/repeller example (§2.2.3, Fig. 1a/1b).

Repellers as printed: PYRD at (1.5, 3), (2.5, 2), (3.5, 3.5); LSHP at (1, 1), (2, 4),
(4, 3), (5, 2). The scan's attractor (HNDL) coordinates are unreadable; we place two at
(3, 1) and (4.5, 4.5), clear of the repellers. Trajectories from several starts for the
T setting (v_A = 1, v_R = 1.25) and the S setting (v_A = 0.5, v_R = 2), the Newton
field, and the basins of convergence (colour = attractor reached, black = none).

Writes ``reach_field_2d.png`` and ``reach_basins_2d.png`` to ``--out`` and prints the
minimum clearance of each trajectory to each obstacle set.

    python diagrams/reach_field_2d.py --out out/reach
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_grasp.reach import PAPER_ATTRACTORS, PAPER_REPELLERS, PAPER_SETTINGS, ReachField  # noqa: E402

STARTS = np.array([[0.2, 0.2], [0.2, 5.0], [5.5, 5.5], [5.8, 0.3], [0.0, 2.5], [3.0, 5.5], [1.5, 0.2], [0.3, 3.5]])
OBSTACLE_RADIUS = 0.2
EXTENT = (-0.5, 6.0, -0.5, 6.0)


def make_field(setting: str) -> ReachField:
    return ReachField(PAPER_ATTRACTORS, PAPER_REPELLERS, PAPER_SETTINGS[setting], obstacle_radius=OBSTACLE_RADIUS)


def draw_scene(ax) -> None:
    for pts, colour, name in zip(PAPER_REPELLERS, ("tab:red", "tab:orange"), ("PYRD", "LSHP")):
        ax.scatter(*pts.T, marker="s", s=90, c=colour, edgecolors="k", label=f"repeller {name}", zorder=5)
    ax.scatter(*PAPER_ATTRACTORS.T, marker="o", s=90, c="tab:green", edgecolors="k", label="attractor HNDL", zorder=5)
    ax.set_xlim(EXTENT[:2])
    ax.set_ylim(EXTENT[2:])
    ax.set_aspect("equal")


def draw_field(ax, field: ReachField) -> None:
    g = np.linspace(EXTENT[0], EXTENT[1], 27)
    xx, yy = np.meshgrid(g, g)
    pts = np.c_[xx.ravel(), yy.ravel()]
    d = field.step_many(pts) - pts
    n = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.divide(d, n, out=np.zeros_like(d), where=n > 0)
    ax.quiver(pts[:, 0], pts[:, 1], d[:, 0], d[:, 1], color="0.6", scale=40, width=0.003)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/reach"))
    parser.add_argument("--seed", type=int, default=0, help="seed of the extra random starts")
    parser.add_argument("--random-starts", type=int, default=4)
    parser.add_argument("--grid", type=int, default=200, help="basin image resolution")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    rng = np.random.default_rng(args.seed)
    starts = [*STARTS]
    while len(starts) < len(STARTS) + args.random_starts:
        s = rng.uniform(EXTENT[0], EXTENT[1], size=2)
        if min(np.linalg.norm(np.concatenate(PAPER_REPELLERS) - s, axis=1)) > 0.5:
            starts.append(s)

    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    print(f"{'start':>14} {'set':>2} {'status':>10} {'iters':>5} {'clr PYRD':>8} {'clr LSHP':>8}")
    for ax, setting in zip(axes, ("T", "S")):
        field = make_field(setting)
        draw_field(ax, field)
        draw_scene(ax)
        for i, s in enumerate(starts, 1):
            r = field.run(s)
            ax.plot(*r.path.T, "-", lw=1.6, color="tab:blue" if r.converged else "tab:purple")
            ax.scatter(*s, facecolors="none", edgecolors="k", s=60, zorder=6)
            ax.annotate(f"{setting}{i}", s, textcoords="offset points", xytext=(4, 4), fontsize=8)
            print(
                f"({s[0]:5.2f},{s[1]:5.2f}) {setting:>2} {r.status.value:>10} {r.iterations:5d} "
                f"{r.min_clearance[0]:8.3f} {r.min_clearance[1]:8.3f}"
            )
        v_a, v_r = PAPER_SETTINGS[setting]
        ax.set_title(f"{setting} trajectories: v_A = {v_a}, v_R = {v_r[0]} (κ = {field.kappa[0]:.2f})")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "reach_field_2d.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    g = np.linspace(EXTENT[0], EXTENT[1], args.grid)
    xx, yy = np.meshgrid(g, g)
    pts = np.c_[xx.ravel(), yy.ravel()]
    colours = np.array([[0.85, 0.85, 0.85], [0.55, 0.75, 0.95], [0.95, 0.75, 0.5], [0.1, 0.1, 0.1]])
    for ax, setting in zip(axes, ("T", "S")):
        label = make_field(setting).basins(pts, iterations=400)
        img = colours[np.where(label < 0, 3, label + 1)].reshape(args.grid, args.grid, 3)
        ax.imshow(img, origin="lower", extent=EXTENT)
        draw_scene(ax)
        share = {f"A{i + 1}": float(np.mean(label == i)) for i in range(len(PAPER_ATTRACTORS))}
        ax.set_title(f"basins, {setting}: " + ", ".join(f"{k} {v:.0%}" for k, v in share.items())
                     + f", none {np.mean(label < 0):.0%}")
    fig.tight_layout()
    fig.savefig(args.out / "reach_basins_2d.png", dpi=110)
    plt.close(fig)
    print(f"wrote {args.out / 'reach_field_2d.png'} and {args.out / 'reach_basins_2d.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
