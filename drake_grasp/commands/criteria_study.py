"""``drake-grasp criteria-study``: the criteria planner's cylinder study (Hester et al. §4, Figs. 3–4).

The study itself is :mod:`drake_grasp.experiments.criteria_study`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_grasp.commands.common import add_object_args, add_seed_arg, finite_float, output_folder
from drake_grasp.errors import InvalidInputError

NAME = "criteria-study"
HELP = ("enumerate every collision-free force-closure grasp at one palm pose, plot Figs. 3-4 of the criteria "
        "paper with Spearman's rho, and compare the direct search with the exhaustive best")


def add_arguments(p) -> None:
    add_object_args(p)
    p.add_argument("--palm-pose", type=int, default=0,
                   help="index of the fixed palm pose among the object's default palm poses (azimuths facing "
                        "the object; default 0: the palm facing -x of the object frame)")
    p.add_argument("--gamma", type=finite_float, default=0.5,
                   help="task selection gamma in [0, 1] of eta_f,i and eta_g (default 0.5)")
    p.add_argument("--starts", type=int, default=10,
                   help="seeded preliminary grasps the direct search also starts from (default 10)")
    add_seed_arg(p, "seed of the surface sampling and the seeded starts (default 0)")
    p.add_argument("--out", type=Path, default=Path("out"),
                   help="output folder: criteria_fig3.png, criteria_fig4.png, criteria_study.json (default out/)")
    p.add_argument("--json", action="store_true", help="print only the JSON summary")


def _summary(d: dict) -> str:
    f3, f4, s = d["trends"]["fig3_JTR_vs_eta_ftr_GQ"], d["trends"]["fig4_vtr_Gh_vs_eta_vtr"], d["search"]
    lines = [f"{d['object']} at palm pose {d['palm_pose_index']}: {d['grid_points']} grid points, accessible "
             f"{d['accessible']}; {d['compatible']} compatible triples, {d['force_closure']} in force closure, "
             f"{d['collision_free_force_closure']} of them collision-free",
             f"Fig. 3  JTR vs eta_ftr*GQ: Spearman rho {f3['spearman_rho']:.3f}, 95% CI {f3['ci95']}",
             f"Fig. 4  vtr(G_h) vs eta_vtr: Spearman rho {f4['spearman_rho']:.3f}, 95% CI {f4['ci95']}"]
    if s:
        p = s["preliminary"]
        lines.append(f"direct search from the preliminary grasp: eta_g {p['eta_g']:.4g} = {100 * p['share_of_best']:.1f} % "
                     f"of the exhaustive best {s['exhaustive_best_eta_g']:.4g}, {p['evaluations']} evaluations "
                     f"({s['evaluation_ratio']}x fewer than {s['exhaustive']['evaluations']}), {p['seconds']:.3f} s "
                     f"vs {s['exhaustive']['seconds']:.2f} s; {s['seeded_starts']} seeded starts: median "
                     f"{100 * s['seeded_share_median']:.1f} % of the best, the best of all "
                     f"{s['seeded_starts'] + 1} runs {100 * s['multistart_share']:.1f} % "
                     f"({s['multistart_evaluations']} evaluations)")
    return "\n".join(lines)


def run(args) -> int:
    from drake_grasp.commands.common import scenario_from
    from drake_grasp.experiments.criteria_study import plot_study, run_study
    from drake_grasp.station.station import object_for
    from drake_grasp.synthesis.criteria_planner import CriteriaPlanner, CriteriaSettings
    from drake_grasp.synthesis.reachability import load_or_build_table

    if not 0.0 <= args.gamma <= 1.0:
        raise InvalidInputError(f"--gamma must be in [0, 1] (< 0.5 motion tasks, > 0.5 force tasks); got {args.gamma}")
    if args.starts < 0:
        raise InvalidInputError(f"--starts must be >= 0; got {args.starts}")
    if args.object is None and args.mesh is None:
        args.object = "cylinder"
    grasp_object = object_for(scenario_from(args))
    output_folder(args.out, "--out")
    table = load_or_build_table(progress=not args.json)
    planner = CriteriaPlanner(grasp_object, table, settings=CriteriaSettings(gamma=args.gamma), seed=args.seed)
    result = run_study(planner, palm_pose_index=args.palm_pose, starts=args.starts, seed=args.seed,
                       progress=not args.json)
    record = result.to_json()
    figures = plot_study(result, args.out)
    record["figures"] = [str(p) for p in figures]
    (args.out / "criteria_study.json").write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record))
    if not args.json:
        print(_summary(record), file=sys.stderr)
        print(f"figures: {', '.join(record['figures'])}", file=sys.stderr)
    return 0
