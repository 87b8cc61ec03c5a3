"""python fresh.py EXPERIMENT.jsonl VARIANT.jsonl... — gait variants (batch.py lines) against the
experiment's force runs, paired by seed over the seeds each variant covers (all six objects)."""
import json
import sys

import numpy as np
from scipy import stats

OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")
d = {(r["object"], r["condition"], r["seed"]): 1000 * r["weight_held_kg"] for r in map(json.loads, open(sys.argv[1]))}
for path in sys.argv[2:]:
    v = {(r["object"], r["seed"]): r for r in map(json.loads, open(path))}
    seeds = sorted({s for o, s in v if all((p, s) in v for p in OBJ)})
    per = np.array([np.mean([v[(o, s)]["held_g"] - d[(o, "force", s)] for o in OBJ]) for s in seeds])
    h = stats.t.ppf(0.975, len(per) - 1) * per.std(ddof=1) / np.sqrt(len(per))
    runs = [v[(o, s)] for o in OBJ for s in seeds]
    diffs = [v[(o, s)]["held_g"] - round(d[(o, "force", s)]) for o in OBJ for s in seeds]
    ends = {}
    for r in runs:
        for e in r["log"]:
            if e[1] == "gait" and e[2] == "hold":
                ends[e[3]] = ends.get(e[3], 0) + 1
    print(f"{path}: seeds {seeds[0]}-{seeds[-1]}: gait mean {np.mean([r['held_g'] for r in runs]):.0f} g, "
          f"gait - force {per.mean():+.1f} g (t95 {per.mean() - h:+.1f} .. {per.mean() + h:+.1f}); "
          f"gaited {sum(r['gaits'] > 0 for r in runs)}, gained {sum(x > 0 for x in diffs)}, "
          f"lost {sum(x < 0 for x in diffs)}; gait ends {ends}")
