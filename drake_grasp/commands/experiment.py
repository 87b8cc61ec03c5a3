"""``drake-grasp experiment weight``: the HFTS weight test (Fig. 15) in simulation."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.errors import InvalidInputError

NAME = "experiment"
HELP = "adaptation experiments: `weight` fills the grasped object until it is unstable or drops (HFTS Fig. 15)"


def add_arguments(p) -> None:
    p.add_argument("which", choices=["weight"], help="the experiment (shaking is not implemented yet)")
    p.add_argument("--objects", nargs="+", default=["bottle1", "rivella"], help="objects (default bottle1 rivella)")
    p.add_argument("--conditions", nargs="+", default=["none", "force", "gait"],
                   help="adaptation conditions: none force gait (default all three)")
    p.add_argument("--seeds", type=int, default=5, help="seeds per object and condition (default 5)")
    p.add_argument("--rate", type=float, default=0.02, help="filling rate (kg/s, default 0.02)")
    p.add_argument("--max-time", type=float, default=12.0, help="longest hold (s, default 12)")
    p.add_argument("--model", type=Path, help="a stability model .npz (default: the shipped one)")
    p.add_argument("--out", type=Path, default=Path("out/weight"), help="output folder (default out/weight)")
    p.add_argument("--json", action="store_true", help="print only the JSON line")


def run(args) -> int:
    from drake_grasp.adaptation.experiments import check_runs, plot_time_series, plot_weights, run_weight_experiment
    from drake_grasp.adaptation.experiments import summarise, weight_run
    from drake_grasp.adaptation.stability import StabilityModel

    if args.seeds < 1:
        raise InvalidInputError(f"--seeds must be >= 1, got {args.seeds}")
    if not 0 < args.rate <= 1:
        raise InvalidInputError(f"--rate must be in (0, 1] kg/s, got {args.rate}")
    if not 0 < args.max_time <= 120:
        raise InvalidInputError(f"--max-time must be in (0, 120] s, got {args.max_time}")
    model = StabilityModel.load(args.model)
    runs = run_weight_experiment(args.objects, conditions=args.conditions, seeds=range(args.seeds), model=model,
                                 out_dir=args.out, rate=args.rate, max_time=args.max_time)
    figure = plot_weights(runs, args.out / "weight.png")
    for condition in args.conditions:  # Fig. 18-style plot of seed 0 on the first object
        weight_run(args.objects[0], condition, 0, model=model, rate=args.rate, max_time=args.max_time,
                   record=lambda rec, c=condition: plot_time_series(
                       rec, args.out / f"time_{args.objects[0]}_{c}.png", f"{args.objects[0]}, {c}", model.threshold))
    table = summarise(runs)
    out = {"summary_g": table, "figure": str(figure), "runs": len(runs)}
    print(json.dumps(out))
    if not args.json:
        for o, cs in table.items():
            cells = ", ".join(f"{c} {m:.0f} ± {s:.0f} g" for c, (m, s, _) in cs.items())
            print(f"{o}: {cells}", file=sys.stderr)
    check_runs(runs)
    return 0
