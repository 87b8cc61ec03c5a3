"""``drake-grasp synthesize``: HFTS grasp synthesis (Alg. 1) for an object on the table."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_object_args, finite_float, scenario_from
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


def run(args) -> int:
    import numpy as np

    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.station.scenario import apply_overrides
    from drake_grasp.station.station import object_for
    from drake_grasp.synthesis.planning import arm_checker, attach_arm_map, make_planner, synthesize
    from drake_grasp.experiments.synthesize import result_record

    if args.trials < 1 or args.max_runs < 1:
        raise InvalidInputError(f"--trials and --max-runs must be >= 1; got {args.trials}, {args.max_runs}")
    if args.mu and min(args.mu) < 0:
        raise InvalidInputError(f"--mu must be >= 0; got {args.mu}")
    if not args.squeeze > 0:
        raise InvalidInputError(f"--squeeze must be > 0; got {args.squeeze}")
    simulate = args.simulate or args.replay
    scenario = scenario_from(args)
    mus = list(args.mu) if args.mu else [scenario.plant.friction]
    grasp_object = object_for(scenario)
    planner = make_planner(grasp_object, scenario=scenario, progress=not args.json)
    kin = RobotKinematics(scenario.models)
    if args.arm_ik == "map":
        arm_check = attach_arm_map(planner, scenario, kin, seed=args.seed)
    else:
        arm_check = arm_checker(scenario, kin)
    if args.planner == "random":
        from drake_grasp.synthesis.random_planner import RandomContactPlanner

        planner = RandomContactPlanner.like(planner)
    rng = np.random.default_rng(args.seed)
    succeeded = 0
    times = []
    sim_counts = {mu: [0, 0, 0] for mu in mus}  # simulated, stable at 2 cm, at 10 cm
    for trial in range(args.trials):
        result, runs, elapsed = synthesize(planner, rng, arm_check=arm_check, max_runs=args.max_runs)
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
                counts[1] += sim["stable_2cm"]
                counts[2] += sim["stable_10cm"]
        record = {"trial": trial, "object": grasp_object.name, "planner": args.planner}
        record |= result_record(result, runs, elapsed, sims)
        print(json.dumps(record))
        succeeded += bool(record["stable"] and record["collision_free"])
        times.append(elapsed)
        if planner.failure is not None:
            break
    summary = (f"{grasp_object.name}: {succeeded}/{args.trials} trials gave a stable, collision-free grasp "
               f"({args.planner}); median {1000 * float(np.median(times)):.0f} ms per trial")
    if simulate:
        summary += "; simulated six-direction success (2 cm / 10 cm): " + ", ".join(
            f"mu {mu:g} {c[1]}/{c[0]} / {c[2]}/{c[0]}" for mu, c in sim_counts.items())
    if planner.failure is not None:
        summary += f"; {planner.failure}"
    print(summary, file=sys.stderr if args.json else sys.stdout)
    return 0 if succeeded else 1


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
