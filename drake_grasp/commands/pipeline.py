"""``drake-grasp pipeline``: the whole chain (reach, approach, enclose, grip, lift, hold)
in one diagram and one simulation."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_seed_arg, finite_float, output_folder

NAME = "pipeline"
HELP = "reach among obstacles, enclose, grip with impedance control, lift and hold: one diagram, one simulation"


def add_arguments(p) -> None:
    p.add_argument("--object", help="the target object (default: the scene's target; see `drake-grasp objects`)")
    p.add_argument("--scene", type=Path, help="a reach scene YAML file (target, 2-4 obstacles; default: built-in)")
    p.add_argument("--scenario", type=Path, help="a pipeline scenario YAML file (scene, timing, adaptation)")
    add_seed_arg(p, "seed of the simulated views and IK restarts (default 0)")
    p.add_argument("--grasp", choices=("fingertip", "hfts", "criteria"),
                   help="the scripted fingertip grasp (default), or an HFTS or criteria-based (docs/criteria.md) "
                        "grasp synthesised for the object")
    p.add_argument("--adaptation", choices=("none", "force", "gait"), help="supervisor mode (default gait)")
    p.add_argument("--hold", type=finite_float, help="hold time in the air (s, default 2)")
    p.add_argument("--model", type=Path, metavar="NPZ",
                   help="the GMM stability model file (default: the one shipped in drake_grasp/adaptation/data)")
    p.add_argument("--replay", type=Path, metavar="HTML",
                   help="write a Meshcat replay there (and the diagram as <name>_diagram.dot next to it)")
    p.add_argument("--dot", type=Path, help="write the diagram's Graphviz .dot there")
    p.add_argument("--json", action="store_true", help="print only the JSON line")


def run(args) -> int:
    from drake_grasp.errors import InvalidInputError
    from drake_grasp.pipeline import load_pipeline_scenario, run_pipeline

    scenario = load_pipeline_scenario(args.scenario, scene=args.scene, object_name=args.object)
    if args.adaptation is not None:
        scenario.adaptation = args.adaptation
    if args.grasp is not None:
        scenario.grasp = args.grasp
    if args.model is not None:
        scenario.stability_model_path = str(args.model)
    if args.hold is not None:
        if not 0 < args.hold <= 600:
            raise InvalidInputError(f"--hold must be in (0, 600] s, got {args.hold}")
        scenario.timing.hold = args.hold
    if args.replay is not None and args.replay.suffix.lower() != ".html":
        raise InvalidInputError(f"--replay must name an .html file, got {args.replay}")
    dot = args.dot
    if dot is None and args.replay is not None:
        dot = args.replay.with_name(args.replay.stem + "_diagram.dot")
    for option, path in (("--replay", args.replay), ("--dot", dot)):
        if path is not None:
            output_folder(path.parent, option)
    scenario = scenario.validate()
    _notes(scenario)
    result = run_pipeline(scenario, seed=args.seed, replay=args.replay, dot=dot)
    print(json.dumps(result.to_json()))
    if not args.json:
        steps = " -> ".join([result.phase_log[0][1]] + [e[2] for e in result.phase_log]) if result.phase_log else ""
        verdict = "lifted and held" if result.success else f"FAILED ({result.failure or result.final_phase})"
        print(f"{result.object}: {verdict}; lifted {100 * result.lifted_m:.1f} cm; phases {steps}; "
              f"{result.sim_time_s:.2f} s simulated in {result.wall_time_s:.2f} s "
              f"({result.realtime_factor:.2f}x real time)" + (f"; replay: {result.replay}" if result.replay else ""),
              file=sys.stderr)
    return 0 if result.success else 1


def _notes(scenario) -> None:
    """One stderr line each for what a user may not expect: an obstacle that is the same kind
    of object as the target, and the silent setup of an HFTS grasp."""
    target = scenario.scene.target
    for i, o in enumerate(scenario.scene.obstacles):
        if o.name == target.name:
            print(f"drake-grasp pipeline: note: obstacles[{i}] is also a {o.name}, at {o.position[:2]}; the target "
                  f"is the one at {target.position[:2]} (pass --scene for another layout)", file=sys.stderr)
    if scenario.grasp == "hfts":
        print(f"drake-grasp pipeline: building the HFTS grasp data for {target.name} (fingertip space, hierarchy, "
              "arm reach map; about 30 s) ...", file=sys.stderr)
