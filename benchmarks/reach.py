"""Reach-phase timings: one Newton step, a full 2D reach, a full 3D reach, one classification,
and full simulated reaches of the default and cluttered scenes (sim time vs wall time; skip
with --no-sim).

Median over repeats; prints a table and writes JSON to ``--out`` (default
``out/bench/reach.json``).

    python benchmarks/reach.py --out out/bench/reach.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from drake_grasp.reach import (
    PAPER_ATTRACTORS,
    PAPER_REPELLERS,
    PAPER_SETTINGS,
    ReachField,
    default_classifier,
    observe,
    prototype_mesh,
    random_viewpoint,
    reach_path_3d,
)

OBSTACLES_3D = [np.array([[0.25, 0.1, 0.1], [0.2, 0.2, 0.12]]), np.array([[0.35, 0.2, 0.1]])]


def median_time(fn, repeats: int, inner: int = 1) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t) / inner)
    return float(np.median(times))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench/reach.json"))
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-sim", action="store_true", help="skip the simulated reach")
    args = parser.parse_args(argv)

    field2 = ReachField(PAPER_ATTRACTORS, PAPER_REPELLERS, PAPER_SETTINGS["T"])
    field3 = ReachField([[0.07, 0.04, 0.1]], OBSTACLES_3D, (0.2, (0.5, 1.0)), influence_radius=0.15, max_step=0.01)
    x2, x3 = np.array([0.2, 0.2]), np.array([0.6, 0.3, 0.4])
    pts = np.random.default_rng(args.seed).uniform(-0.5, 6.0, size=(1000, 2))
    clf = default_classifier()
    rng = np.random.default_rng(args.seed)
    obs = observe(prototype_mesh("HNDL", rng), random_viewpoint(rng), 0.5, rng)

    rows = {
        "step_2d_us": 1e6 * median_time(lambda: field2.step(x2), args.repeats, 2000),
        "step_3d_us": 1e6 * median_time(lambda: field3.step(x3), args.repeats, 2000),
        "step_many_2d_1000pts_us": 1e6 * median_time(lambda: field2.step_many(pts), args.repeats, 20),
        "reach_2d_ms": 1e3 * median_time(lambda: field2.run(x2), args.repeats),
        "reach_3d_ms": 1e3 * median_time(
            lambda: reach_path_3d(x3, [0.0, 0.0, 0.1], OBSTACLES_3D, (0.2, (0.5, 1.0)), 0.08), args.repeats
        ),
        "classify_view_ms": 1e3 * median_time(lambda: clf.classify(obs), args.repeats),
    }
    iterations = {"reach_2d_iterations": field2.run(x2).iterations,
                  "reach_3d_iterations": reach_path_3d(x3, [0.0, 0.0, 0.1], OBSTACLES_3D, (0.2, (0.5, 1.0)), 0.08).field.iterations}
    if not args.no_sim:
        from drake_grasp.reach.classifier import default_classifier as _warm
        from drake_grasp.reach.scene import load_scene
        from drake_grasp.experiments.reach import run_reach

        _warm()  # prototypes are built once per process; not part of a reach
        from drake_grasp.reach.scene import SCENE_DIR

        for key, path in (("sim_reach", None), ("sim_cluttered", SCENE_DIR / "cluttered.yaml")):
            result = run_reach(load_scene(path), seed=args.seed, out_dir=None, replay=False)
            rows.update(
                {
                    f"{key}_sim_time_s": result.sim_time_s,
                    f"{key}_wall_time_s": result.wall_time_s,
                    f"{key}_realtime_factor": result.realtime_factor,
                    f"{key}_path_deviation_m": result.path_deviation_m,
                }
            )
            iterations[f"{key}_success"] = int(result.success)
    for name, value in rows.items():
        print(f"{name:>26} {value:10.2f}")
    for name, value in iterations.items():
        print(f"{name:>26} {value:10d}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({**rows, **iterations, "repeats": args.repeats}, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
