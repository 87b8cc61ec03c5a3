"""Information ceiling: discriminative classifiers on the same observations (held-out by grasp)."""
import sys, warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler
from sklearn.pipeline import make_pipeline
from drake_grasp.adaptation.training import labelled_samples, grasp_folds, fit_config, ModelConfig, history_of, _auc, LAGS
F = [Path("out/stability_s5/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")]
d = labelled_samples(F, 235)
print("LAGS", LAGS, d["K"].shape, d["S_lag"].shape, d["L_lag"].shape)
cfg = ModelConfig(n_components=6, history="absdL:0.1,dL:1")
masks = grasp_folds(d["episode"], d["y"], folds=4, repeats=1, seed=13)
n = len(d["y"])
raw = np.hstack([np.log(d["K"]), d["L"], d["S"], (d["L"][:, None] - d["L_lag"]).reshape(n, -1),
                 (d["S"][:, None] - d["S_lag"]).reshape(n, -1), d["L"] - d["L0"]])
out = {"gbt_raw": [], "gbt_z": [], "logit_z": [], "gbt_raw_noL0": []}
o4 = {k: [] for k in out}
for test in masks:
    m = fit_config(d, ~test, cfg)
    z = m.encode(d["K"], d["L"], d["S"], history_of(d, lags=m.history_lags))
    y = d["y"]; des = d["design"][test]
    for k, X in (("gbt_raw", raw), ("gbt_z", z), ("logit_z", z), ("gbt_raw_noL0", raw[:, :-3])):
        clf = (make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000)) if k.startswith("logit")
               else HistGradientBoostingClassifier(max_iter=300, learning_rate=0.05, random_state=0))
        clf.fit(X[~test], y[~test])
        p = clf.predict_proba(X[test])[:, 1]
        out[k].append(_auc(y[test], p)); o4[k].append(_auc(y[test][des == 4], p[des == 4]))
for k in out:
    print(f"{k:14s} all {np.mean(out[k]):.3f} ± {np.std(out[k]):.3f}  d4 {np.mean(o4[k]):.3f}")
