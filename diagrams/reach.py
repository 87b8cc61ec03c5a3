"""The reach phase in simulation: a target among obstacles, the Newton field, diff IK.

Builds the reach diagram for a scene file (default: ``drake_grasp/reach/scenes/default.yaml``),
writes its Graphviz picture (``reach_diagram.dot``/``.svg``), runs the reach and writes the
result as JSON and the Meshcat replay (``reach.html``) to ``--out``.

    python diagrams/reach.py --scene drake_grasp/reach/scenes/default.yaml --out out/reach
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from drake_grasp.reach.scene import load_scene
from drake_grasp.experiments.reach import run_reach


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, help="reach scene YAML (default: the built-in default)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("out/reach"))
    parser.add_argument("--no-replay", action="store_true")
    args = parser.parse_args(argv)
    result = run_reach(load_scene(args.scene), seed=args.seed, out_dir=args.out, replay=not args.no_replay, dot=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "reach_result.json").write_text(json.dumps(result.to_json(), indent=2))
    print(json.dumps({k: v for k, v in result.to_json().items() if k != "classification_history"}, indent=2))
    return 0 if result.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
