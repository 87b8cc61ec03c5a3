"""Score the shipped models on the independent test grasps (new seeds; never used for any choice)."""
import json, sys, warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from drake_grasp.adaptation.training import labelled_samples, _scores, _auc
from drake_grasp.adaptation.stability import StabilityModel
folders = [Path(f) for f in sys.argv[1:]] or [Path("out/stability_test_d4/episodes"), Path("out/stability_test_d3/episodes")]
folders = [f for f in folders if f.is_dir() and any(f.glob("ep_*.npz"))]
d = labelled_samples(folders)
# v7 was the shipped model in session 6; since session 7 it is stability_model_v7.npz and the shipped one is v8.
models = {"v8": StabilityModel.load(), "v7": StabilityModel.load("drake_grasp/adaptation/data/stability_model_v7.npz"),
          "v6": StabilityModel.load("drake_grasp/adaptation/data/stability_model_v6.npz"),
          "v5": StabilityModel.load("drake_grasp/adaptation/data/stability_model_v5.npz")}
y = d["y"].astype(int); ep = d["episode"]; grasps, idx = np.unique(ep, return_inverse=True)
rng = np.random.default_rng(7)
W = [np.bincount(rng.integers(0, len(grasps), len(grasps)), minlength=len(grasps))[idx].astype(float) for _ in range(1000)]
out = {"folders": [str(f) for f in folders], "grasps": int(len(grasps)), "dropping": int(len(np.unique(ep[y == 1]))),
       "samples": int(len(y)), "unstable_fraction": float(y.mean())}
sc = {k: _scores(m, d) for k, m in models.items()}
for name, sub in [("all", np.ones(len(y), bool))] + [(f"design {k}", d["design"] == k) for k in np.unique(d["design"])]:
    row = {"grasps": int(len(np.unique(ep[sub]))), "dropping": int(len(np.unique(ep[sub & (y == 1)])))}
    for k, s in sc.items():
        a = _auc(y[sub], s[sub]); b = [_auc(y[sub], s[sub], w[sub]) for w in W]
        thr = -models[k].threshold
        flag = s[sub] > thr
        row[k] = {"auc": round(a, 4), "ci": [round(float(np.percentile(b, 2.5)), 4), round(float(np.percentile(b, 97.5)), 4)],
                  "tpr": round(float(flag[y[sub] == 1].mean()), 3), "fpr": round(float(flag[y[sub] == 0].mean()), 3)}
    for a, b in (("v7", "v6"), ("v8", "v7")):
        diff = [_auc(y[sub], sc[a][sub], w[sub]) - _auc(y[sub], sc[b][sub], w[sub]) for w in W]
        row[f"{a}-{b} ci"] = [round(float(np.percentile(diff, 2.5)), 4), round(float(np.percentile(diff, 97.5)), 4)]
    out[name] = row
print(json.dumps(out, indent=1))
