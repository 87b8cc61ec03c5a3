"""``drake-grasp experiment weight|shake``: the HFTS weight (Fig. 15) and shaking (Figs. 20, 21) tests."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_batch_arguments, strict_json
from drake_grasp.errors import InvalidInputError, TaskFailedError

NAME = "experiment"
HELP = ("adaptation experiments: `weight` fills the grasped object until it is unstable or drops (HFTS Fig. 15); "
        "`shake` shakes it at 2-8 m/s² (Fig. 20)")


def add_arguments(p) -> None:
    p.add_argument("which", choices=["weight", "shake"], help="the experiment")
    p.add_argument("--objects", nargs="+", default=["bottle1", "rivella"], help="objects (default bottle1 rivella)")
    p.add_argument("--conditions", nargs="+", default=["none", "force", "gait"],
                   help="adaptation conditions: none force gait (default all three)")
    p.add_argument("--seeds", type=int, default=5, help="seeds per object and condition (default 5)")
    p.add_argument("--rate", type=float, default=0.1,
                   help="filling rate (kg/s, default 0.1: without adaptation our grasps drop at 0.35-0.7 kg)")
    p.add_argument("--max-time", type=float, default=15.0,
                   help="longest hold (s, default 15: up to 1.5 kg more than the empty object at 0.1 kg/s)")
    p.add_argument("--model", type=Path, help="a stability model .npz (default: the shipped one)")
    p.add_argument("--plot-object", help="weight: the object of the Fig. 18-style time plots (seed 0 of each "
                   "condition; default the first of --objects)")
    p.add_argument("--controller", type=Path, help="weight: the controller's YAML (a ControllerConfig; default "
                   "drake_grasp/experiments/weight.yaml)")
    p.add_argument("--out", type=Path, help="output folder (default out/<experiment>)")
    p.add_argument("--json", action="store_true", help="print only the JSON line")
    p.add_argument("--check", action="store_true",
                   help="weight: exit 1 when a target of the table (weight_table.md) is NOT MET")
    add_batch_arguments(p, "--out")
    shake = p.add_argument_group("shake (HFTS Figs. 20, 21)")
    shake.add_argument("--axis", nargs="+", default=["horizontal"],
                       help="shaking axes: horizontal (palm normal) vertical (default horizontal)")
    shake.add_argument("--payloads", nargs="+", type=float, default=[0.02],
                       help="payloads added to the object, kg (default 0.02; the paper: 0.01-0.05)")
    shake.add_argument("--cycles", type=int, default=2, help="shakes per acceleration level (default 2)")
    shake.add_argument("--accelerations", nargs="+", type=float,
                       help="peak accelerations of the levels, m/s² (default 2 3 4 5 6 7 8, as the paper)")


def run(args) -> int:
    from drake_grasp.batch import BatchInterrupted

    try:
        return _run(args)
    except BatchInterrupted as exc:  # what was done is kept; the same command resumes
        print(f"drake-grasp experiment {args.which}: {exc}", file=sys.stderr)
        return 130


def _run(args) -> int:
    from drake_grasp.batch import BatchOptions
    from drake_grasp.experiments.plots import plot_time_series, plot_weights, score_label
    from drake_grasp.experiments.weight import (check_runs, gait_summary, report, run_weight_experiment, summarise,
                                                weight_controller)
    from drake_grasp.adaptation.stability_model import StabilityModel

    args.out = args.out or Path("out") / args.which
    batch = BatchOptions.from_args(args, default_results=args.out)  # InvalidInputError on a bad combination
    if args.which == "shake":
        return _run_shake(args, batch)
    if args.seeds < 1:
        raise InvalidInputError(f"--seeds must be >= 1, got {args.seeds}")
    if not 0 < args.rate <= 1:
        raise InvalidInputError(f"--rate must be in (0, 1] kg/s, got {args.rate}")
    if not 0 < args.max_time <= 120:
        raise InvalidInputError(f"--max-time must be in (0, 120] s, got {args.max_time}")
    plot_object = args.plot_object or args.objects[0]
    if plot_object not in args.objects:
        raise InvalidInputError(f"--plot-object {plot_object!r} is not one of --objects {args.objects}")
    model = StabilityModel.load(args.model)
    controller = weight_controller(args.controller)  # InvalidInputError naming a bad field
    records = {(plot_object, c, 0): None for c in args.conditions}  # for the Fig. 18-style plots (kept, so
    runs = run_weight_experiment(args.objects, conditions=args.conditions, seeds=range(args.seeds),  # a rerun reads them)
                                 model=args.model, out_dir=args.out, rate=args.rate, max_time=args.max_time,
                                 batch=batch, records=records, controller=controller)
    args.out.mkdir(parents=True, exist_ok=True)
    figure = plot_weights(runs, args.out / "weight.png")
    for (name, condition, seed), rec in records.items():  # seed 0 of the first object
        plot_time_series(rec, args.out / f"time_{name}_{condition}.png", f"{name}, {condition}", model.threshold,
                         score_label(model))
    table = summarise(runs)
    gaits = gait_summary(runs)  # Fig. 21 from the force + gaiting runs
    (args.out / "gait_statistics.json").write_text(json.dumps(json.loads(strict_json(gaits)), indent=2))
    text = report(runs)
    (args.out / "weight_table.md").write_text(text)
    out = {"summary_g": table, "gait_statistics": gaits, "figure": str(figure), "runs": len(runs)}
    print(strict_json(out))
    if not args.json:
        for o, cs in table.items():
            cells = ", ".join(f"{c} {m:.0f} ± {s:.0f} g" for c, (m, s, _) in cs.items())
            print(f"{o}: {cells}", file=sys.stderr)
        if "all" in gaits:
            g = gaits["all"]
            print(f"gaiting: {g['gaits_per_run']} gaits per run, plan time median {g['plan_time_ms']['median']} ms "
                  f"(CPU {g['plan_cpu_ms']['median']} ms) over {g['plan_time_ms']['n']} plans", file=sys.stderr)
    check_runs(runs)
    missed = [line[2:] for line in text.splitlines() if line.endswith("NOT MET")]
    if args.check and missed:
        raise TaskFailedError(f"{len(missed)} target(s) missed (--check): " + "; ".join(missed))
    return 0


def _run_shake(args, batch) -> int:
    from drake_grasp.experiments.shake import ShakeProfile, run_shake_experiment
    from drake_grasp.experiments.shake_report import check_runs, plot_max_accelerations, summarise
    from drake_grasp.adaptation.stability_model import StabilityModel

    if args.seeds < 1:
        raise InvalidInputError(f"--seeds must be >= 1, got {args.seeds}")
    levels = {"accelerations": tuple(args.accelerations)} if args.accelerations else {}
    profile = ShakeProfile(cycles=args.cycles, **levels)  # InvalidInputError on bad --cycles/--accelerations
    StabilityModel.load(args.model)  # a missing file: exit 2 before any run
    runs = run_shake_experiment(args.objects, conditions=args.conditions, seeds=range(args.seeds), axes=args.axis,
                                payloads=args.payloads, model=args.model, out_dir=args.out, profile=profile,
                                batch=batch)
    figure = plot_max_accelerations(runs, args.out / "shake.png")
    table = summarise(runs)
    print(strict_json({"summary": table, "figure": str(figure), "runs": len(runs)}))
    if not args.json:
        for axis, objs in table.items():
            for o, cs in objs.items():
                cells = ", ".join(f"{c} {v['max_acc_mean']:.1f} ± {v['max_acc_std']:.1f} m/s² "
                                  f"(achieved/commanded {v['achieved_over_commanded']:.3f})" for c, v in cs.items())
                print(f"{axis} {o}: {cells}", file=sys.stderr)
    check_runs(runs)
    return 0
