"""python figure.py OUT.png — session 11: gait - force per object on the validation seeds 20-49
(the committed settings), with the 2 s rule (the protocol) and, for the gaited runs, without it."""
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")
force, nf, ng = {}, {}, {}
for fn in ("out/weight_s9p/weight_runs.jsonl", "out/weight_s9x/force_30_44.jsonl", "out/weight_s11/force_45_49.jsonl"):
    for r in map(json.loads, open(fn)):
        if r.get("condition", "force") == "force":
            force[(r["object"], r["seed"])] = 1000 * r["weight_held_kg"]
gait = {(r["object"], r["seed"]): r for r in map(json.loads, open("out/weight_s11/val_final_20_49.jsonl"))}
for fn, d in (("out/weight_s11/nostop_force_valg.jsonl", nf), ("out/weight_s11/nostop_gait_valg.jsonl", ng)):
    for r in map(json.loads, open(fn)):
        d[(r["object"], r["seed"])] = r["held_g"]
seeds = range(20, 50)


def bars(diff):
    rows = [np.array([diff(o, s) for s in seeds]) for o in OBJ]
    rows.append(np.mean(rows, axis=0))
    m = np.array([r.mean() for r in rows])
    h = np.array([stats.t.ppf(0.975, len(r) - 1) * r.std(ddof=1) / np.sqrt(len(r)) for r in rows])
    return m, h


proto = bars(lambda o, s: 1000 * gait[(o, s)]["weight_held_kg"] - force[(o, s)])
phys = bars(lambda o, s: (ng[(o, s)] - nf[(o, s)]) if (o, s) in ng else 0.0)
fig, ax = plt.subplots(figsize=(8, 4))
x = np.arange(len(OBJ) + 1)
ax.bar(x - 0.2, proto[0], 0.38, yerr=proto[1], capsize=3, label="protocol (ends: drop or unstable > 2 s)")
ax.bar(x + 0.2, phys[0], 0.38, yerr=phys[1], capsize=3, label="without the 2 s rule (ends: drop)")
ax.axhline(0, color="k", lw=0.8)
ax.set_xticks(x, list(OBJ) + ["mean"])
ax.set_ylabel("weight held, gait - force (g)")
ax.set_title("session 11 gait (proactive, lifted, capacity < 1.2) - force, seeds 20-49")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(sys.argv[1], dpi=120)
print("wrote", sys.argv[1], "protocol mean", round(proto[0][-1], 1), "without the rule", round(phys[0][-1], 1))
