"""``drake-grasp enclose``: close the fingers on an object with minimum-momentum knots and
measure the master fingertip's momentum at first contact against the baselines."""

from __future__ import annotations

import json
import sys
from pathlib import Path

NAME = "enclose"
HELP = "measure fingertip momentum at first contact: minimum-momentum knots vs linear vs minimum jerk"


def add_arguments(p) -> None:
    from drake_grasp.commands.common import add_object_args, finite_float
    from drake_grasp.enclose.hand_plan import PRESHAPE_TYPES

    add_object_args(p)
    p.add_argument("--preshape", choices=PRESHAPE_TYPES, default="cylindrical",
                   help="preshape type (default cylindrical)")
    p.add_argument("--duration", type=finite_float, default=0.5, help="closing duration T in s (default 0.5)")
    p.add_argument("--json", action="store_true", help="print only the JSON line")
    p.add_argument("--replay", action="store_true", help="record a Meshcat replay of the minimum-momentum run "
                                                         "to OUT/enclose.html")
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")


def run(args) -> int:
    from drake_grasp.commands.common import output_folder, scenario_from
    from drake_grasp.enclose.hand_plan import PROFILES
    from drake_grasp.errors import InvalidInputError
    from drake_grasp.station import make_station
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.experiments.enclose import enclose_setup, format_table, run_enclose, summarize

    if not 0 < args.duration <= 10:
        raise InvalidInputError(f"--duration must be in (0, 10] s, got {args.duration}")
    scenario = scenario_from(args)
    if args.replay:
        output_folder(args.out, "--out")
    kin = RobotKinematics(scenario.models)
    setup = enclose_setup(make_station(scenario=scenario), kin, args.preshape)
    trials = []
    for profile in PROFILES:
        meshcat = None
        if args.replay and profile == "min_momentum":
            from drake_grasp.station.replay import frame_hand, start_meshcat

            meshcat = start_meshcat()
            frame_hand(meshcat, scenario.object.position)
        trials.append(run_enclose(scenario, preshape=args.preshape, profile=profile, duration=args.duration,
                                  kin=kin, setup=setup, meshcat=meshcat,
                                  replay_path=args.out / "enclose.html" if meshcat else None))
    rows = summarize(trials)
    print(json.dumps({"rows": rows, "trials": [t.to_json() for t in trials]}))
    if not args.json:
        print(format_table(rows), file=sys.stderr)
    mm = next(r for r in rows if r["profile"] == "min_momentum")
    return 0 if mm["touched"] and mm["momentum_ratio"] is not None and mm["momentum_ratio"] < 1 else 1
