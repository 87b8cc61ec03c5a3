"""python vs_force.py FILE...  — variants (batch lines) against the shipped experiment's force
and gait runs (out/weight_s9p), paired by object and seed: per object mean difference and the
mean over objects (objects a file lacks are left out)."""
import sys, json, collections
import numpy as np
rows = [json.loads(l) for l in open("out/weight_s9p/weight_runs.jsonl")]
F = {(r["object"], r["seed"]): 1000 * r["weight_held_kg"] for r in rows if r["condition"] == "force"}
G = {(r["object"], r["seed"]): 1000 * r["weight_held_kg"] for r in rows if r["condition"] == "gait"}
for fn in sys.argv[1:]:
    V = [json.loads(l) for l in open(fn)]
    by = collections.defaultdict(list)
    for v in V:
        k = (v["object"], v["seed"])
        by[v["object"]].append((v["held_g"] - F[k], G[k] - F[k], v["gaits"]))
    print(fn, len(V), "runs")
    for o, x in sorted(by.items()):
        a = np.array(x)
        print(f"  {o:8s} n={len(a):2d} variant-force {a[:, 0].mean():+7.1f}  shipped gait-force {a[:, 1].mean():+7.1f}"
              f"  gaits {int(a[:, 2].sum())}  gained {int(np.sum(a[:, 0] > 0.5))} lost {int(np.sum(a[:, 0] < -0.5))}")
    print(f"  mean over objects: variant {np.mean([np.mean(np.array(x)[:, 0]) for x in by.values()]):+.1f}"
          f"  shipped {np.mean([np.mean(np.array(x)[:, 1]) for x in by.values()]):+.1f}")
