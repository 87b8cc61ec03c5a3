"""Enclose phase: arrival momentum and impulse of the master fingertip in the station
(minimum-momentum knots vs linear joint interpolation vs minimum jerk, same duration),
tracking error, and planning time per finger per plan (before/after timing of the
knot planner on fixed problems).

    python benchmarks/enclose.py --out out/bench/enclose.json [--objects cylinder,bottle1,box]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from drake_grasp.enclose.hand_plan import PRESHAPE_TYPES, PROFILES
from drake_grasp.tasks.enclose import format_table, planning_times, run_table, summarize


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench/enclose.json"))
    parser.add_argument("--objects", default="cylinder,bottle1,box")
    parser.add_argument("--preshapes", default=",".join(PRESHAPE_TYPES))
    parser.add_argument("--duration", type=float, default=0.5)
    args = parser.parse_args(argv)
    wall = time.perf_counter()
    trials, errors = run_table(args.objects.split(","), args.preshapes.split(","), PROFILES,
                               duration=args.duration, keep_going=True)
    rows = summarize(trials)
    print(format_table(rows))
    for e in errors:
        print("setup failed:", e, file=sys.stderr)
    timing = planning_times()
    for k, v in timing.items():
        print(f"{k}: {v:.3f}" if isinstance(v, float) else f"{k}: {v}")
    ratios = [r["momentum_ratio"] for r in rows if r["profile"] == "min_momentum" and r["momentum_ratio"]]
    out = {"rows": rows, "trials": [t.to_json() for t in trials], "setup_failures": errors,
           "planning": timing, "median_momentum_ratio_vs_linear": float(np.median(ratios)) if ratios else None,
           "wall_time_s": time.perf_counter() - wall}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
