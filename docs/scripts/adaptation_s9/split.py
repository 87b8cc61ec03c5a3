"""python split.py RUNS.jsonl — the weight experiment's targets on seed ranges separately:
seeds 0-14 (where session 9's gaiting rule was chosen), 15-29 (checked only), and all."""
import json
import sys

import numpy as np
from scipy import stats

OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")
rows = [json.loads(line) for line in open(sys.argv[1])]
d = {(r["object"], r["condition"], r["seed"]): r for r in rows}
for name, seeds in (("seeds 0-14", range(0, 15)), ("seeds 15-29", range(15, 30)), ("all 30", range(30))):
    seeds = [s for s in seeds if all((o, c, s) in d for o in OBJ for c in ("none", "force", "gait"))]
    if not seeds:
        continue
    w = {(o, c): np.array([1000 * d[(o, c, s)]["weight_held_kg"] for s in seeds]) for o in OBJ
         for c in ("none", "force", "gait")}
    means = {c: np.mean([w[(o, c)].mean() for o in OBJ]) for c in ("none", "force", "gait")}
    twice = sum(w[(o, "gait")].mean() >= 2 * w[(o, "none")].mean() for o in OBJ)
    per = np.array([np.mean([w[(o, "gait")][i] - w[(o, "force")][i] for o in OBJ]) for i in range(len(seeds))])
    half = stats.t.ppf(0.975, len(per) - 1) * per.std(ddof=1) / np.sqrt(len(per))
    gaited = sum(d[(o, "gait", s)]["gaits"] > 0 for o in OBJ for s in seeds)
    gained = sum(w[(o, "gait")][i] > w[(o, "force")][i] for o in OBJ for i in range(len(seeds)))
    lost = sum(w[(o, "gait")][i] < w[(o, "force")][i] for o in OBJ for i in range(len(seeds)))
    finite = all(d[(o, c, s)]["finite"] for o in OBJ for c in ("none", "force", "gait") for s in seeds)
    print(f"{name} (n={len(seeds)}): none/force/gait {means['none']:.0f}/{means['force']:.0f}/{means['gait']:.0f} g; "
          f"gait >= 2x none on {twice}/6; gait - force {per.mean():+.1f} g (t95 {per.mean() - half:+.1f} .. "
          f"{per.mean() + half:+.1f}); gaited runs {gaited}, gained {gained}, lost {lost}; all finite {finite}")
    print("   per object force/gait:", {o: f"{w[(o, 'force')].mean():.0f}/{w[(o, 'gait')].mean():.0f}" for o in OBJ})
