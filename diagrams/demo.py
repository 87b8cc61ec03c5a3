"""The station and the scripted grasp as diagrams: writes the Graphviz pictures, runs
the grasp, writes the replay.

    python diagrams/demo.py [--scenario FILE] [--object NAME] [--out out/demo]

Outputs in OUT: ``station_diagram.dot`` (the station alone, two levels deep),
``demo_diagram.dot`` (station + trajectory sources), ``.svg`` of both where Graphviz's
``dot`` exists, ``demo.html`` (the Meshcat replay) and ``demo.json`` (the result).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, help="scenario YAML (default: the built-in default)")
    ap.add_argument("--object", help="override the scenario's object")
    ap.add_argument("--out", type=Path, default=Path("out/demo"))
    args = ap.parse_args(argv)

    import logging

    import pydrake.common  # noqa: F401

    logging.getLogger("drake").setLevel(logging.WARNING)
    from drake_grasp.errors import InvalidInputError
    from drake_grasp.station import load_scenario, make_station
    from drake_grasp.station.replay import save_diagram
    from drake_grasp.experiments.station_check import run_demo

    try:
        scenario = load_scenario(args.scenario, overrides={"object.name": args.object} if args.object else None)
        written = save_diagram(make_station(scenario=scenario).diagram, args.out / "station_diagram.dot", max_depth=2)
        result = run_demo(scenario, out_dir=args.out, replay=True)
    except InvalidInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    (args.out / "demo.json").write_text(json.dumps(result.to_json(), indent=2))
    print(json.dumps(result.to_json()))
    print("wrote", ", ".join([*written.values(), str(args.out / "demo_diagram.dot"), str(result.replay)]))
    return 0 if result.held else 1


if __name__ == "__main__":
    raise SystemExit(main())
