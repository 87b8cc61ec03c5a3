"""``drake-grasp synthesize``: HFTS grasp synthesis (Alg. 1) for an object on the table."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_object_args, scenario_from
from drake_grasp.errors import InvalidInputError

NAME = "synthesize"
HELP = "synthesise fingertip grasps with HFTS (Alg. 1); optionally execute them in simulation"


def add_arguments(p) -> None:
    add_object_args(p)
    p.add_argument("--planner", choices=("hfts", "random"), default="hfts",
                   help="hfts: Alg. 1; random: uniform random contact triples, same quality and checks")
    p.add_argument("--trials", type=int, default=5, help="grasps to synthesise (default 5)")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same grasps)")
    p.add_argument("--max-runs", type=int, default=20, help="runs of Alg. 1 per trial before giving up")
    p.add_argument("--simulate", action="store_true",
                   help="execute each grasp in the station: approach, close, lift, six-direction test")
    p.add_argument("--replay", action="store_true", help="with --simulate: write out/synthesize_<trial>.html")
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder for replays (default out/)")
    p.add_argument("--json", action="store_true", help="print only the JSON records")


def run(args) -> int:
    import numpy as np

    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.station import object_for
    from drake_grasp.tasks.synthesize import arm_checker, execute_grasp, make_planner, result_record, synthesize

    if args.trials < 1 or args.max_runs < 1:
        raise InvalidInputError(f"--trials and --max-runs must be >= 1; got {args.trials}, {args.max_runs}")
    scenario = scenario_from(args)
    grasp_object = object_for(scenario)
    planner = make_planner(grasp_object, scenario=scenario, progress=not args.json)
    if args.planner == "random":
        from drake_grasp.synthesis.random_planner import RandomContactPlanner

        planner = RandomContactPlanner.like(planner)
    kin = RobotKinematics(scenario.models)
    rng = np.random.default_rng(args.seed)
    succeeded = 0
    times = []
    for trial in range(args.trials):
        result, runs, elapsed = synthesize(planner, rng, arm_check=arm_checker(scenario, kin), max_runs=args.max_runs)
        sim = None
        if args.simulate and result.success:
            meshcat = None
            if args.replay:
                from drake_grasp.station.replay import start_meshcat

                meshcat = start_meshcat()
            stations = []
            sim = execute_grasp(scenario, result.grasp, kin=kin, meshcat=meshcat, on_station=stations.append)
            if meshcat is not None:
                from drake_grasp.station.replay import save_replay

                sim["replay"] = str(save_replay(meshcat, stations[0].visualizer, args.out / f"synthesize_{trial}.html"))
        record = {"trial": trial, "object": grasp_object.name, "planner": args.planner}
        record |= result_record(result, runs, elapsed, sim)
        print(json.dumps(record))
        succeeded += bool(record["stable"] and record["collision_free"])
        times.append(elapsed)
        if planner.failure is not None:
            break
    summary = (f"{grasp_object.name}: {succeeded}/{args.trials} trials gave a stable, collision-free grasp "
               f"({args.planner}); median {1000 * float(np.median(times)):.0f} ms per trial")
    if planner.failure is not None:
        summary += f"; {planner.failure}"
    print(summary, file=sys.stderr if args.json else sys.stdout)
    return 0 if succeeded else 1
