"""python block.py FORCE.jsonl VARIANT.jsonl... — gait variants against force runs that are
themselves batch.py lines (COND=force), paired by seed, mean over the six objects."""
import json
import sys

import numpy as np
from scipy import stats

OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")
f = {(r["object"], r["seed"]): r["held_g"] for r in map(json.loads, open(sys.argv[1]))}
print(f"{sys.argv[1]}: force mean {np.mean(list(f.values())):.0f} g over {len(f)} runs")
for path in sys.argv[2:]:
    v = {(r["object"], r["seed"]): r for r in map(json.loads, open(path))}
    seeds = sorted({s for o, s in v if all((p, s) in v and (p, s) in f for p in OBJ)})
    per = np.array([np.mean([v[(o, s)]["held_g"] - f[(o, s)] for o in OBJ]) for s in seeds])
    h = stats.t.ppf(0.975, len(per) - 1) * per.std(ddof=1) / np.sqrt(len(per))
    diffs = [v[(o, s)]["held_g"] - f[(o, s)] for o in OBJ for s in seeds]
    ends = {}
    for r in v.values():
        for e in r["log"]:
            if e[1] == "gait" and e[2] == "hold":
                ends[e[3]] = ends.get(e[3], 0) + 1
    print(f"{path}: seeds {seeds[0]}-{seeds[-1]}: gait mean {np.mean([v[k]['held_g'] for k in v]):.0f} g, "
          f"gait - force {per.mean():+.1f} g (t95 {per.mean() - h:+.1f} .. {per.mean() + h:+.1f}); gaited "
          f"{sum(r['gaits'] > 0 for r in v.values())}, gained {sum(x > 0 for x in diffs)}, lost "
          f"{sum(x < 0 for x in diffs)}; gait ends {ends}; per object "
          f"{ {o: round(np.mean([v[(o, s)]['held_g'] - f[(o, s)] for s in seeds]), 1) for o in OBJ} }")
