"""``drake-grasp reach``: recognise the scene and reach the pre-grasp pose among obstacles."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_seed_arg, output_folder

NAME = "reach"
HELP = "reach the pre-grasp pose of a target among 2-4 obstacles through the Newton field"


def add_arguments(p) -> None:
    p.add_argument("--scene", type=Path, help="a reach scene YAML file (default: the built-in default scene)")
    add_seed_arg(p, "seed of the simulated views (default 0)")
    p.add_argument("--json", action="store_true", help="print only the JSON line")
    p.add_argument("--replay", action="store_true", help="record a Meshcat replay to OUT/reach.html")
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")


def run(args) -> int:
    from drake_grasp.reach.scene import load_scene
    from drake_grasp.experiments.reach import run_reach

    scene = load_scene(args.scene)
    output_folder(args.out, "--out")
    result = run_reach(scene, seed=args.seed, out_dir=args.out, replay=args.replay)
    print(json.dumps(result.to_json()))
    if not args.json:
        verdict = "arrived" if result.arrived else "did NOT arrive"
        touch = "touched an object" if result.touched else "touched nothing"
        clear = min([*result.min_clearance_m.values(), result.min_clearance_target_m])
        print(
            f"{result.target}: {verdict} ({1000 * result.final_position_error_m:.1f} mm), {touch} "
            f"(min clearance {1000 * clear:.0f} mm); {result.sim_time_s:.2f} s simulated in "
            f"{result.wall_time_s:.2f} s" + (f"; replay: {result.replay}" if result.replay else ""),
            file=sys.stderr,
        )
    return 0 if result.success else 1
