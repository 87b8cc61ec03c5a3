"""Discriminative ceiling on the NEW grasps: gradient-boosted trees trained on the 574 training grasps (v6's 16
features, and the raw readings with their recent changes), scored on the 198 new grasps."""
import warnings, numpy as np
from pathlib import Path
warnings.filterwarnings("ignore")
from sklearn.ensemble import HistGradientBoostingClassifier
from drake_grasp.adaptation.training import labelled_samples, history_of, _auc
from drake_grasp.adaptation.stability import StabilityModel

tr = labelled_samples([Path("out/stability_v7/episodes"), Path("out/stability_v5/episodes"), Path("out/stability_v4/episodes")], 235)
te = labelled_samples([Path("out/stability_test_d4/episodes"), Path("out/stability_test_d3/episodes")])
m6 = StabilityModel.load(Path("drake_grasp/adaptation/data/stability_model_v6.npz"))


def z(d):
    return m6.encode(d["K"], d["L"], d["S"], history_of(d, lags=m6.history_lags))


def raw(d):
    n = len(d["y"])
    return np.hstack([np.log(d["K"]), d["L"], d["S"], (d["L"][:, None] - d["L_lag"]).reshape(n, -1),
                      (d["S"][:, None] - d["S_lag"]).reshape(n, -1)])


for name, f in (("v6 features", z), ("raw + changes", raw)):
    clf = HistGradientBoostingClassifier(max_iter=300, learning_rate=0.05, random_state=0).fit(f(tr), tr["y"])
    p = clf.predict_proba(f(te))[:, 1]
    des = te["design"]
    print(name, "all", round(_auc(te["y"], p), 4), {int(k): round(_auc(te["y"][des == k], p[des == k]), 4) for k in np.unique(des)}, flush=True)
