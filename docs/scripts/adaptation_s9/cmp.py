"""python cmp.py BASELINE.jsonl FILE... — a gait variant (FILE: batch.py lines) against the
baseline experiment's force runs, paired by seed: per seed the mean over the six objects of
variant - force (objects absent from FILE count as the baseline's gait run), 95 % t-interval."""
import json
import sys

import numpy as np
from scipy import stats

base = [json.loads(line) for line in open(sys.argv[1])]
d = {(r["object"], r["condition"], r["seed"]): 1000 * r["weight_held_kg"] for r in base}
OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")
for path in sys.argv[2:]:
    v = {(r["object"], r["seed"]): r for r in map(json.loads, open(path))}
    seeds = sorted({s for _, s in v})
    per = []
    for s in seeds:
        per.append(np.mean([(v[(o, s)]["held_g"] if (o, s) in v else d[(o, "gait", s)]) - d[(o, "force", s)]
                            for o in OBJ]))
    per = np.array(per)
    n = len(per)
    half = stats.t.ppf(0.975, n - 1) * per.std(ddof=1) / np.sqrt(n) if n > 1 else np.nan
    gaited = [r for r in v.values() if r["gaits"] > 0]
    by = {o: round(np.mean([v[(o, s)]["held_g"] - d[(o, "force", s)] for s in seeds if (o, s) in v]), 1)
          for o in OBJ if any((o, s) in v for s in seeds)}
    ends = {}
    for r in gaited:
        for e in r["log"]:
            if e[1] == "gait" and e[2] == "hold":
                ends[e[3]] = ends.get(e[3], 0) + 1
    print(f"{path}: {len(v)} runs, {len(seeds)} seeds; variant - force {per.mean():+.1f} g "
          f"(t95 {per.mean() - half:+.1f} .. {per.mean() + half:+.1f}); gaited runs {len(gaited)}, "
          f"gaits {sum(r['gaits'] for r in gaited)}; ends {ends}; per object {by}")
