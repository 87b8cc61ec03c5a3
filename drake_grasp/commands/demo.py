"""``drake-grasp demo``: the scripted preshape, close, lift and hold."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_object_args, add_seed_arg, finite_float, output_folder, scenario_from
from drake_grasp.errors import InvalidInputError

NAME = "demo"
HELP = "scripted preshape, close, lift by 10 cm, hold for 2 s"


def add_arguments(p) -> None:
    add_object_args(p)
    p.add_argument("--duration", type=finite_float, help="hold time after the lift (s, default 2)")
    p.add_argument("--out", type=Path, default=Path("out/demo"),
                   help="output folder of demo.html, the replay (default out/demo/; `make demo` writes the "
                        "pipeline's replay to out/demo.html)")
    p.add_argument("--no-replay", action="store_true", help="do not record the Meshcat replay")
    p.add_argument("--json", action="store_true", help="print only the JSON line")
    add_seed_arg(p, "random seed (the scripted demo draws none today)")


def run(args) -> int:
    from drake_grasp.experiments.station_check import DemoTiming, run_demo

    scenario = scenario_from(args)
    output_folder(args.out, "--out")
    timing = DemoTiming()
    if args.duration is not None:
        if not 0 < args.duration <= 600:
            raise InvalidInputError(f"--duration must be in (0, 600] s, got {args.duration}")
        timing.hold = args.duration
    result = run_demo(scenario, timing=timing, out_dir=args.out, replay=not args.no_replay)
    print(json.dumps(result.to_json()))
    if not args.json:
        verdict = "held" if result.held else "NOT held"
        print(
            f"{result.object}: lifted {100 * result.lifted_height_m:.1f} cm, {verdict}; "
            f"{result.realtime_factor:.2f}x real time" + (f"; replay: {result.replay}" if result.replay else ""),
            file=sys.stderr,
        )
    return 0 if result.held else 1
