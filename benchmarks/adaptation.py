"""Adaptation-phase timings: Alg. 2 gait plans on the six HFTS objects (median ms, nodes
explored, rest-length residual as in HFTS Figs. 17 and 21), and one update of the impedance
controller and of the stability estimator. Optionally (``--sim``) the real-time factor of a
closed-loop adaptation run.

The gait queries follow the paper's Fig. 17 protocol: from a fingertip grasp like the
simulated one, desired rest lengths L* are drawn uniformly in a 20 mm ball around the
current L. Target: median plan time <= 5 ms (the paper: 19–39 ms in C++). Side by side, the
load-aware planner (``objective="capacity"``, ``min_margin`` 10 mm, ``max_move`` 30 mm: an LP
per candidate) on the same grasps, the object upright. The weight experiment
(``drake_grasp/experiments/weight.yaml``) adds ``capacity_below`` 1.2, which skips the LPs for
grasps already above 1.2 N/N (jug, milk, most rivella grasps); timed here without it, so every
plan searches.

    python benchmarks/adaptation.py --out out/bench/adaptation.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_grasp.adaptation.gaiting import gait_search_for
from drake_grasp.adaptation.grasp import AXIS_X, AXIS_Z
from drake_grasp.adaptation.virtual_frame import rest_lengths
from drake_grasp.objects import PAPER_OBJECTS, get_object

# The object frame O (z up) in the hand frame H of the scripted grasp (x_H = approach,
# y_H = up, z_H = along the fingers): x_O = x_H, y_O = -z_H, z_O = y_H.
R_HO = RotationMatrix(np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]))
FAR = {0: (0.0, 0.025, -0.3), 1: (0.0, 0.045, 0.3), 2: (0.0, 0.0, 0.3)}  # thumb below, fingers above


def grasp_for(obj):
    """X_HO and the three fingertip centres (H) of a scripted-like grasp of ``obj``."""
    z_grasp = float(np.clip(0.4 * obj.extents[2], 0.06, 0.12))
    com = np.asarray(obj.com)
    X_HO = RigidTransform(R_HO, [AXIS_X - com[0], -z_grasp, AXIS_Z + com[1]])
    return X_HO


def ball(rng, radius):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v) * radius * rng.random() ** (1 / 3)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench/adaptation.json"))
    parser.add_argument("--queries", type=int, default=50, help="gait queries per object")
    parser.add_argument("--objects", nargs="+", default=list(PAPER_OBJECTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sim", action="store_true", help="also time a 3 s closed-loop adaptation run")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    results = {"gait": {}}
    capacity_options = {"objective": "capacity", "min_margin": 0.01, "max_move": 0.03}  # weight.yaml, ungated

    print(f"{'object':>8} {'units':>6} {'build s':>8} {'median ms':>10} {'p90 ms':>7} {'nodes':>6} "
          f"{'|L-L*| before':>14} {'after':>7} {'improved':>9} {'capacity ms':>12} {'gain N/N':>9}")
    all_times, cap_times = [], []
    for name in args.objects:
        obj = get_object(name)
        t0 = time.perf_counter()
        search = gait_search_for(obj)
        build = time.perf_counter() - t0
        X_HO = grasp_for(obj)
        tips_O = search._unit_tips
        tips_H = tips_O @ X_HO.rotation().matrix().T + X_HO.translation()
        tips = np.array([tips_H[np.argmin(np.linalg.norm(tips_H - np.r_[AXIS_X, 0, 0] - FAR[f], axis=1))]
                         for f in range(3)])
        L = rest_lengths(tips)
        times, nodes, before, after, improved = [], [], [], [], 0
        search.plan(tips, X_HO, L)  # warm-up
        for _ in range(args.queries):
            L_star = L + ball(rng, 0.02)
            plan = search.plan(tips, X_HO, L_star)
            moved = tips.copy()
            moved[plan.finger] = plan.p_hat
            times.append(1000 * plan.plan_time)
            nodes.append(plan.nodes_explored)
            before.append(np.linalg.norm(L - L_star))
            after.append(np.linalg.norm(rest_lengths(moved) - L_star) if plan.improves else before[-1])
            improved += plan.improves
        all_times += times
        cap_search = gait_search_for(obj, **capacity_options)
        ctimes, gains = [], []
        for _ in range(max(3, args.queries // 10)):  # the LP plans take ~100x longer: fewer queries
            plan = cap_search.plan(tips, X_HO, L, np.array([0.0, 0.0, 1.0]))
            ctimes.append(1000 * plan.plan_time)
            gain = -plan.objective + plan.start_objective + cap_search.capacity_gain  # best - current capacity
            gains.append(gain if np.isfinite(gain) else np.nan)  # nan: both fingers pruned by the margin
        cap_times += ctimes
        row = {"units": int(search.h.num_units), "build_s": round(build, 2),
               "capacity_median_ms": round(float(np.median(ctimes)), 1),
               "capacity_gain": round(float(np.nanmedian(gains)), 3) if np.any(np.isfinite(gains)) else None,
               "median_ms": round(float(np.median(times)), 3), "p90_ms": round(float(np.percentile(times, 90)), 3),
               "nodes_median": int(np.median(nodes)), "residual_before_m": round(float(np.mean(before)), 4),
               "residual_after_m": round(float(np.mean(after)), 4), "improved_fraction": improved / args.queries}
        results["gait"][name] = row
        print(f"{name:>8} {row['units']:>6} {build:>8.1f} {row['median_ms']:>10.2f} {row['p90_ms']:>7.2f} "
              f"{row['nodes_median']:>6} {row['residual_before_m']:>14.4f} {row['residual_after_m']:>7.4f} "
              f"{row['improved_fraction']:>9.2f} {row['capacity_median_ms']:>12.1f} {row['capacity_gain'] if row['capacity_gain'] is not None else float('nan'):>9.3f}")
    results["gait_median_ms_all"] = round(float(np.median(all_times)), 3)
    results["capacity_median_ms_all"] = round(float(np.median(cap_times)), 1)
    print(f"all objects: median {results['gait_median_ms_all']:.2f} ms per plan (both fingers); capacity "
          f"objective {results['capacity_median_ms_all']:.1f} ms "
          f"({results['capacity_median_ms_all'] / results['gait_median_ms_all']:.0f}x)")

    from drake_grasp.adaptation.impedance import DEFAULT_STIFFNESS, VirtualFrameImpedanceController
    from drake_grasp.adaptation.stability_model import StabilityModel

    ctrl = VirtualFrameImpedanceController()
    q = np.array([-0.01, 0.49, 0.7, 0.75, 0, 0.64, 0.65, 0.58, 0, 0.05, 0.1, 0.1, 1.36, 0.35, 0.38, 0.74])
    p, _ = ctrl._jac(q)
    n = 500
    t0 = time.perf_counter()
    for _ in range(n):
        ctrl.compute(q, DEFAULT_STIFFNESS, rest_lengths(p) - 0.01, np.r_[-1, 0, 0, 0], 1.0)
    results["impedance_update_us"] = round(1e6 * (time.perf_counter() - t0) / n, 1)
    model = StabilityModel.load()
    S = np.abs(rng.normal(0, 0.1, 57))

    def per_update_us(m, fresh=False):
        t0 = time.perf_counter()
        for _ in range(n):
            if fresh:  # what every update paid before the factorisations were cached
                m.__dict__.pop("_cache", None)
            m.assess(DEFAULT_STIFFNESS, np.full(3, 0.04), S)
        return round(1e6 * (time.perf_counter() - t0) / n, 1)

    results["estimator_update_us"] = per_update_us(model)
    print(f"impedance update {results['impedance_update_us']} us, estimator update {results['estimator_update_us']} us")
    # Side by side: the shipped model and the previous one (v7: 8 + 5 components, 24 features),
    # each with the cached factorisations and refactorised on every update.
    from drake_grasp.experiments import training_data as td

    rows = {"shipped": model, "v7": StabilityModel.load(Path(td.__file__).parent / "data" / "stability_model_v7.npz")}
    results["estimator"] = {}
    print(f"{'model':<8} {'dim':>4} {'comp.':>6} {'cached us':>10} {'refactorised us':>16}")
    for name, m in rows.items():
        row = {"dim": m.dim, "components": int(len(m.weights) + len(m.unstable_weights)),
               "cached_us": per_update_us(m), "refactorised_us": per_update_us(m, fresh=True)}
        results["estimator"][name] = row
        print(f"{name:<8} {row['dim']:>4} {row['components']:>6} {row['cached_us']:>10} {row['refactorised_us']:>16}")

    if args.sim:
        from drake_grasp.experiments.episode import run_episode
        from drake_grasp.station import Scenario

        rec = run_episode(Scenario(), duration=3.0, model=model, adaptation="force")
        sim_time = rec.t[-1]
        results["closed_loop_realtime_factor"] = round(sim_time / rec.wall_time_s, 3)
        print(f"closed loop: {sim_time:.1f} s simulated in {rec.wall_time_s:.1f} s "
              f"({results['closed_loop_realtime_factor']}x real time)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
