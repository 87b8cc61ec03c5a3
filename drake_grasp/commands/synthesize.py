"""``drake-grasp synthesize``: HFTS (Alg. 1) or criteria-based grasp synthesis for an object on the table.

The record keys and the exit code are defined in :mod:`drake_grasp.experiments.synthesize`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_object_args, finite_float, scenario_from
from drake_grasp.errors import InvalidInputError

NAME = "synthesize"
HELP = "synthesise fingertip grasps (HFTS, criteria-based or random); optionally execute them in simulation"


def add_arguments(p) -> None:
    add_object_args(p)
    p.add_argument("--planner", choices=("hfts", "criteria", "random"), default="hfts",
                   help="hfts: Alg. 1; criteria: Hester et al.'s preliminary grasp and direct search "
                        "(docs/criteria.md); random: uniform random contact triples, HFTS's quality and checks")
    p.add_argument("--gamma", type=finite_float, default=0.5,
                   help="criteria planner: task selection gamma in [0, 1] (< 0.5 motion tasks, > 0.5 force tasks)")
    p.add_argument("--task-wrenches", type=Path, metavar="FILE",
                   help="criteria planner: task wrenches (JSON list or CSV, six numbers each: N, N·m, object frame); "
                        "default unit forces along the object axes")
    p.add_argument("--best", action="store_true",
                   help="print only the single best grasp (criteria: from the deterministic preliminary grasp at "
                        "every palm pose; hfts/random: the best theta of --trials runs); default: --trials distinct "
                        "grasps (every contact within 1 cm counts as the same grasp)")
    p.add_argument("--trials", type=int, default=5, help="grasps to synthesise (default 5)")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same grasps)")
    p.add_argument("--max-runs", type=int, default=20, help="runs of Alg. 1 per trial before giving up")
    p.add_argument("--arm-ik", choices=("map", "drake"), default="map",
                   help="arm check: `map` screens palm orientations with the arm map inside Alg. 1 and solves "
                        "the iiwa IK in numpy from its seeds (default); `drake` uses Drake's InverseKinematics "
                        "after the search, without the screen")
    p.add_argument("--simulate", action="store_true",
                   help="execute each grasp in the station: approach, close, lift, six-direction test")
    p.add_argument("--mu", type=finite_float, nargs="+", metavar="MU",
                   help="with --simulate: friction coefficient(s) to simulate each grasp at (default: the "
                        "scenario's, 1.0); e.g. --mu 0.6 1.0")
    p.add_argument("--squeeze", type=finite_float, default=2.0,
                   help="with --simulate: scale of the close targets past the contacts (1: the planner's "
                        "1.5 cm; default 2: twice as deep)")
    p.add_argument("--replay", action="store_true",
                   help="simulate and write a Meshcat replay out/synthesize_<trial>[_mu<MU>].html "
                        "(approach, close, lift, the six pushes drawn as a red arrow)")
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder for replays (default out/)")
    p.add_argument("--json", action="store_true", help="print only the JSON records")


def _planner(args, scenario, grasp_object, kin):
    """(planner, arm_check) for ``--planner`` and ``--arm-ik``."""
    from drake_grasp.synthesis.planning import arm_checker, attach_arm_map, finger_clearance, make_planner, object_pose

    if args.planner != "criteria":
        planner = make_planner(grasp_object, scenario=scenario, progress=not args.json)
        arm_check = (attach_arm_map(planner, scenario, kin, seed=args.seed) if args.arm_ik == "map"
                     else arm_checker(scenario, kin))
        if args.planner == "random":
            from drake_grasp.synthesis.random_planner import RandomContactPlanner

            planner = RandomContactPlanner.like(planner)
        return planner, arm_check
    import numpy as np

    from drake_grasp.synthesis.arm_reach import ArmReach
    from drake_grasp.synthesis.criteria_palm import arm_palm_poses
    from drake_grasp.synthesis.criteria_planner import CriteriaPlanner, CriteriaSettings
    from drake_grasp.synthesis.criteria_quality import load_task_wrenches
    from drake_grasp.synthesis.reachability import load_or_build_table

    wrenches = load_task_wrenches(args.task_wrenches) if args.task_wrenches is not None else None
    settings = CriteriaSettings(gamma=args.gamma, task_wrenches=wrenches, best=args.best)
    table = load_or_build_table(progress=not args.json)
    planner = CriteriaPlanner(grasp_object, table, settings=settings, seed=args.seed)
    planner.set_finger_check(finger_clearance(scenario.models).overlap)
    if args.arm_ik == "drake" or planner.failure is not None:
        return planner, arm_checker(scenario, kin)
    offset = np.median(table.centres.mean(axis=1), axis=0)
    reach = ArmReach.for_scenario(scenario, kin, planner.center, offset, seed=args.seed)
    R_WO, p_WO = object_pose(scenario)
    toward = np.array([p_WO[0], p_WO[1], 0.0])
    approach = R_WO.T @ (toward / np.linalg.norm(toward)) if np.linalg.norm(toward) > 1e-6 else None
    planner.use_palm_poses(arm_palm_poses(grasp_object, table, planner.checker, reach, approach_direction=approach))
    return planner, reach.check


def _plan_trial(planner, rng, arm_check, args, earlier):
    """One trial: (result, runs, seconds). HFTS/random re-run (within --max-runs) while the grasp repeats
    an earlier trial's; the criteria planner excludes earlier grasps itself."""
    import time

    from drake_grasp.experiments.synthesize import same_grasp
    from drake_grasp.synthesis.planning import synthesize

    if args.planner == "criteria":
        start, result, runs = time.perf_counter(), None, 0
        while runs < args.max_runs:
            runs += 1
            result = planner.plan(rng, arm_check=arm_check)
            if result.success or planner.failure is not None:
                break
        return result, runs, time.perf_counter() - start
    total_runs, total_time = 0, 0.0
    while True:
        result, runs, elapsed = synthesize(planner, rng, arm_check=arm_check, max_runs=args.max_runs - total_runs)
        total_runs, total_time = total_runs + runs, total_time + elapsed
        repeat = result.success and any(same_grasp(result.grasp.contacts, c) for c in earlier)
        if args.best or not repeat or total_runs >= args.max_runs or planner.failure is not None:
            return result, total_runs, total_time


