"""Enclose phase: arrival momentum and impulse of the master fingertip in the station
(minimum-momentum knots vs linear joint interpolation vs minimum jerk, same duration,
same start and end configurations), first-contact diagnostics, tracking error, and
planning time per finger per plan — side by side with a baseline git revision.

    python benchmarks/enclose.py --out out/bench/enclose.json [--objects cylinder,bottle1,box,bottle2]
        [--preshapes pinch,fingertip,cylindrical,hook] [--baseline-ref HEAD] [--no-station] [--no-planning]

``--baseline-ref REF`` extracts ``drake_grasp/`` at ``REF`` with ``git archive`` (read-only)
into a temporary folder and times :func:`~drake_grasp.experiments.enclose.planning_times` there
and in the working tree, alternating the two in subprocesses so that both see the same
machine load. The JSON's ``planning`` table holds the medians per preshape: the knot plan's
wall time (the target's measure), its CPU time (this process only: under load the wall time
includes other processes' time slices) and the whole ``plan_enclose`` call with the time
parametrisation and the slaves' IK at every trajectory sample; a revision that does not
report a column shows ``-``; ``total x`` is the baseline's whole call over this tree's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from drake_grasp.enclose.hand_plan import PRESHAPE_TYPES, PROFILES
from drake_grasp.experiments.enclose import format_table, run_table, summarize

ROOT = Path(__file__).resolve().parents[1]
_TIMER = ("import json, sys; from drake_grasp.experiments.enclose import planning_times; "
          "print(json.dumps(planning_times(int(sys.argv[1]))))")


def _time_in(pythonpath: Path, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(pythonpath))
    out = subprocess.run([sys.executable, "-c", _TIMER, str(repeats)], env=env, cwd=tempfile.gettempdir(),
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def planning_side_by_side(ref: str | None, *, rounds: int = 3, repeats: int = 20) -> dict:
    """Median ms per finger per plan for each preshape: the working tree and, if ``ref``
    is given, that git revision, measured alternately ``rounds`` times."""
    runs: dict[str, list[dict]] = {"current": []}
    with tempfile.TemporaryDirectory() as tmp:
        paths = {"current": ROOT}
        if ref:
            archive = Path(tmp) / "ref.tar"
            subprocess.run(["git", "archive", "--format=tar", "-o", str(archive), ref, "drake_grasp"],
                           cwd=ROOT, check=True)
            with tarfile.open(archive) as tar:
                tar.extractall(Path(tmp) / "ref", filter="data")
            paths[ref] = Path(tmp) / "ref"
            runs[ref] = []
        for _ in range(rounds):
            for name, path in paths.items():
                runs[name].append(_time_in(path, repeats))
    def median(rs, key):
        values = [r[key] for r in rs if key in r]
        return float(np.median(values)) if values else None

    table = {}
    for kind in PRESHAPE_TYPES:
        row = {}
        for name, rs in runs.items():
            row[name] = median(rs, f"{kind}_ms_per_finger")
            row[f"{name}_cpu"] = median(rs, f"{kind}_cpu_ms_per_finger")
            row[f"{name}_total"] = median(rs, f"{kind}_total_ms_per_finger")
        if ref:
            row["speedup"] = row[ref] / row["current"]
            if row[f"{ref}_total"] and row["current_total"]:
                row["total_speedup"] = row[f"{ref}_total"] / row["current_total"]
        last = runs["current"][-1]
        row.update(status=last[f"{kind}_status"], knots=last.get(f"{kind}_knots"),
                   fingers=last.get(f"{kind}_fingers"), final_error_m=last.get(f"{kind}_final_error_m"))
        table[kind] = row
    loads = [r["load_average"] for r in runs["current"] if "load_average" in r]
    return {"baseline_ref": ref, "rounds": rounds, "repeats": repeats, "ms_per_finger": table,
            "load_average": float(np.mean(loads)) if loads else None}


def format_planning(planning: dict) -> str:
    """ms per finger per plan: knot plan wall / CPU, whole call; the baseline's if timed."""
    ref = planning["baseline_ref"]

    def f(x, width=9):
        return f"{x:{width}.3f}" if x is not None else f"{'-':>{width}}"

    head = f"{'preshape':11} {'knots':>5} {'plan':>9} {'plan cpu':>9} {'total':>9}"
    if ref:
        head += f" {ref[:10] + ' plan':>15} {'cpu':>9} {'total':>9} {'speedup':>7} {'total x':>7}"
    lines = [f"ms per finger per plan (load average {planning.get('load_average') or 0:.1f})", head]
    for kind, row in planning["ms_per_finger"].items():
        line = (f"{kind:11} {row.get('knots') or 0:5d} {f(row['current'])} {f(row['current_cpu'])} "
                f"{f(row['current_total'])}")
        if ref:
            line += (f" {f(row[ref], 15)} {f(row[f'{ref}_cpu'])} {f(row[f'{ref}_total'])} {row['speedup']:7.1f}"
                     f" {row.get('total_speedup') or float('nan'):7.1f}")
        lines.append(line)
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench/enclose.json"))
    parser.add_argument("--objects", default="cylinder,bottle1,box,bottle2")
    parser.add_argument("--preshapes", default=",".join(PRESHAPE_TYPES))
    parser.add_argument("--duration", type=float, default=0.5)
    parser.add_argument("--baseline-ref", default=None, help="git revision to time the planner against")
    parser.add_argument("--no-station", action="store_true", help="planning times only")
    parser.add_argument("--no-planning", action="store_true", help="station trials only")
    args = parser.parse_args(argv)
    wall = time.perf_counter()
    out: dict = {}
    if not args.no_station:
        trials, errors = run_table(args.objects.split(","), args.preshapes.split(","), PROFILES,
                                   duration=args.duration, keep_going=True)
        rows = summarize(trials)
        print(format_table(rows))
        for e in errors:
            print("setup failed:", e, file=sys.stderr)
        ratios = [r["momentum_ratio"] for r in rows if r["profile"] == "min_momentum" and r["momentum_ratio"]]
        out.update(rows=rows, trials=[t.to_json() for t in trials], setup_failures=errors,
                   median_momentum_ratio_vs_linear=float(np.median(ratios)) if ratios else None)
    if not args.no_planning:
        planning = planning_side_by_side(args.baseline_ref)
        print(format_planning(planning))
        out["planning"] = planning
    out["wall_time_s"] = time.perf_counter() - wall
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1, default=str))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
