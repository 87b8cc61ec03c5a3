"""python figure.py OUT.png — gait - force per object (mean, 95 % t-interval over seeds) for the
variants of session 10 on fresh seeds, next to the committed gaits on the same seeds."""
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

OBJ = ("rivella", "bottle1", "bottle2", "jug", "milk", "spray")


def load(path, condition):
    out = {}
    for r in map(json.loads, open(path)):
        if "held_g" in r:
            out[(r["object"], r["seed"])] = r["held_g"]
        elif r["condition"] == condition:
            out[(r["object"], r["seed"])] = round(1000 * r["weight_held_kg"])
    return out


s9p = "out/weight_s9p/weight_runs.jsonl"
panels = [("seeds 10-29", load(s9p, "force"), [("committed (last resort)", load(s9p, "gait")),
                                                ("proactive, capacity objective", load("out/weight_s10/pro_10_29.jsonl", "gait"))],
           range(10, 30)),
          ("seeds 30-44", load("out/weight_s9x/force_30_44.jsonl", "force"),
           [("committed (last resort)", load("out/weight_s9x/shipped_30_44.jsonl", "gait")),
            ("committed + pendulum check", load("out/weight_s10/margin_30_44.jsonl", "gait"))], range(30, 45))]
fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
for ax, (title, force, variants, seeds) in zip(axes, panels):
    x = np.arange(len(OBJ) + 1)
    for k, (name, v) in enumerate(variants):
        d = np.array([[v[(o, s)] - force[(o, s)] for s in seeds] for o in OBJ])  # (objects, seeds)
        rows = list(d) + [d.mean(axis=0)]
        m = np.array([r.mean() for r in rows])
        h = np.array([stats.t.ppf(0.975, len(r) - 1) * r.std(ddof=1) / np.sqrt(len(r)) for r in rows])
        ax.bar(x + (k - 0.5) * 0.38, m, 0.38, yerr=h, capsize=3, label=name)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(x, list(OBJ) + ["mean"])
    ax.set_title(f"gait - force, {title} (not used to choose)")
    ax.legend(fontsize=8)
axes[0].set_ylabel("weight held, gait - force (g)")
fig.tight_layout()
fig.savefig(sys.argv[1], dpi=120)
print("wrote", sys.argv[1])
