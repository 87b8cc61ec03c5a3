"""Benchmark: batched Ferrari–Canny epsilon against a per-grasp ConvexHull loop.

Three-contact grasps are drawn uniformly on an ellipsoid (semi-axes 5, 4, 8 cm) with
outward normals; "mixed" is that raw draw (mostly not force closure, as in a planner's
random proposals), "force closure" keeps only grasps whose exact epsilon is > 0.
The loop baseline calls :func:`epsilon_exact` once per grasp (wrenches + one
``scipy.spatial.ConvexHull``), which is what a plain per-grasp implementation does.

    python benchmarks/quality.py [--grasps 20000] [--loop 400] [--out out/bench/quality.json]

Rates are given in wall time and in CPU time of the process (the one to read on a shared machine).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from drake_grasp.synthesis.quality import epsilon, epsilon_exact

SEMI_AXES = np.array([0.05, 0.04, 0.08])  # m


def ellipsoid_grasps(num: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Contacts (num, 3, 3) on the ellipsoid surface and their outward unit normals."""
    u = rng.normal(size=(num, 3, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    points = u * SEMI_AXES
    normals = points / SEMI_AXES**2
    return points, normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def best_time(fn, repeats: int) -> tuple[float, float]:
    """Best wall and best CPU (process) time of ``repeats`` calls (CPU: robust on a shared machine)."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu)


def run_case(points, normals, *, mu, num_edges, loop, repeats):
    kw = dict(mu=mu, num_edges=num_edges)
    n_loop = min(loop, len(points))
    t_loop, c_loop = best_time(lambda: [epsilon_exact(p, n, **kw) for p, n in
                                        zip(points[:n_loop], normals[:n_loop])], 1)
    exact = np.array([epsilon_exact(p, n, **kw) for p, n in zip(points[:n_loop], normals[:n_loop])])
    t_batch, c_batch = best_time(lambda: epsilon(points, normals, **kw), repeats)
    fast = epsilon(points[:n_loop], normals[:n_loop], **kw)
    fc = exact > 0
    rel = np.abs(fast[fc] - exact[fc]) / exact[fc] if fc.any() else np.array([0.0])
    batch_rate = len(points) / t_batch
    loop_rate = n_loop / t_loop
    return {
        "mu": mu,
        "num_edges": num_edges,
        "grasps": len(points),
        "force_closure_fraction": float(fc.mean()),
        "batched_grasps_per_s": batch_rate,
        "loop_grasps_per_s": loop_rate,
        "speedup": batch_rate / loop_rate,
        "batched_grasps_per_cpu_s": len(points) / c_batch,
        "loop_grasps_per_cpu_s": n_loop / c_loop,
        "speedup_cpu": (len(points) / c_batch) / (n_loop / c_loop),
        "max_rel_error": float(rel.max()),
        "max_abs_error": float(np.abs(fast - exact).max()),
        "fc_disagreements": int(np.sum((fast > 0) != fc)),
        "checked_against_exact": int(n_loop),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", type=int, default=20000, help="grasps per batched timing")
    ap.add_argument("--loop", type=int, default=400, help="grasps in the ConvexHull loop")
    ap.add_argument("--repeats", type=int, default=3, help="batched timings; the best is kept")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/bench/quality.json"))
    args = ap.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    rows = []
    for mu in (0.5, 1.0):
        points, normals = ellipsoid_grasps(args.grasps, rng)
        for num_edges in (4, 8):
            rows.append({"set": "mixed", **run_case(points, normals, mu=mu, num_edges=num_edges,
                                                    loop=args.loop, repeats=args.repeats)})
            fc = epsilon(points, normals, mu=mu, num_edges=num_edges) > 0
            rows.append({"set": "force closure",
                         **run_case(points[fc], normals[fc], mu=mu, num_edges=num_edges,
                                    loop=args.loop, repeats=args.repeats)})

    head = (f"{'set':<14}{'mu':>5}{'edges':>6}{'FC%':>7}{'batched/s':>11}{'loop/s':>9}{'speedup':>9}"
            f"{'CPU: batched/s':>16}{'loop/s':>9}{'speedup':>9}{'max rel err':>13}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['set']:<14}{r['mu']:>5.1f}{r['num_edges']:>6d}{100 * r['force_closure_fraction']:>7.1f}"
              f"{r['batched_grasps_per_s']:>11.0f}{r['loop_grasps_per_s']:>9.0f}{r['speedup']:>9.1f}"
              f"{r['batched_grasps_per_cpu_s']:>16.0f}{r['loop_grasps_per_cpu_s']:>9.0f}{r['speedup_cpu']:>9.1f}"
              f"{r['max_rel_error']:>13.1e}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"machine": platform.platform(), "python": platform.python_version(),
                                    "seed": args.seed, "rows": rows}, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
