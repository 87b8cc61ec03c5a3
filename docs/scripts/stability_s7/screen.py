"""Session-7 screen: v7's procedure with tactile-change (dT) history features and/or seed-bagged
mixtures, trained on the 574 training grasps, scored on the 198 session-6 test grasps (which thereby
become a validation set; the final model is tested on a second new set by train-stability --test).

python screen.py [LABEL=HISTORY:FITS[:COMPONENTS:UNSTABLE_COMPONENTS] ...]   (default: the list below;
components 8 and 4 unless given)"""
import json, sys, time, warnings
import numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from drake_grasp.adaptation.training import ModelConfig, fit_config, labelled_samples, _scores, _auc

TRAIN = [Path("out/stability_v7/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")]
VALID = [Path("out/stability_test_d4/episodes"), Path("out/stability_test_d3/episodes")]
V7 = "absdL:0.1,dL:1"
DEFAULT = [f"v7={V7}:1", f"dT0.25={V7},dT:0.25:1", f"dT0.5={V7},dT:0.5:1", f"dT0.1+1={V7},dT:0.1,dT:1:1",
           f"v7x5={V7}:5", f"dT0.25x5={V7},dT:0.25:5"]

if __name__ == "__main__":
    tr = labelled_samples(TRAIN, 235)
    va = labelled_samples(VALID)
    y, ep = va["y"].astype(int), va["episode"]
    grasps, idx = np.unique(ep, return_inverse=True)
    rng = np.random.default_rng(7)
    W = [np.bincount(rng.integers(0, len(grasps), len(grasps)), minlength=len(grasps))[idx].astype(float)
         for _ in range(300)]
    base = None
    for item in sys.argv[1:] or DEFAULT:
        label, _, rest = item.partition("=")
        parts = rest.split(":")
        if len(parts) >= 4 and parts[-3].isdigit() and parts[-2].isdigit():
            hist, fits, comp, ucomp = ":".join(parts[:-3]), parts[-3], parts[-2], parts[-1]
        else:
            hist, fits, comp, ucomp = ":".join(parts[:-1]), parts[-1], 8, 4
        cfg = ModelConfig(n_components=int(comp), n_tactile=12, history=hist, unstable_components=int(ucomp),
                          held_grasps_only=True, fits=int(fits))
        t = time.time()
        m = fit_config(tr, np.ones(len(tr["y"]), bool), cfg, seed=13)
        s = _scores(m, va)
        row = {"label": label, "config": cfg.label(), "auc": round(_auc(y, s), 4),
               "ci": [round(float(np.percentile([_auc(y, s, w) for w in W], q)), 4) for q in (2.5, 97.5)],
               **{f"design {k}": round(_auc(y[va["design"] == k], s[va["design"] == k]), 4)
                  for k in np.unique(va["design"])}, "fit_s": round(time.time() - t, 1)}
        if base is None:
            base = s
        else:
            row["diff_vs_first_ci"] = [round(float(np.percentile([_auc(y, s, w) - _auc(y, base, w) for w in W], q)), 4)
                                       for q in (2.5, 97.5)]
        print(json.dumps(row), flush=True)
