"""python compare.py A.jsonl B.jsonl [C.jsonl ...] — held_g side by side on the jobs all files share (rows of
batch.py / placement.py), the paired differences against the first file's, and the early drops (a drop below
300 g). Read-only analysis."""
import sys, json
import numpy as np
files = sys.argv[1:]
rows = []
for f in files:
    d = {}
    for l in open(f):
        r = json.loads(l); d[(r["object"], r["seed"])] = r
    rows.append(d)
common = sorted(set.intersection(*[set(d) for d in rows]), key=lambda k: (k[1], k[0]))
print("job".ljust(14) + "".join(f.split("/")[-1][:18].rjust(20) for f in files))
for k in common:
    print(f"{k[0]}:{k[1]}".ljust(14) + "".join(
        f"{d[k]['held_g']:>8} {d[k]['reason'][:7]:>7}{'*' if (d[k].get('gaits') or d[k].get('finger')) else ' ':>1}   "
        for d in rows))
base = np.array([rows[0][k]["held_g"] for k in common], float)
for f, d in zip(files, rows):
    v = np.array([d[k]["held_g"] for k in common], float)
    early = sum(1 for k in common if d[k]["held_g"] < 300 and d[k]["reason"] == "dropped")
    print(f"{f}: n {len(common)} mean {v.mean():.1f}  minus first {np.mean(v - base):+.1f} (sum {np.sum(v - base):+.0f})"
          f"  early drops {early}")
