"""python paired.py FILE... — gait − force per object and paired by seed (mean over the six
objects per seed, then the mean and 95 % t-interval over seeds) for batch rows FILE against the
force rows of out/weight_s9p (seeds 0–29) and out/weight_s9x/force_30_44.jsonl (30–44), plus any
force rows in env FORCE (comma-separated files). Only seeds with all six objects count in the
paired line; per object: the mean difference, gaited runs, ends (drop / 2 s rule / time limit)."""
import json, os, sys, collections
import numpy as np
from scipy import stats

force = {}
def add(fn):
    for l in open(fn):
        r = json.loads(l)
        if r.get("condition", "force") == "force":
            force[(r["object"], r["seed"])] = 1000 * r["weight_held_kg"]
add("out/weight_s9p/weight_runs.jsonl"); add("out/weight_s9x/force_30_44.jsonl")
for fn in filter(None, os.environ.get("FORCE", "").split(",")):
    add(fn)
OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")
for fn in sys.argv[1:]:
    rows = {(r["object"], r["seed"]): r for r in map(json.loads, open(fn))}
    per = collections.defaultdict(list); ends = collections.defaultdict(collections.Counter)
    for (o, s), r in rows.items():
        if (o, s) in force:
            per[o].append(1000 * r["weight_held_kg"] - force[(o, s)])
            ends[o][r["reason"][:4]] += 1; ends[o]["gaited"] += int(r["gaits"] > 0)
    seeds = sorted({s for (o, s) in rows if all((p, s) in rows and (p, s) in force for p in OBJ)})
    d = np.array([np.mean([1000 * rows[(o, s)]["weight_held_kg"] - force[(o, s)] for o in OBJ]) for s in seeds])
    line = f"{fn}: {len(seeds)} seeds"
    if len(d) > 1:
        h = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
        line += f", gait - force {d.mean():+.1f} g (95 % {d.mean() - h:+.1f} .. {d.mean() + h:+.1f})"
    print(line)
    for o in OBJ:
        if per[o]:
            print(f"  {o:8s} {np.mean(per[o]):+7.1f} g  n {len(per[o])}  {dict(ends[o])}")
