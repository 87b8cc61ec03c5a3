"""The shaking experiment's figures: Fig. 20 (max acceleration survived per object,
condition and axis) from a runs file, and one run per condition with a Meshcat replay
and a Fig. 18-style time plot (stiffness, gaits, log-likelihood) plus the palm's
commanded and achieved displacement along the shaking axis.

    python diagrams/adaptation_shake.py --runs out/shake/p20/shake.jsonl \
        --object rivella --axis horizontal --out out/shake/figures
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def plot_palm(samples: dict, profile, t0: float, direction, path: Path, title: str) -> Path:
    """Commanded vs achieved palm displacement (cm) along the shaking axis, from the
    shake's start."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(samples["t"])
    p = np.asarray(samples["p"]).reshape(-1, 3)
    x = (p - p[np.searchsorted(t, t0)]) @ np.asarray(direction)
    s = profile.displacement(t - t0)[0]
    fig, ax = plt.subplots(figsize=(6, 2.6))
    ax.plot(t, 100 * s, color="gray", lw=1.5, label="commanded")
    ax.plot(t, 100 * x, color="k", lw=0.8, label="achieved")
    for b in t0 + profile.level_starts:
        ax.axvline(b, color="gray", lw=0.4, ls=":")
    ax.set_xlim(t0 - 0.5, t0 + profile.duration + 0.2)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("palm along axis (cm)")
    ax.set_title(title)
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def markdown_tables(summary: dict) -> str:
    """Fig. 20 (max acceleration, paper criterion and drops alone, tracking) and Fig. 21
    (gaiting statistics) of :func:`~drake_grasp.experiments.shake_report.summarise` as Markdown."""
    def f(v, fmt):
        return "–" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)

    lines = ["| axis | object | condition | n | max acc. (m/s²) | max acc., drops only | dropped | "
             "unstable at rest | achieved/commanded |", "|---|---|---|---|---|---|---|---|---|"]
    for axis, objs in summary.items():
        for o, cs in objs.items():
            for c, v in cs.items():
                lines.append(f"| {axis} | {o} | {c} | {v['n']} | {v['max_acc_mean']:.1f} ± {v['max_acc_std']:.1f} | "
                             f"{v['max_acc_held_mean']:.1f} ± {v['max_acc_held_std']:.1f} | {v['dropped']} | "
                             f"{f(v['unstable_at_rest'], '.2f')} | {f(v['achieved_over_commanded'], '.3f')} |")
    lines += ["", "| axis | object | gaits per run | duration (ms) | likelihood improvement | plan time (ms) | "
              "rest-length error (m) | nodes explored |", "|---|---|---|---|---|---|---|---|"]
    for axis, objs in summary.items():
        for o, cs in objs.items():
            v = cs.get("gait")
            if v is not None:
                lines.append(f"| {axis} | {o} | {f(v['gaits_per_run'], '.1f')} | {f(v['gait_duration_ms'], '.0f')} | "
                             f"{f(v['likelihood_improvement'], '.1f')} | {f(v['plan_time_ms'], '.1f')} | "
                             f"{f(v['rest_length_error_m'], '.4f')} | {f(v['nodes_explored'], '.0f')} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    from drake_grasp.experiments.plots import plot_time_series, score_label
    from drake_grasp.experiments.weight import seeded_scenario
    from drake_grasp.experiments.shake import AXES, ShakeProfile, load_runs, shake_run
    from drake_grasp.experiments.shake_report import plot_max_accelerations, summarise
    from drake_grasp.adaptation.stability_model import StabilityModel
    from drake_grasp.adaptation.supervisor import ADAPTATION_MODES
    from drake_grasp.station import make_station
    from drake_grasp.station.replay import frame_station, save_replay, start_meshcat

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, nargs="*", default=[], help="shake.jsonl results files to plot (Fig. 20)")
    parser.add_argument("--object", default="rivella", help="the object of the replayed runs")
    parser.add_argument("--axis", choices=AXES, default="horizontal")
    parser.add_argument("--payload", type=float, default=0.02, help="kg added to the object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--conditions", nargs="*", default=list(ADAPTATION_MODES),
                        help="conditions to replay (none: only the figure)")
    parser.add_argument("--cycles", type=int, default=2, help="shakes per level")
    parser.add_argument("--model", type=Path, help="stability model .npz (default: the shipped one)")
    parser.add_argument("--out", type=Path, default=Path("out/shake/figures"))
    parser.add_argument("--no-replay", action="store_true", help="run without Meshcat")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    result: dict = {}

    if args.runs:
        runs = [r for f in args.runs for r in load_runs(f)]
        for axis in sorted({r.axis for r in runs}):
            chosen = [r for r in runs if r.axis == axis]
            result[f"fig20_{axis}"] = str(plot_max_accelerations(chosen, args.out / f"shake_{axis}.png"))
        result["summary"] = summarise(runs)
        (args.out / "shake_tables.md").write_text(markdown_tables(result["summary"]) + "\n")

    model = StabilityModel.load(args.model)
    profile = ShakeProfile(cycles=args.cycles)
    for condition in args.conditions:
        meshcat = None if args.no_replay else start_meshcat()
        scenario = seeded_scenario(args.object, args.seed, 1.0)
        if meshcat is not None:
            frame_station(meshcat, scenario.object.position)
        station = make_station(scenario=scenario, meshcat=meshcat)
        tag = f"{args.object}_{args.axis}_{condition}"

        def start(root, ad, station=station):
            if station.visualizer is not None:
                station.visualizer.StartRecording(False)

        records, trace = [], {}
        r = shake_run(args.object, condition, args.seed, axis=args.axis, payload=args.payload, model=model,
                      profile=profile, station=station, on_start=start, record=records.append, trace=trace)
        rec = records[0]
        plot_time_series(rec, args.out / f"time_{tag}.png", f"{args.object} +{1000 * args.payload:.0f} g, "
                         f"{args.axis} shake, {condition}", model.threshold, score_label(model))
        entry = {k: v for k, v in r.to_json().items() if k not in ("arm",)}
        entry["time_plot"] = str(args.out / f"time_{tag}.png")
        entry["palm_plot"] = str(plot_palm(trace, profile, trace["t0"], trace["direction"],
                                           args.out / f"palm_{tag}.png", f"{tag}: palm along the shaking axis"))
        if meshcat is not None:
            entry["replay"] = str(save_replay(meshcat, station.visualizer, args.out / f"shake_{tag}.html"))
        result[condition] = entry
    (args.out / "shake_figures.json").write_text(json.dumps(result, indent=2))
    print(json.dumps({k: v for k, v in result.items() if k != "summary"}, indent=2))
    return 0 if all(result[c]["finite"] for c in args.conditions) else 1


if __name__ == "__main__":
    raise SystemExit(main())
