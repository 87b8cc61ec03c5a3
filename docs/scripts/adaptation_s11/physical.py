"""python physical.py — for the gaited runs of the validation (seeds 20–49): the weight held under
the protocol (2 s rule) and without it (NOSTOP: until the drop or the time limit), gait and force,
so a gain can be told apart from where the 2 s rule stops a run."""
import json
import numpy as np

def load(fn):
    return {(r["object"], r["seed"]): r for r in map(json.loads, open(fn))}

force = {}
for fn in ("out/weight_s9p/weight_runs.jsonl", "out/weight_s9x/force_30_44.jsonl", "out/weight_s11/force_45_49.jsonl"):
    for r in map(json.loads, open(fn)):
        if r.get("condition", "force") == "force":
            force[(r["object"], r["seed"])] = r
G = load("out/weight_s11/val_final_gaited.jsonl")
NF, NG = load("out/weight_s11/nostop_force_valg.jsonl"), load("out/weight_s11/nostop_gait_valg.jsonl")
rows = []
for k in sorted(G, key=lambda k: (k[0], k[1])):
    f = round(1000 * force[k]["weight_held_kg"])
    rows.append((G[k]["held_g"] - f, NG[k]["held_g"] - NF[k]["held_g"]))
    print(f"{k[0]:8s} {k[1]:3d} protocol: force {f:5d} {force[k]['reason'][:4]} gait {G[k]['held_g']:5d} "
          f"{G[k]['reason'][:4]} | no 2 s rule: force {NF[k]['held_g']:5d} {NF[k]['reason'][:4]} gait "
          f"{NG[k]['held_g']:5d} {NG[k]['reason'][:4]} | {G[k]['log'][-1][3]}")
d = np.array(rows)
print(f"{len(d)} gaited runs: gait - force, protocol {d[:, 0].mean():+.1f} g (sum {d[:, 0].sum():+.0f}), "
      f"without the 2 s rule {d[:, 1].mean():+.1f} g (sum {d[:, 1].sum():+.0f}); per seed-mean over 180 runs "
      f"{d[:, 0].sum() / 180:+.1f} / {d[:, 1].sum() / 180:+.1f} g; gaits gaining {np.sum(d[:, 1] > 0)}, losing "
      f"{np.sum(d[:, 1] < 0)} without the rule")
