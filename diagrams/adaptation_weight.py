"""One run of the weight experiment with a Meshcat replay, the Fig. 18-style time plot and
the adaptation diagram's Graphviz picture.

    python diagrams/adaptation_weight.py --scenario drake_grasp/station/scenarios/default.yaml \
        --condition gait --out out/adaptation
    python diagrams/adaptation_weight.py --object bottle2 --seed 0 --condition force --out out/weight_v5
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    from drake_grasp.experiments.episode import run_episode
    from drake_grasp.experiments.plots import plot_time_series, score_label
    from drake_grasp.experiments.weight import UNSTABLE_STOP, weight_controller
    from drake_grasp.adaptation.gaiting import gaiting_planner_for
    from drake_grasp.adaptation.stability_model import StabilityModel
    from drake_grasp.adaptation.supervisor import ADAPTATION_MODES
    from drake_grasp.station import load_scenario, make_station
    from drake_grasp.station.replay import frame_station, save_diagram, save_replay, start_meshcat

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, help="station scenario YAML (default: the built-in default)")
    parser.add_argument("--object", help="an object placed as in the weight experiment's --seed (overrides the "
                        "scenario's object, position and yaw; tactile noise as there)")
    parser.add_argument("--seed", type=int, default=0, help="with --object: the experiment's seed (default 0)")
    parser.add_argument("--condition", choices=ADAPTATION_MODES, default="gait")
    parser.add_argument("--rate", type=float, default=0.1, help="filling rate (kg/s, default 0.1)")
    parser.add_argument("--duration", type=float, default=15.0, help="longest hold (s, default 15)")
    parser.add_argument("--controller", type=Path, help="the controller's YAML (default the weight experiment's, "
                        "drake_grasp/experiments/weight.yaml)")
    parser.add_argument("--max-stiffness", type=float, help="force adaptation's bound (N/m, default the controller's)")
    parser.add_argument("--model", type=Path, help="stability model .npz (default: the shipped one)")
    parser.add_argument("--out", type=Path, default=Path("out/adaptation"))
    parser.add_argument("--no-replay", action="store_true")
    args = parser.parse_args(argv)

    scenario = load_scenario(args.scenario)
    noise = None
    if args.object:
        from drake_grasp.experiments.weight import seeded_scenario
        from drake_grasp.adaptation.tactile import TactileNoise

        scenario = seeded_scenario(args.object, args.seed, scenario.plant.friction)
        noise = TactileNoise(noise=0.01, seed=args.seed)
    model = StabilityModel.load(args.model)
    meshcat = None if args.no_replay else start_meshcat()
    if meshcat is not None:
        frame_station(meshcat, scenario.object.position)
    station = make_station(scenario=scenario, meshcat=meshcat)
    m0 = station.grasp_object.mass
    tag = f"{scenario.object.name}_{args.condition}"

    def start(root, ad):
        save_diagram(ad.diagram, args.out / "adaptation_diagram.dot")
        if station.visualizer is not None:
            station.visualizer.StartRecording(False)

    controller = weight_controller(args.controller)  # the weight experiment's controller and planner options
    if args.max_stiffness is not None:
        controller.impedance.max_stiffness = args.max_stiffness
        controller.validate()

    def planner(st):
        return gaiting_planner_for(st, config=controller.gait_search)
    rec = run_episode(scenario, duration=args.duration, model=model, adaptation=args.condition, station=station,
                      mass_schedule=lambda t: m0 + args.rate * max(t, 0.0), unstable_stop=UNSTABLE_STOP,
                      on_start=start, controller=controller, tactile_noise=noise,
                      planner_factory=planner if args.condition == "gait" else None)
    plot = plot_time_series(rec, args.out / f"time_{tag}.png", f"{scenario.object.name}, {args.condition}",
                            model.threshold, score_label(model))
    result = {"object": scenario.object.name, "condition": args.condition, "dropped": rec.dropped,
              "weight_held_kg": float(rec.mass[-1]), "switches": rec.switch_log, "time_plot": str(plot),
              "finite": rec.finite, "max_stiffness_N_per_m": np.max(rec.stiffness, axis=0).tolist()}
    if meshcat is not None:
        result["replay"] = str(save_replay(meshcat, station.visualizer, args.out / f"weight_{tag}.html"))
    (args.out / f"weight_{tag}.json").write_text(json.dumps(result, indent=2))
    print(json.dumps({k: v for k, v in result.items() if k != "switches"}, indent=2))
    return 0 if rec.finite else 1


if __name__ == "__main__":
    raise SystemExit(main())
