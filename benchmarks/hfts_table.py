"""HFTS Fig. 14 for our six paper objects, plus simulated six-direction success and a random baseline.

For each object and T_p in (10, 40): #Units, #Levels, #Nodes of the hierarchy; the offline
time (fingertip space, hierarchy, start-level values and the arm map of the object
placement); over ``--runs`` runs of Alg. 1 (each run: search + realisation + arm IK) the
median and mean wall time per run, the median CPU time per run (``time.process_time``;
robust to other processes on a shared machine), the time per stable grasp (total time /
successes), the descents per run and the share of runs that succeeded with their first
descent (when that is well above half, the median run is a one-descent run), the success rate (stable = force closure, fingertips on the contacts, hand
clear of object and table along the approach, no crossed fingers (the planner's finger
check, :func:`~drake_grasp.synthesis.planning.make_planner`), arm IK found: every check the
CLI applies) and the mean θ of the successes; the time to
the first stable grasp (runs repeated until one succeeds, median over
``max(5, runs / 5)`` attempts) for HFTS and for the uniform random contact sampler with
the same objective, screens, realisation and arm check
(:mod:`drake_grasp.synthesis.random_planner`). Node values are not kept across runs
(``PlannerSettings.keep_node_values = False``), so every run pays for its own evaluations
(except the per-object offline ones: the start level and the children of the kept starts,
:meth:`~drake_grasp.synthesis.hfts_planner.HFTSPlanner.start_nodes`, counted in "offline").

The arm check is ``--arm-ik numpy`` (default: :meth:`ArmReach.check`, the batched numpy
iiwa IK at the grasp, pre-grasp and lift poses, seeded from the arm map and verified
with Drake's FK) or ``--arm-ik drake`` (:func:`drake_grasp.synthesis.planning.arm_checker`,
Drake's ``InverseKinematics`` from the nominal arm). For T_p = 10, the first
``--sim-runs`` stable grasps per object are executed in the station (approach, close,
lift, six-direction test) at mu = 0.6 and 1.0 (``--sim-runs 0``: none).

Usage: ``python benchmarks/hfts_table.py [--runs 100] [--sim-runs 0] [--objects ...] [--arm-ik numpy|drake]
[--no-arm-screen] [--out out/hfts] [--backend serial|process|ray] [--workers N] [--address A] [--results DIR]``.
Writes ``hfts_table.md`` and ``hfts_table.json`` into ``--out`` (the defaults give the table of
docs/synthesis.md; ``--sim-runs 5`` adds the simulation). Each object is one batch item
(:mod:`drake_grasp.batch`; records in ``--out``/results, so a rerun with the same code, script and
options reuses the finished objects); the times are per worker, so with more workers than free
cores they include the contention (the published table is serial).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np


def first_success_times(planner, rng, arm_check, attempts: int, max_runs: int = 50) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds to the first stable grasp (runs repeated until one succeeds), per attempt."""
    from drake_grasp.synthesis.planning import synthesize

    wall, cpu = [], []
    for _ in range(attempts):
        c0 = time.process_time()
        result, _, elapsed = synthesize(planner, rng, arm_check=arm_check, max_runs=max_runs)
        ok = result.success
        wall.append(elapsed if ok else float("inf"))
        cpu.append(time.process_time() - c0 if ok else float("inf"))
    return wall, cpu


def ms(values) -> float | None:
    values = list(values)
    return round(1000 * float(np.median(values)), 1) if values else None


def query_times(table, count: int = 2000) -> dict:
    """Single-query reachability lookup times (µs): noisy codes near table entries, one call each."""
    codes = table.codes[:count] + np.random.default_rng(0).normal(0, 0.003, (count, 12))
    out = {}
    for label, eps in (("exact", 0.0), ("eps0.5", 0.5)):
        times = []
        c0 = time.process_time()
        for c in codes:
            t = time.perf_counter()
            table.lookup_codes(c, eps=eps)
            times.append(time.perf_counter() - t)
        out[f"query_us_median_{label}"] = round(1e6 * float(np.median(times)), 1)
        # CPU time per query (mean): robust to other processes, unlike the wall-time median
        out[f"query_us_mean_cpu_{label}"] = round(1e6 * (time.process_time() - c0) / count, 1)
    t = time.process_time()  # CPU time: one long call's wall time is dominated by preemption on a loaded machine
    table.lookup_codes(codes)
    out["query_us_batched_per_code_cpu"] = round(1e6 * (time.process_time() - t) / count, 1)
    return out