def run(args) -> int:
    import numpy as np

    from drake_grasp.experiments.synthesize import distinct_share, result_record
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.scenario import apply_overrides
    from drake_grasp.station.station import object_for

    if args.trials < 1 or args.max_runs < 1:
        raise InvalidInputError(f"--trials and --max-runs must be >= 1; got {args.trials}, {args.max_runs}")
    if args.mu and min(args.mu) < 0:
        raise InvalidInputError(f"--mu must be >= 0; got {args.mu}")
    if not args.squeeze > 0:
        raise InvalidInputError(f"--squeeze must be > 0; got {args.squeeze}")
    if not 0.0 <= args.gamma <= 1.0:
        raise InvalidInputError(f"--gamma must be in [0, 1] (< 0.5 motion tasks, > 0.5 force tasks); got {args.gamma}")
    if args.planner != "criteria" and (args.task_wrenches is not None or args.gamma != 0.5):
        raise InvalidInputError("--gamma and --task-wrenches apply to --planner criteria only")
    simulate = args.simulate or args.replay
    scenario = scenario_from(args)
    mus = list(args.mu) if args.mu else [scenario.plant.friction]
    grasp_object = object_for(scenario)
    kin = RobotKinematics(scenario.models)
    planner, arm_check = _planner(args, scenario, grasp_object, kin)
    rng = np.random.default_rng(args.seed)
    trials = 1 if args.best and args.planner == "criteria" else args.trials
    results, contacts = [], []
    for trial in range(trials):
        result, runs, elapsed = _plan_trial(planner, rng, arm_check, args, contacts)
        results.append((trial, result, runs, elapsed))
        if result.success:
            contacts.append(result.grasp.contacts)
        if planner.failure is not None:
            break
    if args.best and args.planner != "criteria":
        done = [r for r in results if r[1].success]
        results = [max(done, key=lambda r: r[1].grasp.theta)] if done else results[-1:]
    passed, times, sim_counts = 0, [], {mu: [0, 0, 0] for mu in mus}  # simulated, held, stable at 2 cm
    for trial, result, runs, elapsed in results:
        sims = None
        if simulate and result.success:
            sims = []
            for mu in mus:
                name = f"synthesize_{trial}.html" if len(mus) == 1 else f"synthesize_{trial}_mu{mu:g}.html"
                sim = simulate_trial(apply_overrides(scenario, {"plant.friction": mu}), result.grasp, kin,
                                     replay=args.out / name if args.replay else None, squeeze=args.squeeze)
                sims.append({"mu": mu} | sim)
                counts = sim_counts[mu]
                counts[0] += 1
                counts[1] += bool(sim["held"])
                counts[2] += bool(sim["stable_2cm"])
        record = {"trial": trial, "object": grasp_object.name, "planner": args.planner}
        record |= result_record(result, runs, elapsed, sims)
        print(json.dumps(record))
        passed += record["passed"]
        times.append(elapsed)
    planned = sum(r[1].success for r in results)
    share = distinct_share([r[1].grasp.contacts for r in results if r[1].success])
    summary = (f"{grasp_object.name} ({args.planner}): {planned}/{len(results)} trials planned a grasp"
               + (f", {100 * share:.0f} % distinct" if share is not None and len(results) > 1 else "")
               + f"; {passed}/{len(results)} passed; median {1000 * float(np.median(times)):.0f} ms per trial")
    if simulate:
        summary += "; simulated (held / six-direction stable at 2 cm): " + ", ".join(
            f"mu {mu:g} {c[1]}/{c[0]} / {c[2]}/{c[0]}" for mu, c in sim_counts.items())
    if planner.failure is not None:
        summary += f"; {planner.failure}"
    print(summary, file=sys.stderr)
    return 0 if passed else 1


def simulate_trial(scenario, grasp, kin, *, replay=None, squeeze: float = 2.0) -> dict:
    """:func:`~drake_grasp.experiments.grasp_execution.execute_grasp`, and with ``replay`` (a path) a
    standalone Meshcat replay there, the camera on the object; its path goes into the result."""
    import numpy as np

    from drake_grasp.experiments.grasp_execution import execute_grasp

    if replay is None:
        return execute_grasp(scenario, grasp, kin=kin, squeeze=squeeze)
    from drake_grasp.station.replay import save_replay, start_meshcat

    meshcat = start_meshcat()
    p = np.asarray(scenario.object.position, float)
    meshcat.SetCameraPose(p + [0.25, -0.45, 0.35], p + [-0.05, 0, 0.12])
    stations = []
    sim = execute_grasp(scenario, grasp, kin=kin, squeeze=squeeze, meshcat=meshcat, on_station=stations.append)
    sim["replay"] = str(save_replay(meshcat, stations[0].visualizer, replay))
    return sim
