"""python figure.py OUT.png — docs/figures/weight_s12.png: gait − force per fresh block of 30 seeds
(paired by seed, 95 % t-intervals) with the session-11 settings, and seeds 110–139 without the 2 s rule
(the gaited jobs only; the other jobs count 0). Blocks 20–49 and 50–79 from session 11's numbers
(docs/adaptation.md), the others from out/s12."""
import sys, json
import numpy as np
from scipy import stats
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

OBJECTS = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")


def load(f):
    return {(r["object"], r["seed"]): r for r in map(json.loads, open(f))}


def block(gait, force, s0, s1):
    per = np.array([np.mean([gait[(o, s)]["held_g"] - force[(o, s)]["held_g"] if (o, s) in gait and (o, s) in force
                             else 0.0 for o in OBJECTS]) for s in range(s0, s1 + 1)])
    h = stats.t.ppf(0.975, len(per) - 1) * per.std(ddof=1) / np.sqrt(len(per))
    return per.mean(), h


rows = [("20–49\n(s11)", 16.6, (40.0 + 6.9) / 2), ("50–79\n(s11)", 21.8, (45.0 + 1.4) / 2)]
m, h = block(load("out/s12/g80_committed.jsonl"), load("out/s12/f80.jsonl"), 80, 109)
rows.append(("80–109", m, h))
m, h = block(load("out/s12/g110_committed.jsonl"), load("out/s12/f110.jsonl"), 110, 139)
rows.append(("110–139", m, h))
se = [r[2] / stats.t.ppf(0.975, 29) for r in rows]
mean = np.mean([r[1] for r in rows])
rows.append(("all 120", mean, 1.96 * np.sqrt(np.sum(np.square(se))) / len(se)))
m, h = block(load("out/s12/nostop110_gait.jsonl"), load("out/s12/nostop110_force.jsonl"), 110, 139)
rows.append(("110–139\nno 2 s rule", m, h))
fig, ax = plt.subplots(figsize=(7.5, 3.6))
x = np.arange(len(rows))
colors = ["tab:blue"] * 5 + ["tab:gray"]
colors[4] = "tab:green"
ax.bar(x, [r[1] for r in rows], yerr=[r[2] for r in rows], color=colors, capsize=4)
ax.axhline(0, color="k", lw=0.8)
ax.set_ylim(min(r[1] - r[2] for r in rows) - 8, max(r[1] + r[2] for r in rows) + 12)
ax.set_xticks(x, [r[0] for r in rows])
ax.set_ylabel("gait − force, g (mean over six objects)")
ax.set_title("Weight experiment: force + gaiting minus force alone, paired by seed (95 %)")
for xi, r in zip(x, rows):
    ax.text(xi, r[1] + r[2] + 2, f"{r[1]:+.1f}", ha="center", fontsize=8)
fig.tight_layout()
fig.savefig(sys.argv[1], dpi=120)
print([(r[0].replace("\n", " "), round(r[1], 1), round(r[2], 1)) for r in rows])
