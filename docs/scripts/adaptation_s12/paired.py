"""python paired.py GAIT.jsonl FORCE.jsonl SEED0 SEED1 [more GAIT files override the first: jobs they hold]
— gait − force paired by seed (the mean over the six objects, jobs not in both files count 0: a job whose
capacity is above the gate cannot gait, so its gait run is its force run), with a 95 % t-interval, per
object, and the gaits and early drops (a drop below 300 g). Read-only analysis."""
import sys, json
import numpy as np
from scipy import stats

OBJECTS = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")


def load(f):
    return {(r["object"], r["seed"]): r for r in map(json.loads, open(f))}


gait, force = load(sys.argv[1]), load(sys.argv[2])
s0, s1 = int(sys.argv[3]), int(sys.argv[4])
for f in sys.argv[5:]:
    gait.update(load(f))
seeds = range(s0, s1 + 1)
diff = {(o, s): (gait[(o, s)]["held_g"] - force[(o, s)]["held_g"]) if (o, s) in gait and (o, s) in force else 0.0
        for o in OBJECTS for s in seeds}
per_seed = np.array([np.mean([diff[(o, s)] for o in OBJECTS]) for s in seeds])
m, se = per_seed.mean(), per_seed.std(ddof=1) / np.sqrt(len(per_seed))
h = stats.t.ppf(0.975, len(per_seed) - 1) * se
print(f"seeds {s0}-{s1}: gait - force {m:+.1f} g per seed-mean (95 % {m - h:+.1f} .. {m + h:+.1f}), n {len(per_seed)}")
print("per object:", {o: round(float(np.mean([diff[(o, s)] for s in seeds])), 1) for o in OBJECTS})
both = [k for k in gait if k in force and s0 <= k[1] <= s1]
gaited = [k for k in both if gait[k].get("gaits", 0) > 0]
early = [k for k in gaited if gait[k]["held_g"] < 300 and gait[k]["reason"] == "dropped"]
index = [k for k in gaited if any("index" in e[3] for e in gait[k].get("log", []))]
print(f"jobs in both {len(both)}, gaited {len(gaited)}, early drops {len(early)} {sorted(early)}, index gaits "
      f"{len(index)} {sorted(index)}; gaited gained {sum(gait[k]['held_g'] > force[k]['held_g'] for k in gaited)}, "
      f"lost {sum(gait[k]['held_g'] < force[k]['held_g'] for k in gaited)}")
same = [k for k in both if gait[k].get("gaits", 0) == 0]
print(f"not gaited: {len(same)}, identical to force {sum(gait[k]['held_g'] == force[k]['held_g'] for k in same)}")
