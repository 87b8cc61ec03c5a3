"""python block3.py — a third block, seeds 50-79, the committed settings: gait and force were run
only for the jobs whose grasp capacity at the proactive plan was below 1.3 N/N (capinfo50.*: the
gate is 1.2; the margin covers a re-plan after a refusal). A job above it cannot gait, so its gait
run is its force run (141 of 141 such runs on seeds 20-49 were identical) and its difference 0.
Prints gait - force paired by seed (mean over the six objects) and per object."""
import glob, json
import numpy as np
from scipy import stats

OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")
def load(pattern):
    out = {}
    for fn in glob.glob(pattern):
        for r in map(json.loads, open(fn)):
            out[(r["object"], r["seed"])] = r
    return out
G, F = load("out/weight_s11/val3_gait_50_79.jsonl.?"), load("out/weight_s11/val3_force_50_79.jsonl.?")
assert set(G) == set(F), "gait and force jobs differ"
diff = {k: G[k]["held_g"] - F[k]["held_g"] for k in G}
nogait = [k for k in G if G[k]["gaits"] == 0]
same = sum(diff[k] == 0 and G[k]["reason"] == F[k]["reason"] for k in nogait)
d = np.array([np.mean([diff.get((o, s), 0.0) for o in OBJ]) for s in range(50, 80)])
h = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d))
print(f"{len(G)} jobs run, {len(G) - len(nogait)} gaited; of the {len(nogait)} not gaited {same} equal force")
print(f"seeds 50-79: gait - force {d.mean():+.1f} g (95 % {d.mean() - h:+.1f} .. {d.mean() + h:+.1f})")
for o in OBJ:
    v = [diff.get((o, s), 0.0) for s in range(50, 80)]
    g = [k for k in G if k[0] == o and G[k]["gaits"] > 0]
    print(f"  {o:8s} {np.mean(v):+7.1f} g  gaited {len(g)}  lost below 300 g {sum(G[k]['held_g'] < 300 for k in g)}")

# both fresh blocks together (seeds 20-49 from val_final_20_49.jsonl against the force rows)
force = {}
for fn in ("out/weight_s9p/weight_runs.jsonl", "out/weight_s9x/force_30_44.jsonl", "out/weight_s11/force_45_49.jsonl"):
    for r in map(json.loads, open(fn)):
        if r.get("condition", "force") == "force":
            force[(r["object"], r["seed"])] = 1000 * r["weight_held_kg"]
V = {(r["object"], r["seed"]): r for r in map(json.loads, open("out/weight_s11/val_final_20_49.jsonl"))}
d2 = np.array([np.mean([1000 * V[(o, s)]["weight_held_kg"] - force[(o, s)] for o in OBJ]) for s in range(20, 50)])
both = np.r_[d2, d]
h = stats.t.ppf(0.975, len(both) - 1) * both.std(ddof=1) / np.sqrt(len(both))
print(f"seeds 20-79 (60 seeds not used to choose): gait - force {both.mean():+.1f} g "
      f"(95 % {both.mean() - h:+.1f} .. {both.mean() + h:+.1f}); seeds 20-49 alone {d2.mean():+.1f}")

# the gaited jobs of seeds 50-79 without the 2 s rule (nostop3_*.jsonl.?)
NF, NG = load("out/weight_s11/nostop3_force.jsonl.?"), load("out/weight_s11/nostop3_gait.jsonl.?")
if NF and set(NF) == set(NG):
    p = np.array([NG[k]["held_g"] - NF[k]["held_g"] for k in NG])
    q = np.array([diff[k] for k in NG])
    print(f"{len(p)} gaited jobs, seeds 50-79: gait - force with the 2 s rule {q.mean():+.1f} g per gaited run "
          f"({q.sum() / 180:+.1f} per seed-mean), without it {p.mean():+.1f} ({p.sum() / 180:+.1f}); gained {np.sum(p > 0)}, "
          f"lost {np.sum(p < 0)}; force stopped by the rule {sum(F[k]['reason'].startswith('pred') for k in NG)}")
