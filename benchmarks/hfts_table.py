"""HFTS Fig. 14 for our six paper objects, plus simulated six-direction success and a random baseline.

For each object and T_p in (10, 40): #Units, #Levels, #Nodes of the hierarchy; over
``--runs`` runs of Alg. 1 (each run: search + realisation + iiwa IK) the median and mean
time per run, the success rate (stable = force closure, fingertips on the contacts,
hand clear of object and table, arm IK found) and the mean θ of the successes; the time
to the first stable grasp (runs repeated until one succeeds, median over ``--runs``
attempts) for HFTS and for the uniform random contact sampler with the same quality
function and checks (:mod:`drake_grasp.synthesis.random_planner`). For T_p = 10, the
first ``--sim-runs`` stable grasps per object are executed in the station (approach,
close, lift, six-direction test) at mu = 0.6 and 1.0.

Usage: ``python benchmarks/hfts_table.py [--runs 100] [--sim-runs 5] [--objects ...] [--out out/bench]``
Writes ``hfts_table.md`` and ``hfts_table.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def first_success_times(planner, rng, arm_check, attempts: int, max_runs: int = 50) -> list[float]:
    from drake_grasp.tasks.synthesize import synthesize

    out = []
    for _ in range(attempts):
        result, _, elapsed = synthesize(planner, rng, arm_check=arm_check, max_runs=max_runs)
        out.append(elapsed if result.success else float("inf"))
    return out


def main() -> None:
    from drake_grasp.objects import PAPER_OBJECTS, get_object
    from drake_grasp.station import Scenario
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.scenario import apply_overrides
    from drake_grasp.synthesis.random_planner import RandomContactPlanner
    from drake_grasp.synthesis.reachability import load_or_build_table
    from drake_grasp.tasks.synthesize import arm_checker, execute_grasp, make_planner

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--sim-runs", type=int, default=5)
    ap.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    args = ap.parse_args()

    t = time.perf_counter()
    table = load_or_build_table(progress=True)
    table_info = {"samples": table.num_samples, "kept": len(table), "build_s": round(table.build_seconds, 2),
                  "load_s": round(time.perf_counter() - t, 2)}
    codes = table.codes[:2000] + np.random.default_rng(0).normal(0, 0.003, (2000, 12))
    times = []
    for c in codes:
        t = time.perf_counter()
        table.lookup_codes(c)
        times.append(time.perf_counter() - t)
    table_info["query_us_median"] = round(1e6 * float(np.median(times)), 1)
    print("table:", table_info)

    kin = RobotKinematics()
    rows = []
    for name in args.objects:
        obj = get_object(name)
        for tp in (10, 40):
            scenario = apply_overrides(Scenario(), {"object.name": name})
            planner = make_planner(obj, scenario=scenario, table=table, max_leaf_units=tp, seed=args.seed)
            t = time.perf_counter()
            planner.start_nodes()  # per-object precomputation, kept across runs (like the HFTS build)
            offline_s = planner.setup_seconds + time.perf_counter() - t
            check = arm_checker(scenario, kin)
            rng = np.random.default_rng(args.seed)
            results, arm_s = [], []
            for _ in range(args.runs):
                spent = [0.0]

                def timed_check(cand, spent=spent):
                    t0 = time.perf_counter()
                    out = check(cand)
                    spent[0] += time.perf_counter() - t0
                    return out

                results.append(planner.plan(rng, arm_check=timed_check))
                arm_s.append(spent[0])
            ok = [r for r in results if r.success]
            stats = planner.hierarchy.stats()
            row = {"object": name, "T_p": tp, "units": stats["units"], "levels": stats["levels"],
                   "nodes": stats["nodes"], "setup_s": round(planner.setup_seconds, 2),
                   "offline_s": round(offline_s, 2), "start_nodes": len(planner.start_nodes()),
                   "time_per_run_ms_median": round(1000 * float(np.median([r.time_s for r in results])), 1),
                   "time_per_run_ms_mean": round(1000 * float(np.mean([r.time_s for r in results])), 1),
                   "time_per_run_ms_median_without_arm_ik": round(
                       1000 * float(np.median([r.time_s - a for r, a in zip(results, arm_s)])), 1),
                   "time_per_success_ms_median": round(1000 * float(np.median([r.time_s for r in ok])), 1) if ok else None,
                   "evaluations_mean": round(float(np.mean([r.evaluations for r in results])), 1),
                   "success_rate": round(len(ok) / len(results), 3),
                   "failures": {k: sum(r.reason.split(" (")[0] == k for r in results)
                                for k in sorted({r.reason.split(" (")[0] for r in results if not r.success})},
                   "theta_mean": round(float(np.mean([r.grasp.theta for r in ok])), 4) if ok else None,
                   "adaptability_mean": round(float(np.mean([r.grasp.adaptability for r in ok])), 4) if ok else None}
            attempts = max(5, args.runs // 5)
            hf = first_success_times(planner, np.random.default_rng(args.seed + 1), check, attempts)
            baseline = RandomContactPlanner.like(planner)
            rd = first_success_times(baseline, np.random.default_rng(args.seed + 1), check, attempts)
            row |= {"first_stable_ms_median_hfts": round(1000 * float(np.median(hf)), 1),
                    "first_stable_ms_median_random": round(1000 * float(np.median(rd)), 1)}
            if tp == 10 and args.sim_runs > 0:
                for mu in (0.6, 1.0):
                    sc = apply_overrides(Scenario(), {"object.name": name, "plant.friction": mu})
                    sims = []
                    for r in ok[:args.sim_runs]:
                        sims.append(execute_grasp(sc, r.grasp, kin=kin))
                    key = f"mu{mu:g}"
                    row[f"sim_{key}_n"] = len(sims)
                    row[f"sim_{key}_2cm"] = round(float(np.mean([s["stable_2cm"] for s in sims])), 3) if sims else None
                    row[f"sim_{key}_10cm"] = round(float(np.mean([s["stable_10cm"] for s in sims])), 3) if sims else None
            print(json.dumps(row), flush=True)
            rows.append(row)

    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "hfts_table.json").write_text(json.dumps({"table": table_info, "rows": rows}, indent=1))
    head = ("| object (#units) | T_p | #Levels | #Nodes | offline (s) | time/run median (ms) | without arm IK (ms) "
            "| SR | θ | first stable HFTS (ms) | first stable random (ms) | sim 2 cm mu=0.6 | sim 2 cm mu=1.0 |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        lines.append(f"| {r['object']} ({r['units']}) | {r['T_p']} | {r['levels']} | {r['nodes']} | {r['offline_s']} | "
                     f"{r['time_per_run_ms_median']} | {r['time_per_run_ms_median_without_arm_ik']} | "
                     f"{100 * r['success_rate']:.0f}% | {r['theta_mean']} | "
                     f"{r['first_stable_ms_median_hfts']} | {r['first_stable_ms_median_random']} | "
                     f"{r.get('sim_mu0.6_2cm', '')} | {r.get('sim_mu1_2cm', '')} |")
    text = f"Reachability table: {table_info}\n\n" + "\n".join(lines) + "\n"
    (args.out / "hfts_table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
