"""python paired.py FORCE VARIANT...  — gait variants against force runs, paired by seed, mean over
the six objects with a 95 % t-interval over seeds. FORCE and VARIANT are experiment rows
(weight_runs.jsonl: weight_held_kg, the force condition taken) or batch lines (held_g)."""
import json
import sys

import numpy as np
from scipy import stats

OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")


def load(path, condition):
    out = {}
    for r in map(json.loads, open(path)):
        if "held_g" in r:
            out[(r["object"], r["seed"])] = r
        elif r["condition"] == condition:
            out[(r["object"], r["seed"])] = {**r, "held_g": round(1000 * r["weight_held_kg"])}
    return out


f = load(sys.argv[1], "force")
for path in sys.argv[2:]:
    v = load(path, "gait")
    seeds = sorted({s for o, s in v if all((p, s) in v and (p, s) in f for p in OBJ)})
    per = np.array([np.mean([v[(o, s)]["held_g"] - f[(o, s)]["held_g"] for o in OBJ]) for s in seeds])
    h = stats.t.ppf(0.975, len(per) - 1) * per.std(ddof=1) / np.sqrt(len(per))
    diffs = [v[(o, s)]["held_g"] - f[(o, s)]["held_g"] for o in OBJ for s in seeds]
    gaited = sum(v[(o, s)]["gaits"] > 0 for o in OBJ for s in seeds)
    print(f"{path}: seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}): gait mean "
          f"{np.mean([v[(o, s)]['held_g'] for o in OBJ for s in seeds]):.0f} g, force "
          f"{np.mean([f[(o, s)]['held_g'] for o in OBJ for s in seeds]):.0f} g; gait - force {per.mean():+.1f} g "
          f"(95 % {per.mean() - h:+.1f} .. {per.mean() + h:+.1f}); gaited {gaited}, gained "
          f"{sum(x > 0 for x in diffs)}, lost {sum(x < 0 for x in diffs)}; per object "
          f"{ {o: round(float(np.mean([v[(o, s)]['held_g'] - f[(o, s)]['held_g'] for s in seeds])), 1) for o in OBJ} }")