_WORKER: dict = {}  # per worker process: the reachability table, the robot kinematics


def _timing_key(key: str) -> bool:
    """Row fields that are times (they vary run to run: the batch's timing file)."""
    return "_ms" in key or key.endswith("_s") or key.startswith("first_stable_ms")


def object_rows(config: dict, seed: int, keep: bool):
    """The batch job of this table: the T_p = 10 and 40 rows of one object (``config``: ``object``,
    ``runs``, ``sim_runs``, ``arm_ik``, ``arm_screen``); the times in the timing, the rest the result."""
    from drake_grasp.batch import Outcome
    from drake_grasp.objects import get_object
    from drake_grasp.station import Scenario
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.scenario import apply_overrides
    from drake_grasp.synthesis.arm_reach import ArmReach
    from drake_grasp.synthesis.random_planner import RandomContactPlanner
    from drake_grasp.synthesis.reachability import load_or_build_table
    from drake_grasp.synthesis.planning import arm_checker, make_planner
    from drake_grasp.experiments.grasp_execution import execute_grasp

    if not _WORKER:
        _WORKER["table"] = load_or_build_table(progress=False)
        _WORKER["kin"] = RobotKinematics()
    table, kin = _WORKER["table"], _WORKER["kin"]
    args = argparse.Namespace(runs=config["runs"], sim_runs=config["sim_runs"], seed=seed, arm_ik=config["arm_ik"],
                              no_arm_screen=not config["arm_screen"])
    palm_offset_H = np.median(table.centres.mean(axis=1), axis=0)
    rows = []
    for name in [config["object"]]:
        obj = get_object(name)
        scenario = apply_overrides(Scenario(), {"object.name": name})
        t = time.perf_counter()
        reach = ArmReach.for_scenario(scenario, kin, np.asarray(obj.com, float), palm_offset_H, seed=args.seed)
        arm_map_s = time.perf_counter() - t
        for tp in (10, 40):
            planner = make_planner(obj, scenario=scenario, table=table, max_leaf_units=tp, seed=args.seed)
            if not args.no_arm_screen:
                planner.set_arm_reach(reach)
            t = time.perf_counter()
            planner.start_nodes()  # per-object precomputation (the start level), like the HFTS build
            offline_s = planner.setup_seconds + time.perf_counter() - t + (0.0 if args.no_arm_screen else arm_map_s)
            check = reach.check if args.arm_ik == "numpy" else arm_checker(scenario, kin)
            rng = np.random.default_rng(args.seed)
            results, arm_s, cpu_s = [], [], []
            for _ in range(args.runs):
                spent = [0.0]

                def timed_check(cand, spent=spent):
                    t0 = time.perf_counter()
                    out = check(cand)
                    spent[0] += time.perf_counter() - t0
                    return out

                c0 = time.process_time()
                results.append(planner.plan(rng, arm_check=timed_check))
                cpu_s.append(time.process_time() - c0)
                arm_s.append(spent[0])
            ok = [r for r in results if r.success]
            stats = planner.hierarchy.stats()
            total = sum(r.time_s for r in results)
            row = {"object": name, "T_p": tp, "units": stats["units"], "levels": stats["levels"],
                   "nodes": stats["nodes"], "setup_s": round(planner.setup_seconds, 2), "arm_map_s": round(arm_map_s, 2),
                   "offline_s": round(offline_s, 2), "start_nodes": len(planner.start_nodes()),
                   "runs": len(results),
                   "time_per_run_ms_median": ms(r.time_s for r in results),
                   "time_per_run_ms_mean": round(1000 * total / len(results), 1),
                   "cpu_per_run_ms_median": ms(cpu_s),
                   "time_per_run_ms_median_without_arm_ik": ms(r.time_s - a for r, a in zip(results, arm_s)),
                   "arm_ik_ms_median": ms(arm_s),
                   # the target's number: the median, over the stable grasps found, of the wall time of the
                   # run that found it (failed runs produce no grasp; their time is in time_per_success_ms_total)
                   "time_per_success_ms_median": ms(r.time_s for r in ok),
                   "time_per_success_ms_total": round(1000 * total / len(ok), 1) if ok else None,
                   "cpu_per_success_ms_total": round(1000 * sum(cpu_s) / len(ok), 1) if ok else None,
                   "cpu_per_success_ms_median": ms(c for c, r in zip(cpu_s, results) if r.success),
                   "evaluations_mean": round(float(np.mean([r.evaluations for r in results])), 1),
                   "descents_mean": round(float(np.mean([r.descents for r in results])), 2),
                   # runs that succeeded with their first descent: above ~half, the median run is a one-descent run
                   "first_descent_success": round(float(np.mean([r.success and r.descents == 1 for r in results])), 3),
                   "success_rate": round(len(ok) / len(results), 3),
                   "failures": {k: sum(r.reason.split(" (")[0] == k for r in results)
                                for k in sorted({r.reason.split(" (")[0] for r in results if not r.success})},
                   "screen_rejections": dict(planner.screened),
                   "realisation_rejections": dict(planner.rejections),
                   "theta_mean": round(float(np.mean([r.grasp.theta for r in ok])), 4) if ok else None,
                   "quality_mean": round(float(np.mean([r.grasp.quality for r in ok])), 4) if ok else None,
                   "residual_mm_mean": round(1000 * float(np.mean([r.grasp.residual for r in ok])), 2) if ok else None,
                   "adaptability_mean": round(float(np.mean([r.grasp.adaptability for r in ok])), 4) if ok else None}
            attempts = max(5, args.runs // 5)
            hf, hf_cpu = first_success_times(planner, np.random.default_rng(args.seed + 1), check, attempts)
            baseline = RandomContactPlanner.like(planner)
            rd, rd_cpu = first_success_times(baseline, np.random.default_rng(args.seed + 1), check, attempts)
            row |= {"first_stable_attempts": attempts,
                    "first_stable_ms_median_hfts": ms(hf), "first_stable_cpu_ms_median_hfts": ms(hf_cpu),
                    "first_stable_ms_median_random": ms(rd), "first_stable_cpu_ms_median_random": ms(rd_cpu),
                    "first_stable_found_hfts": int(np.sum(np.isfinite(hf))),
                    "first_stable_found_random": int(np.sum(np.isfinite(rd)))}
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
            rows.append(row)
    return Outcome(result={"rows": [{k: v for k, v in r.items() if not _timing_key(k)} for r in rows]},
                   timing={"rows": [{k: v for k, v in r.items() if _timing_key(k)} for r in rows]})


def main() -> None:
    from drake_grasp.batch import BatchInterrupted, BatchOptions, Item, run_batch
    from drake_grasp.commands.common import add_batch_arguments
    from drake_grasp.objects import PAPER_OBJECTS, get_object
    from drake_grasp.synthesis.reachability import load_or_build_table

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--sim-runs", type=int, default=0,
                    help="stable grasps simulated per object at T_p = 10 (default 0: none; the simulated "
                         "six-direction results are in docs/synthesis_sim.md, from the CLI)")
    ap.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--arm-ik", choices=("numpy", "drake"), default="numpy",
                    help="the arm check: numpy IK seeded from the arm map, verified with Drake FK (ArmReach.check), "
                         "or Drake's InverseKinematics from the nominal arm (tasks.synthesize.arm_checker)")
    ap.add_argument("--no-arm-screen", action="store_true", help="do not screen palm orientations with the arm map")
    ap.add_argument("--out", type=Path, default=Path("out/hfts"))
    add_batch_arguments(ap, "OUT/results")
    args = ap.parse_args()
    if args.runs < 1 or args.sim_runs < 0:
        ap.error("--runs must be >= 1 and --sim-runs >= 0")
    for name in args.objects:
        get_object(name)  # an unknown name lists the valid ones

    t = time.perf_counter()
    table = load_or_build_table(progress=True)
    table_info = {"samples": table.num_samples, "kept": len(table), "build_s": round(table.build_seconds, 2),
                  "load_s": round(time.perf_counter() - t, 2)} | query_times(table)
    print("table:", table_info)

    script = hashlib.sha1(Path(__file__).read_bytes()).hexdigest()[:12]  # an edited table is made again
    config = {"runs": args.runs, "sim_runs": args.sim_runs, "arm_ik": args.arm_ik, "arm_screen": not args.no_arm_screen,
              "script": script}
    items = [Item("hfts_table:object_rows", {"object": name, **config}, args.seed) for name in args.objects]
    try:
        report = run_batch(items, options=BatchOptions.from_args(args, default_results=args.out / "results"),
                           desc="hfts objects")
    except BatchInterrupted as exc:
        raise SystemExit(f"hfts_table: {exc}") from None
    if report.failures():
        raise SystemExit(f"hfts_table: failed: {[(r['config']['object'], r['error']) for r in report.failures()]}")
    timings = report.store.timings()
    rows = [row | extra for r in report.records for row, extra in zip(r["result"]["rows"],
                                                                      timings.get(r["key"], {}).get("rows", []))]
    for row in rows:
        print(json.dumps(row), flush=True)

    args.out.mkdir(parents=True, exist_ok=True)
    settings = {"arm_ik": args.arm_ik, "arm_screen": not args.no_arm_screen, "runs": args.runs,
                "sim_runs": args.sim_runs, "seed": args.seed}
    (args.out / "hfts_table.json").write_text(json.dumps({"table": table_info, "settings": settings, "rows": rows},
                                                         indent=1))
    head = ("| object (#units) | T_p | #Levels | #Nodes | offline (s) | median per stable grasp (ms) "
            "| time/run median (ms) | CPU/run median (ms) "
            "| without arm IK (ms) | per success (ms) | CPU per success (ms) | SR | first descent ok | descents/run "
            "| θ | first stable HFTS (ms) | first stable random (ms) | sim 2 cm mu=0.6 | sim 2 cm mu=1.0 |")
    lines = [head, "|" + "---|" * 19]
    for r in rows:
        lines.append(f"| {r['object']} ({r['units']}) | {r['T_p']} | {r['levels']} | {r['nodes']} | {r['offline_s']} | "
                     f"{r['time_per_success_ms_median']} | "
                     f"{r['time_per_run_ms_median']} | {r['cpu_per_run_ms_median']} | "
                     f"{r['time_per_run_ms_median_without_arm_ik']} | {r['time_per_success_ms_total']} | "
                     f"{r['cpu_per_success_ms_total']} | "
                     f"{100 * r['success_rate']:.0f}% | {100 * r['first_descent_success']:.0f}% | "
                     f"{r['descents_mean']} | {r['theta_mean']} | "
                     f"{r['first_stable_ms_median_hfts']} | {r['first_stable_ms_median_random']} | "
                     f"{r.get('sim_mu0.6_2cm', '')} | {r.get('sim_mu1_2cm', '')} |")
    notes = [f"- {r['object']} T_p={r['T_p']}: failed runs {r['failures']}; realisation/arm rejections (candidates) "
             f"{r['realisation_rejections']}; screen rejections (nodes) {r['screen_rejections']}; "
             f"evaluations/run {r['evaluations_mean']}" for r in rows]
    text = (f"Reachability table: {table_info}\n\nSettings: {settings}\n\n" + "\n".join(lines) + "\n\n"
            + "\n".join(notes) + "\n")
    (args.out / "hfts_table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
