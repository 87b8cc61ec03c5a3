"""The chained pipeline in one diagram: reach, approach, enclose, grip, lift, hold.

Builds the pipeline diagram for a scene (default: the built-in reach scene with
``--object`` as the target), writes its Graphviz picture (``pipeline_diagram.dot``/``.svg``),
runs it once and writes the result as JSON and the Meshcat replay (``pipeline.html``) to
``--out``; also a phase-timeline figure (``pipeline_phases.png``: simulated time per phase
and the wall time it took).

    python diagrams/pipeline.py --object bottle1 --out out/pipeline
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from drake_grasp.pipeline import load_pipeline_scenario, run_pipeline


def save_timeline(result, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result.phases)
    sim = [result.phases[n]["sim_s"] for n in names]
    wall = [result.phases[n]["wall_s"] for n in names]
    fig, ax = plt.subplots(figsize=(7, 2.6))
    left_s = left_w = 0.0
    for i, (name, s, w) in enumerate(zip(names, sim, wall)):
        color = f"C{i}"
        ax.barh(1, s, left=left_s, color=color, edgecolor="k")
        ax.barh(0, w, left=left_w, color=color, edgecolor="k", label=name)
        left_s, left_w = left_s + s, left_w + w
    ax.set_yticks([0, 1], ["wall", "simulated"])
    ax.set_xlabel("time (s)")
    ax.set_title(f"{result.object}: {'held' if result.success else 'failed'}; real-time factor "
                 f"{result.realtime_factor:.2f} (wall), {result.sim_time_s / result.cpu_time_s:.2f} (CPU)")
    ax.legend(ncol=len(names), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.35))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", help="target object (default: the scene's)")
    parser.add_argument("--scene", type=Path, help="reach scene YAML (default: the built-in default)")
    parser.add_argument("--scenario", type=Path, help="pipeline scenario YAML")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("out/pipeline"))
    parser.add_argument("--no-replay", action="store_true")
    args = parser.parse_args(argv)
    scenario = load_pipeline_scenario(args.scenario, scene=args.scene, object_name=args.object)
    args.out.mkdir(parents=True, exist_ok=True)
    result = run_pipeline(scenario, seed=args.seed, replay=None if args.no_replay else args.out / "pipeline.html",
                          dot=args.out / "pipeline_diagram.dot")
    (args.out / "pipeline_result.json").write_text(json.dumps(result.to_json(), indent=2, default=str))
    save_timeline(result, args.out / "pipeline_phases.png")
    print(json.dumps({k: v for k, v in result.to_json().items() if k not in ("classification",)}, default=str))
    return 0 if result.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
