"""Criteria-based synthesis (Hester et al.) against HFTS and the random planner, side by side.

On the six paper objects (or ``--objects``; user meshes with ``--mesh FILE:MASS``), each planner
runs ``drake-grasp synthesize`` in this process with the same seed and ``--trials``: HFTS
(Alg. 1), the criteria planner at γ = 0.25 (motion task) and γ = 0.75 (force task), and the
uniform random contact planner (HFTS's quality and checks). All on the arm (``--arm-ik map``).
Per object and planner: trials that planned a grasp, the median time per trial (planning only;
the planner's construction is in ``build_s``), the median ε (Ferrari–Canny, HFTS's), JTR (§4)
and vtr(G_h) (Eq. 20) of the planned grasps, computed the same way for every planner
(:func:`~drake_grasp.synthesis.criteria_realise.grasp_properties`), and the share of distinct
grasps (every contact within 1 cm counts as the same). With ``--simulate`` each grasp is executed
in the station at μ = 0.6 and 1.0 (approach, close, lift, six-direction test): the share stable
(< 2 cm) per μ.

Usage: ``python benchmarks/criteria.py [--trials 3] [--objects ...] [--mesh FILE:MASS ...] [--simulate]
[--seed 0] [--out out/bench]``. Prints a Markdown table and writes ``criteria.json`` into ``--out``.
The default run (six objects, three trials, no simulation) takes a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import time
from pathlib import Path

import numpy as np

PLANNERS = {
    "hfts": ["--planner", "hfts"],
    "criteria-0.25": ["--planner", "criteria", "--gamma", "0.25"],
    "criteria-0.75": ["--planner", "criteria", "--gamma", "0.75"],
    "random": ["--planner", "random"],
}
MUS = (0.6, 1.0)


def run_synthesize(source: list, planner: list, *, trials: int, seed: int, simulate: bool) -> tuple[list, float]:
    """The records of one ``drake-grasp synthesize`` run and its wall time (s)."""
    from drake_grasp.cli import main

    argv = ["synthesize", *source, *planner, "--trials", str(trials), "--seed", str(seed), "--json"]
    if simulate:
        argv += ["--simulate", "--mu", *map(str, MUS)]
    buffer, t0 = io.StringIO(), time.perf_counter()
    with contextlib.redirect_stdout(buffer):
        main(argv)
    lines = [ln for ln in buffer.getvalue().splitlines() if ln.startswith("{")]
    return [json.loads(ln) for ln in lines], time.perf_counter() - t0


def _median(values) -> float | None:
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.median(v)) if v else None


def summarise(records: list, wall: float, grasp_object) -> dict:
    """One row: the planner's statistics on one object (module doc)."""
    from drake_grasp.experiments.synthesize import distinct_share
    from drake_grasp.synthesis.criteria_planner import CriteriaSettings
    from drake_grasp.synthesis.criteria_realise import grasp_properties

    settings = CriteriaSettings()
    ok = [r for r in records if r["success"]]
    props = [grasp_properties(r["contacts"], r["normals"], r["joint_angles"], np.asarray(r["palm_pose"])[:3, :3],
                              center=grasp_object.com, settings=settings) for r in ok]
    row = {"trials": len(records), "planned": len(ok), "median_time_s": _median([r["time_s"] for r in records]),
           "build_s": round(wall - sum(r["time_s"] for r in records), 2),
           "median_eps": _median([r["Q"] for r in ok]), "median_JTR": _median([p["JTR"] for p in props]),
           "median_vtr_Gh": _median([p["vtr_Gh"] for p in props]),
           "distinct_share": distinct_share([np.asarray(r["contacts"]) for r in ok]),
           "reasons": sorted({r["reason"] for r in records if not r["success"]})}
    for mu in MUS:
        sims = [s for r in ok for s in (r.get("simulation") or []) if s["mu"] == mu]
        row[f"stable_mu{mu:g}"] = (sum(bool(s["stable_2cm"]) for s in sims) / len(sims)) if sims else None
    return row


def _fmt(v, digits=3) -> str:
    if v is None:
        return "–"
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def table(rows: dict, simulate: bool) -> str:
    head = ["object", "planner", "planned", "median s/trial", "build s", "median ε", "median JTR", "median vtr(G_h)",
            "distinct"] + ([f"stable μ={mu:g}" for mu in MUS] if simulate else [])
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (obj, planner), r in rows.items():
        cells = [obj, planner, f"{r['planned']}/{r['trials']}", _fmt(r["median_time_s"]), _fmt(r["build_s"]),
                 _fmt(r["median_eps"]), _fmt(r["median_JTR"]), _fmt(r["median_vtr_Gh"]),
                 _fmt(r["distinct_share"], 2)]
        if simulate:
            cells += [_fmt(r[f"stable_mu{mu:g}"], 2) for mu in MUS]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def totals(rows: dict) -> dict:
    """Per planner over all objects: planned share, median time per trial."""
    out = {}
    for planner in PLANNERS:
        mine = [r for (_, p), r in rows.items() if p == planner]
        n = sum(r["trials"] for r in mine)
        out[planner] = {"planned_share": (sum(r["planned"] for r in mine) / n) if n else None,
                        "median_of_median_time_s": _median([r["median_time_s"] for r in mine])}
    return out


def main(argv=None) -> int:
    from drake_grasp.objects import PAPER_OBJECTS, get_object, load_mesh_object

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    p.add_argument("--mesh", nargs="*", default=[], metavar="FILE:MASS", help="user meshes (metres) with their mass (kg)")
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--simulate", action="store_true", help="also execute every grasp at mu = 0.6 and 1.0")
    p.add_argument("--planners", nargs="*", default=list(PLANNERS), choices=list(PLANNERS))
    p.add_argument("--out", type=Path, default=Path("out/bench"))
    args = p.parse_args(argv)
    sources = [(name, ["--object", name], get_object(name)) for name in args.objects]
    for spec in args.mesh:
        path, _, mass = spec.rpartition(":")
        sources.append((Path(path).stem, ["--mesh", path, "--mass", mass], load_mesh_object(path, float(mass))))
    rows, raw = {}, {}
    for name, source, grasp_object in sources:
        for planner in args.planners:
            records, wall = run_synthesize(source, PLANNERS[planner], trials=args.trials, seed=args.seed,
                                           simulate=args.simulate)
            rows[(name, planner)] = summarise(records, wall, grasp_object)
            raw[f"{name}/{planner}"] = [{k: r.get(k) for k in ("trial", "success", "reason", "time_s", "Q", "JTR",
                                                               "vtr_Gh", "eta_g", "contacts", "simulation")}
                                        for r in records]
            print(f"{name:9s} {planner:16s} {rows[(name, planner)]['planned']}/{args.trials} planned, "
                  f"{wall:.1f} s", flush=True)
    text = table(rows, args.simulate)
    print(text)
    summary = totals(rows)
    for planner, t in summary.items():
        if t["planned_share"] is not None:
            print(f"{planner}: {100 * t['planned_share']:.0f} % planned; median of the objects' median time per "
                  f"trial {_fmt(t['median_of_median_time_s'])} s")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "criteria.json").write_text(json.dumps(
        {"settings": vars(args) | {"out": str(args.out)}, "rows": {f"{o}/{p}": r for (o, p), r in rows.items()},
         "totals": summary, "records": raw}, indent=1, default=str) + "\n")
    print(f"wrote {args.out / 'criteria.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
