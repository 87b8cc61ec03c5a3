"""Enclose phase: arrival momentum and impulse of the master fingertip in the station
(minimum-momentum knots vs linear joint interpolation vs minimum jerk, same duration,
same start and end configurations), first-contact diagnostics, tracking error, and
planning time per finger per plan — side by side with a baseline git revision.

    python benchmarks/enclose.py --out out/bench/enclose.json [--objects cylinder,bottle1,box]
        [--preshapes pinch,fingertip,cylindrical,hook] [--baseline-ref HEAD] [--no-station]

``--baseline-ref REF`` extracts ``drake_grasp/`` at ``REF`` with ``git archive`` (read-only)
into a temporary folder and times :func:`~drake_grasp.tasks.enclose.planning_times` there
and in the working tree, alternating the two in subprocesses so that both see the same
machine load. The JSON's ``planning`` table holds the medians per preshape.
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
from drake_grasp.tasks.enclose import format_table, run_table, summarize

ROOT = Path(__file__).resolve().parents[1]
_TIMER = ("import json, sys; from drake_grasp.tasks.enclose import planning_times; "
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
    table = {}
    for kind in PRESHAPE_TYPES:
        key = f"{kind}_ms_per_finger"
        row = {name: float(np.median([r[key] for r in rs])) for name, rs in runs.items()}
        if ref:
            row["speedup"] = row[ref] / row["current"]
        row["status"] = runs["current"][-1][f"{kind}_status"]
        table[kind] = row
    return {"baseline_ref": ref, "rounds": rounds, "repeats": repeats, "ms_per_finger": table}


def format_planning(planning: dict) -> str:
    ref = planning["baseline_ref"]
    head = f"{'preshape':11} {'now (ms)':>9}" + (f" {ref[:10]:>10} {'speedup':>7}" if ref else "")
    lines = [head]
    for kind, row in planning["ms_per_finger"].items():
        line = f"{kind:11} {row['current']:9.3f}"
        if ref:
            line += f" {row[ref]:10.3f} {row['speedup']:7.1f}"
        lines.append(line)
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench/enclose.json"))
    parser.add_argument("--objects", default="cylinder,bottle1,box")
    parser.add_argument("--preshapes", default=",".join(PRESHAPE_TYPES))
    parser.add_argument("--duration", type=float, default=0.5)
    parser.add_argument("--baseline-ref", default=None, help="git revision to time the planner against")
    parser.add_argument("--no-station", action="store_true", help="planning times only")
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
